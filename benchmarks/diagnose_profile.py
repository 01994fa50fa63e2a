"""Where the whole diagnosis spends its CPU: per phase, LM Jacobians, plant simulations, peak memory.

Usage::

    taskset -c 1 python benchmarks/diagnose_profile.py --loop open|closed --duration 40 [--cache DIR] [--cprofile 25]
        [--progress] [--whole]

Makes the recording of ``diagnose_cost_scaling.py`` (``open``: thesis rig, voltage steps
while swinging; ``closed``: the ``upgraded`` rig balanced by LQR with set-point steps and
dither; both without a hidden effect, so every candidate and the pair search run), warms the
compiled integrators on a 2 s slice, then runs ``ipb_sim.diagnose.pipeline.diagnose`` once and
prints, in CPU seconds of this process (``time.process_time``: other load does not count),
the nominal refit, the single-effect fits, the pair fits, the held-out scoring inside each,
the Levenberg-Marquardt calls (Jacobians, plant simulations), the whole diagnosis over the
recording's length, and the peak resident memory (``ru_maxrss``).  One thread: set
``OMP_NUM_THREADS=1`` (the script does) and pin it to a core with ``taskset``.
"""
import argparse
import collections
import os
import pickle
import resource
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")


def _instrument():
    """Wrap the phases; returns ``(phase_stats, lm_calls, sims)`` filled while the diagnosis runs."""
    import ipb_sim.diagnose.candidates as cands
    import ipb_sim.diagnose.search as search
    import ipb_sim.diagnose.shooting as sh
    import ipb_sim.diagnose.stretch as stretch
    stats = collections.defaultdict(lambda: [0, 0.0])
    stack, lm_calls, sims = [], [], [0]

    def wrap(owner, name, label):
        fn = getattr(owner, name)

        def timed(*a, **k):
            stack.append(label)
            c0 = time.process_time()
            try:
                return fn(*a, **k)
            finally:
                s = stats["/".join(stack)]
                s[0] += 1
                s[1] += time.process_time() - c0
                stack.pop()
        setattr(owner, name, timed)

    wrap(cands.Engine, "_nominal", "nominal refit")
    wrap(cands.Engine, "fit", "candidate fit")
    wrap(cands.Engine, "holdout", "held-out scoring")
    wrap(search, "try_pairs", "pairs")
    wrap(stretch, "prescreen", "stretch")
    real_sim, real_lm = sh.ShootingProblem.simulate, sh.levenberg_marquardt

    def sim(self, *a, **k):
        sims[0] += 1
        return real_sim(self, *a, **k)

    def lm(fun, jac, x0, *a, **k):
        c0, s0 = time.process_time(), sims[0]
        res = real_lm(fun, jac, x0, *a, **k)
        lm_calls.append(("/".join(stack), res.njev, sims[0] - s0, time.process_time() - c0))
        return res
    sh.ShootingProblem.simulate, sh.levenberg_marquardt = sim, lm
    return stats, lm_calls, sims


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--loop", choices=("open", "closed"), default="open")
    parser.add_argument("--duration", type=float, default=40.0)
    parser.add_argument("--cache", help="folder to keep the generated recording in (re-used)")
    parser.add_argument("--cprofile", type=int, metavar="N",
                        help="also run the diagnosis under cProfile and print its N costliest functions "
                             "by own time (the phase CPU seconds then include cProfile's overhead)")
    parser.add_argument("--progress", action="store_true", help="print the diagnosis's progress lines")
    parser.add_argument("--whole", action="store_true",
                        help="every candidate on all data (ipb diagnose --whole: no stretch on long recordings)")
    args = parser.parse_args(argv)
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from diagnose_cost_scaling import _recording
    from ipb_msgs.rig import load_rig
    from ipb_sim.diagnose.pipeline import diagnose
    path = args.cache and os.path.join(args.cache, f"rec_{args.loop}_{args.duration:.0f}.pkl")
    if path and os.path.exists(path):
        with open(path, "rb") as f:
            rec, rig_name = pickle.load(f)
    else:
        rec, rig_name = _recording(args.duration, args.loop)
        if path:
            with open(path, "wb") as f:
                pickle.dump((rec, rig_name), f)
    rig = load_rig(rig_name)
    diagnose(rec.slice(0, int(2.0 / rec.dt)), rig, effects=["belt_compliance", "track_tilt"])  # compile
    stats, lm_calls, sims = _instrument()
    profiler = None
    if args.cprofile:
        import cProfile
        profiler = cProfile.Profile()
        profiler.enable()
    c0 = time.process_time()
    diag = diagnose(rec, rig, progress=print if args.progress else None, whole=args.whole)
    cpu = time.process_time() - c0
    if profiler is not None:
        profiler.disable()
    found = [f["effect"] for f in diag.result["findings"]] or "none"
    print(f"{args.loop} loop, {args.duration:.0f} s: whole diagnosis {cpu:.1f} s CPU = "
          f"{cpu / args.duration:.2f} x the recording; {sims[0]} plant simulations; findings {found}; "
          f"peak memory {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
    for phase, (n, c) in sorted(stats.items()):
        print(f"  {phase:48s} {n:4d} calls {c:8.1f} s CPU ({100 * c / cpu:4.1f} %)")
    by = collections.defaultdict(lambda: [0, 0, 0, 0.0])
    for where, njev, ns, c in lm_calls:
        row = by[where or "pushes scan"]
        row[0] += 1
        row[1] += njev
        row[2] += ns
        row[3] += c
    for where, (n, njev, ns, c) in sorted(by.items()):
        print(f"  LM in {where:42s} {n:4d} calls {njev:5d} Jacobians {ns:6d} simulations {c:8.1f} s CPU")
    if profiler is not None:
        import pstats
        pstats.Stats(profiler).sort_stats("tottime").print_stats(args.cprofile)
    return 0


if __name__ == "__main__":
    sys.exit(main())
