"""A delay between samples on the independent generator: the cost along the delay, and its fits.

Usage::

    python benchmarks/diagnose_delay_scan.py scan [--delay 0.003] [--duration 20]
    python benchmarks/diagnose_delay_scan.py on-top

``scan``: a recording of ``tests/independent_plant.py`` (thesis bench, 500 Hz voltage steps,
seed 14) with only an input delay; after the nominal refit, the fit-part cost at the refit's
parameters and states for delays 0 .. 6 ms, then the delay's own fit (its grid, nominal
parameters refitted with it).  ``on-top``: the ``delay_3ms+cart_coulomb`` case of
``diagnose_independent.py``; the cart Coulomb friction is fitted first, then the delay on top of
it, and the delay's evidence against the friction-only model is printed.
"""
import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
sys.path.insert(0, str(Path(__file__).resolve().parent))


def _engine(rec, rig):
    from ipb_sim.diagnose.candidates import Engine
    from ipb_sim.diagnose.pipeline import _specs_for
    from ipb_sim.diagnose.refit import quantisation_rms
    specs = _specs_for(rig)
    return Engine(rig, rec, specs, quantisation_rms(rig), 0.7,
                  model_specs={k: v for k, v in specs.items() if not v.structural})


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=("scan", "on-top"))
    parser.add_argument("--delay", type=float, default=0.003)
    parser.add_argument("--duration", type=float, default=20.0)
    args = parser.parse_args(argv)
    from ipb_msgs.rig import load_rig
    from ipb_sim.diagnose.data import uniform_recording
    from ipb_sim.diagnose.search import candidate
    if args.what == "scan":
        from independent_plant import THESIS, Generator, voltage_steps
        rate = 500.0
        u = voltage_steps(int(rate * args.duration), rate, np.random.default_rng(14))
        t, q, u = Generator(THESIS, {"delay": args.delay}, rate_hz=rate, seed=14).record(u, (0.0, 0.0, 0.0, 0.0))
        engine = _engine(uniform_recording(t, q, t, u, name="delay"), load_rig("thesis"))
        nominal = engine.nominal()
        model = engine.model_for(("input_delay",))
        prob = engine.problem(model)
        values = engine.translate(nominal.values, nominal.model, model)
        for d in np.arange(0.0, 6.01, 0.5) * 1e-3:
            r = prob._residual_vector({**values, "input_delay.delay": d}, nominal.states)
            print(f"delay {d * 1e3:4.1f} ms: fit-part cost at the refit point {r @ r:12.1f}", flush=True)
        fit = engine.fit(("input_delay",), nominal, grid_effect="input_delay")
        print(f"delay fitted alone: {fit.values['input_delay.delay'] * 1e3:.3f} ms (true {args.delay * 1e3:g}); "
              f"fit-part cost {fit.train_cost:.1f} (nominal {nominal.train_cost:.1f})")
        return 0
    from diagnose_independent import _rig, make_recording
    t, q, u, _, bench = make_recording("delay_3ms+cart_coulomb")
    engine = _engine(uniform_recording(t, q, t, u, name="delay+friction"), _rig(bench))
    nominal = engine.nominal()
    friction = engine.fit(("cart_coulomb_friction",), nominal, grid_effect="cart_coulomb_friction")
    both = engine.fit(("cart_coulomb_friction", "input_delay"), friction, grid_effect="input_delay")
    ev = candidate(engine, "input_delay", both, friction).evidence
    print(f"friction alone {friction.values['cart_coulomb_friction.force']:.3f} N; with the delay on top: "
          f"delay {both.values['input_delay.delay'] * 1e3:.3f} ms, friction "
          f"{both.values['cart_coulomb_friction.force']:.3f} N; held-out gain {ev['heldout_improvement']:.3f}, "
          f"t {ev['heldout_t']:.1f}, LR {ev['heldout_lr']:.1f}, dBIC {ev['delta_bic']:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
