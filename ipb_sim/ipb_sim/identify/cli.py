"""Identify the motor: a designed excitation through the DAQ (or a recording), fitted with standard errors.

``ipb identify motor --port DEV --rig RIG --out DIR`` plays voltage steps
both ways inside the soft limits (the pendulum hanging free, or removed),
records them (DIR/excitation.mcap) and fits the actuator;
``ipb identify motor REC.mcap --rig RIG --out DIR`` fits a recording.
Writes DIR/identified.yaml (a complete rig), DIR/identification.json and
DIR/index.html.  ``--resistance`` (multimeter) and ``--no-load-current``
split the constants the encoders cannot tell apart.
"""
import math
import time

from ipb_msgs.errors import IpbError, UsageError

from .errors import IdentifyError


def add_arguments(parser):
    parser.add_argument("what", choices=["motor"], help="motor: the actuator section of the rig")
    parser.add_argument("recording", nargs="?", default=None, help="a bag to fit offline (else --port)")
    parser.add_argument("--port", default=None, help="serial device of the DAQ: run the experiment")
    parser.add_argument("--baud", type=int, default=1_000_000, help="baud rate [bit/s]")
    parser.add_argument("--rig", default="upgraded", help="rig preset or YAML (default %(default)s)")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--check", default=None, metavar="check.json",
                        help="the bench check of this power-up: its switch counts give the centre")
    parser.add_argument("--resistance", type=float, default=None, help="Ra measured with a multimeter [ohm]")
    parser.add_argument("--no-load-current", type=float, default=None, help="current at a steady run [A]")
    parser.add_argument("--no-load-voltage", type=float, default=None, help="voltage of that run [V] (default: supply)")
    parser.add_argument("--datasheet", default=None, help="rig YAML whose actuator is the datasheet (white-box) model")
    parser.add_argument("--max-swing", type=float, default=45.0, help="discard steps swinging over this [deg]")
    parser.add_argument("--yes", action="store_true", help="do not ask before driving the motor")


def _run_experiment(args, rig):
    from pathlib import Path

    from ipb_daq.bench_check.link import SerialBenchLink
    from ipb_daq.bench_check.prompts import AskStudent, CONFIRM_TEXT
    from ipb_daq.bench_check.session import BenchSession

    from . import experiment
    if not AskStudent(yes=args.yes).confirm(CONFIRM_TEXT):
        raise UsageError("not confirmed: nothing driven")
    link = SerialBenchLink(args.port, args.baud)
    try:
        with BenchSession(link, rig) as session:
            session.connect()
            try:
                steps = experiment.run(session, rig, args.check)
            except IpbError:
                raise
            except (KeyError, ValueError) as exc:  # a check.json of another shape, a switch not found
                raise IdentifyError(str(exc)) from None
            Path(args.out).mkdir(parents=True, exist_ok=True)
            session.save_bag(str(Path(args.out) / "excitation.mcap"))
            return steps, session.t, session.bench_time_by_phase
    finally:
        link.close()


def _load_recording(path):
    from ..diagnose.data import load_bag_recording
    from ..diagnose.errors import DiagnoseError
    from .steps import from_arrays
    try:
        rec = load_bag_recording(path)
    except DiagnoseError as exc:
        raise IdentifyError(str(exc)) from None
    return from_arrays(rec.t, rec.q[:, 0], rec.q[:, 1], rec.u)


def main(args):
    from ipb_msgs.rig import load_rig

    from . import report
    from .pipeline import identify
    if (args.recording is None) == (args.port is None):
        raise UsageError("give a recording or --port (one of them)")
    rig = load_rig(args.rig)
    if rig.actuator is None or rig.actuator.get("type") != "dc_motor":
        raise UsageError(f"rig {rig.name}: identify motor needs a dc_motor actuator")
    datasheet = load_rig(args.datasheet) if args.datasheet else None
    start = time.monotonic()
    if args.port:
        steps, bench_s, phases = _run_experiment(args, rig)
        source = f"{args.port} (recorded to {args.out}/excitation.mcap)"
    else:
        steps, bench_s, phases = _load_recording(args.recording), 0.0, {}
        source = args.recording
    doc, rig_out, held_out, models = identify(steps, rig, math.radians(args.max_swing), args.resistance,
                                              args.no_load_current, args.no_load_voltage, datasheet, source)
    doc.update(bench_time_s=bench_s, bench_time_by_phase=phases, wall_time_s=time.monotonic() - start)
    out = report.write(args.out, doc, rig_out, held_out, models)
    c = doc["combinations"]
    print(f"ipb identify motor: Kt/(Ra r) = {c['b']['value']:.4g} N/V, damping {c['c']['value']:.4g} N s/m, "
          f"Jm/r^2 = {c['M_r']['value']:.4g} kg, t_mech = {c['t_mech']['value'] * 1000:.1f} ms, "
          f"dead band {c['u0']['value']:.3f} V; held-out steady error {doc['held_out']['fitted']['steady_pct']:.2f} % "
          f"(rig file {doc['held_out']['rig file']['steady_pct']:.2f} %)")
    for line in doc["undetermined"] + doc["discarded"]:
        print(f"ipb identify motor: {line}")
    print(f"ipb identify motor: wrote {out}/identified.yaml, identification.json, index.html")
    return 0
