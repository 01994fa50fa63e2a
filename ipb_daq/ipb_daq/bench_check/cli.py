"""Check a bench on its first day through the DAQ link: encoders, motor, switches, dead band, belt, link.

``ipb bench check --port DEV --rig RIG --out DIR`` runs a guided, safe
sequence (see ipb_daq.bench_check.check); it asks for a hand only where one
is needed, prints PASS/FAIL with the cause and the fix for each step and
writes DIR/check.json and DIR/index.html.  The motor is never left driven:
0 V and BRAKE on every exit (the end, Ctrl-C, a DAQ that stops answering).
No ROS needed.  Exit status 0 if every step passed, 1 if one failed, 2 on bad input.
"""
import datetime
import time

from ipb_msgs.errors import UsageError

from .check import BenchCheck
from .link import SerialBenchLink
from .prompts import AskStudent, FifoHand, NoHand
from .report import summary, write_report
from .session import BenchSession


def add_arguments(parser):
    parser.add_argument("action", choices=["check"], help="check: the guided first-day check")
    parser.add_argument("--port", required=True, help="serial device of the DAQ (or an emulator's pty link)")
    parser.add_argument("--baud", type=int, default=1_000_000, help="baud rate [bit/s]")
    parser.add_argument("--rig", default="upgraded", help="rig preset or YAML the bench should be (default %(default)s)")
    parser.add_argument("--out", required=True, help="output directory (check.json, index.html)")
    parser.add_argument("--yes", action="store_true", help="answer the confirmation before driving with yes")
    parser.add_argument("--hand", choices=["ask", "skip"], default="ask",
                        help="ask: prompt the student for the hand steps; skip: no hand (those steps SKIP)")
    parser.add_argument("--hand-fifo", default="", metavar="PATH",
                        help="the emulator's --hand-fifo: its emulated hand does the hand steps")
    parser.add_argument("--max-deadband", type=float, default=1.0,
                        help="largest breakaway voltage that passes [V] (default %(default)s)")
    parser.add_argument("--record", default="", metavar="OUT.mcap", help="also write the session as a bag")


def prompter_for(args):
    """The prompter the options ask for."""
    if args.hand_fifo:
        return FifoHand(args.hand_fifo)
    if args.hand == "skip":
        if not args.yes:
            raise UsageError("--hand skip needs --yes (nobody to confirm at the bench)")
        return NoHand()
    return AskStudent(yes=args.yes)


def main(args):
    from ipb_msgs.rig import load_rig
    if not args.max_deadband > 0:
        raise UsageError("--max-deadband must be > 0 V")
    rig = load_rig(args.rig)
    if rig.actuator is None or rig.actuator.get("type") != "dc_motor":
        raise UsageError(f"rig {rig.name}: the bench check needs a dc_motor actuator")
    prompter = prompter_for(args)
    link = SerialBenchLink(args.port, args.baud)
    try:
        with BenchSession(link, rig) as session:
            session.connect()
            check = BenchCheck(session, prompter, rig, args.max_deadband)
            try:
                results = check.run()
            except KeyboardInterrupt:
                session.safe_stop()
                print("ipb bench check: interrupted; motor at 0 V and braked")
                results = check.results
            if args.record:
                session.save_bag(args.record)
            meta = {"rig": rig.name, "port": args.port, "date": datetime.datetime.now().isoformat(timespec="seconds"),
                    "bench_time_s": session.t, "wall_time_s": time.monotonic() - session.wall_start,
                    "bench_time_by_phase": session.bench_time_by_phase}
    finally:
        link.close()
    path = write_report(args.out, results, meta, check.facts)
    verdict, counts = summary(results)
    print(f"ipb bench check: {verdict} ({', '.join(f'{v} {k}' for k, v in sorted(counts.items()))}); "
          f"bench time {meta['bench_time_s']:.1f} s; report {path.parent / 'index.html'}")
    return 0 if verdict == "PASS" else 1
