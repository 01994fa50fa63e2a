"""Compare vision against the encoders in a bag: lag, error statistics, plots, HTML report.

Reads ``/ipb/joint_states`` (encoders) and ``/ipb/vision/joint_states``
(camera, stamped with capture time) from an MCAP bag, estimates the lag of
vision behind the encoders by cross-correlation, and prints the lag-compensated
and uncompensated error statistics (mean, RMS, p95, max) overall and by cart
region.  ``--json`` writes them; ``--report DIR`` writes PNG plots and an HTML
page with the plots embedded.
"""
import json
from pathlib import Path

from ipb_msgs import contract
from ipb_msgs.arguments import number
from ipb_msgs.errors import IpbError
from ipb_msgs.outputs import Outputs

from .compare import CompareError, compare
from .strict_json import jsonable


class BagReadError(IpbError, ValueError):
    """The bag cannot be read or lacks a topic."""


def add_arguments(parser):
    parser.add_argument("bag", help="MCAP bag with encoder and vision joint states")
    parser.add_argument("--json", help="write the summary here")
    parser.add_argument("--report", help="directory for PNG plots and index.html")
    parser.add_argument("--encoder-topic", default=contract.JOINT_STATES)
    parser.add_argument("--vision-topic", default=contract.VISION_JOINT_STATES)
    parser.add_argument("--max-lag", type=number(0, 60, low_open=True), default=1.0,
                        help="largest lag searched [s]")
    parser.add_argument("--region-half-width", type=number(0, 100, low_open=True), default=0.2,
                        help="half width of the centre cart region [m]")


def read_joint_states(path, topic):
    """``(t, position (n, 2))`` of a JointState topic of a bag (via :mod:`ipb_msgs.bag`)."""
    from ipb_msgs import bag

    try:
        t, pos, _ = bag.read_joint_states(path, topic)
    except IpbError:  # BagError, NonFiniteError: already one line naming the file
        raise
    except Exception as exc:  # mcap raises a variety of types for damaged or foreign files
        raise BagReadError(f"cannot read {path}: {exc}") from None
    return t, pos


def _print_summary(s):
    lag = s["lag_s"]
    print(f"lag of vision behind encoders: {lag['used'] * 1e3:.2f} ms (angle xcorr), "
          f"{lag['cart_xcorr'] * 1e3:.2f} ms (cart xcorr), {lag['angle_min_rms_curve'] * 1e3:.2f} ms (min RMS)")
    c = s["counts"]
    print(f"vision {c['vision_samples']} estimates at {c['vision_rate_hz']:.1f} Hz, {c['vision_gaps']} gaps; "
          f"encoder {c['encoder_samples']} samples; overlap {c['span_s']:.1f} s")
    print(f"{'':28s}{'n':>7s}{'mean':>9s}{'mean|e|':>9s}{'RMS':>9s}{'p95':>9s}{'max':>9s}")
    for key, unit in (("angle_error_deg", "deg"), ("cart_error_mm", "mm")):
        for case in ("compensated", "uncompensated"):
            st = s[key][case]
            print(f"{key.split('_')[0] + ' ' + case + ' [' + unit + ']':28s}{st['n']:7d}"
                  + "".join(f"{st[k]:9.3f}" for k in ("mean", "mean_abs", "rms", "p95", "max")))
    for name, r in s["regions"].items():
        a, x = r["angle_error_deg"], r["cart_error_mm"]
        if not a["n"]:
            print(f"region {name:7s}: no samples")
            continue
        print(f"region {name:7s}: n={a['n']:5d}  angle mean|e| {a['mean_abs']:.3f} deg p95 {a['p95']:.3f}; "
              f"cart mean|e| {x['mean_abs']:.2f} mm p95 {x['p95']:.2f}")


def main(args):
    if not args.max_lag > 0 or not args.region_half_width > 0:
        raise CompareError("--max-lag and --region-half-width must be positive")
    with Outputs(inputs=[args.bag], directories=("report",), json=args.json, report=args.report) as outs:
        t_e, pos_e = read_joint_states(args.bag, args.encoder_topic)
        t_v, pos_v = read_joint_states(args.bag, args.vision_topic)
        summary, series = compare(t_e, pos_e, t_v, pos_v, max_lag=args.max_lag,
                                  region_half_width=args.region_half_width)
        if outs.json:
            with open(outs.json, "w") as fh:
                json.dump(jsonable(summary), fh, indent=2)
        page = None
        if outs.report:
            from .report import write_report

            page = Path(args.report) / Path(write_report(summary, series, outs.report, source=str(args.bag))).name
    _print_summary(summary)
    if page:
        print(f"report: {page}")
    return 0
