"""Issue 24's closed-loop misses on the project's closed-loop generator: one 60 s balancing run each.

Usage::

    python benchmarks/diagnose_closed_loop_misses.py delay3ms+cart_coulomb|deadzone0.2 [--seed 21]

Simulates a ``ClosedLoopCase`` (the ``upgraded`` rig balanced by LQR with set-point steps and
dither, ``ipb_control.suite_closed_loop``) with the named hidden effects, diagnoses it with the
default settings and prints the progress lines (CPU seconds first), the CPU time and every finding
with its parameters and 1-sigma errors.
"""
import argparse
import json
import sys
import time

CASES = {
    "delay3ms+cart_coulomb": [{"name": "input_delay", "delay": 0.003},
                              {"name": "cart_coulomb_friction", "force": 0.2}],
    "deadzone0.2": [{"name": "voltage_deadzone", "threshold": 0.2}],
}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("case", choices=sorted(CASES))
    parser.add_argument("--seed", type=int, default=21)
    parser.add_argument("--duration", type=float, default=60.0)
    args = parser.parse_args(argv)
    from ipb_control.suite_closed_loop import ClosedLoopCase, simulate_case
    from ipb_msgs.rig import load_rig
    from ipb_sim.diagnose.data import uniform_recording
    from ipb_sim.diagnose.pipeline import diagnose
    case = ClosedLoopCase(args.case, CASES[args.case], "steps", args.seed, args.duration)
    stamps, q, t_u, u, _ = simulate_case(case)
    rec = uniform_recording(stamps, q, t_u, u, name=args.case)
    c0 = time.process_time()
    diag = diagnose(rec, load_rig("upgraded"),
                    progress=lambda m: print(f"{time.process_time() - c0:7.1f} {m}", flush=True))
    print(f"CPU {time.process_time() - c0:.1f} s")
    for f in diag.result["findings"]:
        print("finding", f["effect"], json.dumps(f["parameters"]), json.dumps(f["stderr"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
