"""The term search's parameter-constancy test applied to every fitted parameter of a recording's model.

    nice -n 10 .venv/bin/python benchmarks/diagnose_constancy_of_findings.py REC.mcap [--rig RIG]

Runs ``ipb diagnose --discover`` on ``REC.mcap`` and then
:func:`ipb_sim.diagnose.discover.constancy.check` on each free parameter of
the model the term search started from (the nominal refit plus the catalogue
findings): the parameter refitted alone on the held-out part against its
fit-part value, in conditional standard errors.  The diagnoser applies the
test to discovered terms only; this shows how the same test judges the
parameters of physics the model already has (on a simulation they are
constant by construction, on a real bench the gap measures how approximate
the model's forms are).  Prints one row per parameter.
"""
import argparse
import warnings


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bag")
    ap.add_argument("--rig", default="thesis")
    args = ap.parse_args()
    warnings.filterwarnings("ignore", module="pysindy")
    from ipb_msgs.rig import load_rig
    import ipb_sim.diagnose.pipeline as pipeline
    from ipb_sim.diagnose.data import load_bag_recording
    from ipb_sim.diagnose.discover import constancy
    from ipb_sim.diagnose.errors import DiagnoseError

    seen = {}
    run = pipeline.discovery.run

    def keep(engine, base, *a, **k):  # the engine and the search's starting model, for the test below
        seen["engine"], seen["base"] = engine, base
        return run(engine, base, *a, **k)

    pipeline.discovery.run = keep
    rig = load_rig(args.rig)
    rec = load_bag_recording(args.bag, needs_input=rig.actuator is not None and not rig.cart_fixed)
    pipeline.diagnose(rec, rig, discover=True)
    engine, base = seen["engine"], seen["base"]
    print(f"model: nominal refit + {', '.join(base.effects) or 'no catalogue findings'}")
    print("| parameter | fit part | held-out part alone | held-out / fit | z | verdict |")
    print("|---|---|---|---|---|---|")
    for name in base.cov_names:
        try:
            c = constancy.check(engine, base, name)
        except DiagnoseError as exc:
            print(f"| {name} | - | - | - | - | not refitted: {exc} |")
            continue
        print(f"| {name} | {c.fit:.4g} ± {c.fit_stderr:.2g} | {c.heldout:.4g} ± {c.heldout_stderr:.2g} | "
              f"{1 + c.drift:.3f} | {c.z:+.1f} | {'constant' if c.constant else 'NOT CONSTANT'} |")


if __name__ == "__main__":
    main()
