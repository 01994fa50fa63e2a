"""Cost of the diagnoser's fits against the recording length (issue 10: linear, not faster).

Usage::

    python benchmarks/diagnose_cost_scaling.py [--durations 40 160 600] [--loop open|closed] [--full]

For each duration it makes one recording (``open``: the thesis rig driven by
voltage steps while swinging, the open-loop suite's generator; ``closed``:
the ``upgraded`` rig balanced by LQR with set-point steps and dither, the
closed-loop suite's generator), then times the nominal refit (the fit every
candidate repeats: multiple shooting, sparse Jacobian, LM) and one candidate
fit (pivot Coulomb friction from its grid) in CPU seconds of this process
(``time.process_time``, not disturbed by other load) and wall seconds, and
prints the cost per recorded second and its ratio to the shortest duration's.
Linear cost: the per-second column stays flat.  With ``--full`` it also times
the whole diagnosis (``ipb_sim.diagnose.pipeline.diagnose``, defaults: the
search, pairs, the converged final model and the held-out scoring) and
prints its CPU and wall seconds over the recording's length (the issue's aim:
no longer than the recording itself, ratio <= 1).
"""
import argparse
import os
import sys
import time

import numpy as np


def _recording(duration, loop):
    from ipb_sim.diagnose.data import uniform_recording
    if loop == "closed":
        from ipb_control.suite_closed_loop import ClosedLoopCase, simulate_case
        case = ClosedLoopCase("scaling", [], "steps", 11, duration)
        st, q, tu, u, _ = simulate_case(case)
        return uniform_recording(st, q, tu, u, name=f"closed {duration:.0f} s"), "upgraded"
    from ipb_sim.diagnose.suite import Case, simulate_case
    case = Case("scaling", [], "steps_swing", 11, duration)
    st, q, tu, u, _ = simulate_case(case)
    return uniform_recording(st, q, tu, u, name=f"open {duration:.0f} s"), "thesis"


def _time(fn):
    c0, w0 = time.process_time(), time.monotonic()
    out = fn()
    return out, time.process_time() - c0, time.monotonic() - w0


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--durations", type=float, nargs="+", default=[40.0, 160.0, 600.0])
    parser.add_argument("--loop", choices=("open", "closed"), default="open")
    parser.add_argument("--full", action="store_true", help="also time the whole diagnosis")
    args = parser.parse_args(argv)
    from ipb_sim.diagnose.candidates import Engine
    from ipb_sim.diagnose.pipeline import _specs_for
    from ipb_sim.diagnose.refit import quantisation_rms, segment_length, stride_for
    from ipb_msgs.rig import load_rig
    rows, full = [], []
    for duration in args.durations:
        rec, rig_name = _recording(duration, args.loop)
        rig = load_rig(rig_name)
        specs = _specs_for(rig)
        engine = Engine(rig, rec, specs, quantisation_rms(rig), 0.7,
                        model_specs={k: v for k, v in specs.items() if not v.structural})
        model = engine.model_for(())
        model.plant.simulate([0.0, 0.0, 0.0, 0.0], np.arange(0.0, 0.1, 0.002), np.zeros(50))  # compile
        nominal, c_nom, w_nom = _time(engine.nominal)
        _, c_cand, w_cand = _time(lambda: engine.fit(("pendulum_coulomb_friction",), nominal,
                                                     grid_effect="pendulum_coulomb_friction"))
        seg = segment_length(model, rec)
        nseg = int(round(0.7 * duration / seg))
        rows.append((duration, c_nom, w_nom, c_cand, w_cand, nseg, stride_for(engine.train)))
        print(f"{duration:6.0f} s: nominal refit {c_nom:7.1f} s CPU ({w_nom:7.1f} s wall), one candidate fit "
              f"{c_cand:7.1f} s CPU ({w_cand:7.1f} s wall); {nseg} segments of {seg:.2f} s, stride "
              f"{stride_for(engine.train)}", flush=True)
        if args.full:
            from ipb_sim.diagnose.pipeline import diagnose
            diag, c_all, w_all = _time(lambda: diagnose(rec, rig))
            found = [f["effect"] for f in diag.result["findings"]] or "none"
            full.append((duration, c_all, w_all))
            print(f"{duration:6.0f} s: whole diagnosis {c_all:7.1f} s CPU ({w_all:7.1f} s wall) = "
                  f"{c_all / duration:.2f} (wall {w_all / duration:.2f}) x the recording; findings {found}",
                  flush=True)
    base = rows[0]
    print(f"\n{args.loop} loop; CPU seconds per recorded second (ratio to {base[0]:.0f} s); "
          f"load average {os.getloadavg()[0]:.1f}")
    print(f"{'duration':>9s} {'refit/s':>9s} {'ratio':>6s} {'cand/s':>9s} {'ratio':>6s}")
    for d, c_nom, _, c_cand, _, _, _ in rows:
        print(f"{d:9.0f} {c_nom / d:9.3f} {c_nom / d / (base[1] / base[0]):6.2f} {c_cand / d:9.3f} "
              f"{c_cand / d / (base[3] / base[0]):6.2f}")
    for d, c_all, w_all in full:
        print(f"whole diagnosis of {d:.0f} s: {c_all / d:.2f} CPU s per recorded s (wall {w_all / d:.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
