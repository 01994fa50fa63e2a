"""Turn CSV or MATLAB .mat columns into a bag of the contract's topics.

Examples::

    ipb bag import run.csv run.mcap --time t --theta angle --x cart --voltage u
    ipb bag import data.mat swing.mcap --time Time_id+Time_vad \\
        --theta Y_id[0]+Y_vad[0] --theta-dot Y_id[1]+Y_vad[1] --theta-zero upright \\
        --x 0 --voltage 0

Column expressions, segments and the angle convention are described in
:mod:`ipb_sim.importers`.
"""
from ipb_msgs.arguments import number
from ipb_msgs.errors import UsageError
from ipb_msgs.outputs import Outputs

from . import importers

#: Largest factor accepted by --x-scale and --time-scale (1e3: from km or ks; beyond, a typo).
MAX_SCALE = 1e3


def add_arguments(parser):
    parser.add_argument("source", help="CSV/TSV file or MATLAB .mat (v4-v7)")
    parser.add_argument("output", help="MCAP bag to write (overwritten)")
    parser.add_argument("--theta", required=True,
                        help="pendulum angle column, e.g. angle, Y[0] (row 0, counted from 0), A[0]+B[0]")
    parser.add_argument("--time", help="time column [s, see --time-scale]")
    parser.add_argument("--rate", type=number(0, 1e6, low_open=True), help="sample rate [Hz] when there is no time column")
    parser.add_argument("--x", help="cart position column [m, see --x-scale] or a constant (default 0)")
    parser.add_argument("--theta-dot", help="pendulum rate column [theta units/s]")
    parser.add_argument("--x-dot", help="cart speed column")
    parser.add_argument("--voltage", help="motor voltage column [V] or a constant (default 0)")
    parser.add_argument("--theta-zero", choices=("hanging", "upright"), default="hanging",
                        help="where the source angle is 0 (default hanging)")
    parser.add_argument("--theta-sign", type=float, choices=(1.0, -1.0), default=1.0,
                        help="+1 if the source angle grows counter-clockwise seen from the camera, else -1")
    parser.add_argument("--theta-unit", choices=("rad", "deg"), default="rad")
    parser.add_argument("--x-scale", type=number(0, MAX_SCALE, low_open=True), default=1.0,
                        help="factor to metres for x and x-dot (0.001 for mm)")
    parser.add_argument("--time-scale", type=number(0, MAX_SCALE, low_open=True), default=1.0,
                        help="factor to seconds for the time column (0.001 for ms)")
    parser.add_argument("--segments",
                        help="comma-separated segment indices (counted from 0) to keep, e.g. 0,1,2")
    parser.add_argument("--every", type=number(1, integer=True), default=1, help="keep every n-th sample (decimate)")
    parser.add_argument("--delimiter", help="CSV delimiter, one character (default: sniffed)")


def _segments(text):
    if text is None:
        return None
    try:
        return tuple(int(s) for s in text.split(",") if s.strip())
    except ValueError:
        raise importers.ImportSpecError(f"--segments must be integers separated by commas, got {text!r}") from None


def main(args):
    if args.delimiter is not None and len(args.delimiter) != 1:
        raise UsageError(f"--delimiter must be one character, got {args.delimiter!r}")
    outs = Outputs(inputs=[args.source], labels={"output": "OUTPUT"}, output=args.output)
    table = importers.read_table(args.source, args.delimiter)
    spec = importers.ColumnSpec(
        theta=args.theta, time=args.time, rate=args.rate, x=args.x, theta_dot=args.theta_dot,
        x_dot=args.x_dot, voltage=args.voltage, theta_zero=args.theta_zero,
        theta_sign=args.theta_sign, theta_unit=args.theta_unit, x_scale=args.x_scale,
        time_scale=args.time_scale, segments=_segments(args.segments), every=args.every)
    rec = importers.build_recording(table, spec)
    with outs:
        count = importers.write_bag(outs.output, rec)
    for note in rec.notes:
        print(f"note: {note}")
    duration = rec.t[-1] - rec.t[0]
    theta = rec.position[:, 1]
    print(f"wrote {rec.t.size} samples ({duration:.3f} s, {(rec.t.size - 1) / duration:.1f} Hz mean) "
          f"-> {count} messages in {args.output}; theta {theta.min():+.4f} .. {theta.max():+.4f} rad")
    return 0
