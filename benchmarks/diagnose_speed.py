"""Time ``ipb diagnose`` on a 40 s, 500 Hz recording with every catalogue effect applicable.

Usage: ``python benchmarks/diagnose_speed.py [--effects JSON] [--duration 40]``, or
``python benchmarks/diagnose_speed.py --bag REC.mcap --rig upgraded`` for a recording on disk
(e.g. a 40 s balancing run: ``ipb bench-suite DIR --closed-loop --duration 40 --only
pendulum_coulomb_friction_1``).  The
recording is a suite-style ``steps_swing`` case (voltage steps while the
pendulum swings, so the cart reverses and every effect can be tried) with a
Coulomb pivot friction hidden in it.  It prints the wall time of the whole
diagnosis in this process, numba compiles included, and of each stage as the
progress lines report them, and the load average it ran at (the machine is
shared), with the CPU seconds of this process (what the load does not inflate).
``--effects '[]'`` times a null recording, where no single effect is
a finding and the pair search (up to 6 pair fits) runs too.
"""
import argparse
import json
import os
import sys
import time


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=40.0)
    parser.add_argument("--seed", type=int, default=11)
    parser.add_argument("--effects", default='[{"name": "pendulum_coulomb_friction", "torque": 2e-4}]',
                        help="hidden effects as a JSON list of rig effects entries")
    parser.add_argument("--bag", help="diagnose this MCAP recording instead of generating one")
    parser.add_argument("--rig", default="thesis", help="rig of --bag (default thesis)")
    args = parser.parse_args(argv)
    t0 = time.monotonic()
    from ipb_sim.diagnose import suite
    from ipb_sim.diagnose.data import load_bag_recording, uniform_recording
    from ipb_sim.diagnose.pipeline import diagnose
    from ipb_msgs.rig import load_rig
    if args.bag:
        rec = load_bag_recording(args.bag)
    else:
        case = suite.Case("speed", json.loads(args.effects), "steps_swing", args.seed, duration=args.duration)
        stamps, q, t_u, u, _ = suite.simulate_case(case)
        rec = uniform_recording(stamps, q, t_u, u, name="speed")
    t1 = time.monotonic()
    c1 = time.process_time()
    print(f"recording generated in {t1 - t0:.1f} s ({rec.t.size} samples)")

    def say(msg):
        print(f"[{time.monotonic() - t1:6.1f} s] {msg}", flush=True)

    diag = diagnose(rec, load_rig(args.rig if args.bag else "thesis"), progress=say)
    t2 = time.monotonic()
    cpu = time.process_time() - c1
    tried = [c["effect"] for c in diag.result["fit"]["candidates"] if "skipped" not in c]
    print(f"diagnosis of {rec.duration:.0f} s at {1 / rec.dt:.0f} Hz: {t2 - t1:.1f} s wall, {cpu:.1f} s CPU "
          f"({len(tried)} effects tried: {', '.join(tried)}); findings: "
          f"{[f['effect'] for f in diag.result['findings']]}; pairs tried {len(diag.result['fit']['pairs'])}")
    print("load average (1, 5, 15 min) at the end: " + ", ".join(f"{v:.2f}" for v in os.getloadavg()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
