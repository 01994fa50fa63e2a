"""Issue 23: motor identification on the independently written generator, hidden constants +-30 %.

    python benchmarks/bench_identify_independent.py --draws 20 --out out/identify_independent.json

The recordings come from ``tests/independent_plant.py`` (no ipb_sim code:
its own equations, integrator and encoder model), the upgraded motor with
Kt, Kb, R, Jm, Dm each drawn uniformly within +-30 % (seeded), driven by
the experiment's designed levels (``ipb_sim.identify.experiment.design``,
both directions, held as long as on the bench) at 500 Hz.  For each
identifiable combination: the relative error, the standardized error
``(fit - truth) / stderr`` and whether the stated 95 % interval covers the
truth.
"""
import argparse
import json
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))

from independent_plant import THESIS, Generator  # noqa: E402
from ipb_msgs.rig import load_rig  # noqa: E402
from ipb_sim.identify import experiment  # noqa: E402
from ipb_sim.identify.pipeline import identify  # noqa: E402
from ipb_sim.identify.steps import from_arrays  # noqa: E402

KEYS = ("b", "c", "M_r", "t_mech")
GEAR = 6.25 / 70  # the upgraded rig's gearbox against the thesis's (rigs/upgraded.yaml)


def draw(seed, rate=500.0):
    """Steps of one hidden motor and the true combinations."""
    rng = np.random.default_rng(seed)
    f = rng.uniform(0.7, 1.3, 5)
    bench = dict(THESIS, Kt=0.7007 * GEAR * f[0], Kb=0.7007 * GEAR * f[1], R=4.5562 * f[2],
                 Jm=0.011355 * GEAR ** 2 * f[3], Dm=0.0074356 * GEAR ** 2 * f[4])
    plan = experiment.design(load_rig("upgraded"))
    u = [np.zeros(int(0.3 * rate))]
    for level in plan.levels:
        for sign in (1, -1):
            u.append(np.full(int(plan.hold * rate), sign * level))
        u.append(np.zeros(int(0.6 * rate)))
    t, q, u = Generator(bench, rate_hz=rate).record(np.concatenate(u))
    r = bench["r"]
    b = bench["Kt"] / (bench["R"] * r)
    c = (bench["Kt"] * bench["Kb"] / bench["R"] + bench["Dm"]) / r ** 2
    m_r = bench["Jm"] / r ** 2
    mass = bench["cart_mass"] + bench["m"] + m_r
    truth = {"b": b, "c": c, "M_r": m_r, "t_mech": mass / (c + bench["cart_viscous"])}
    return from_arrays(t, q[:, 0], q[:, 1], u), truth


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=20)
    ap.add_argument("--out", default="out/identify_independent.json")
    args = ap.parse_args()
    rig = load_rig("upgraded")
    rows = []
    for seed in range(args.draws):
        steps, truth = draw(seed)
        doc, _, _, _ = identify(steps, rig, log=lambda _l: None)
        row = {"seed": seed, "discarded": len(doc["discarded"])}
        for k in KEYS:
            c = doc["combinations"][k]
            row[k] = {"value": c["value"], "stderr": c["stderr"], "truth": truth[k],
                      "rel_err": c["value"] / truth[k] - 1, "z": (c["value"] - truth[k]) / c["stderr"]}
        rows.append(row)
        print(f"seed {seed}: " + ", ".join(f"{k} {100 * row[k]['rel_err']:+.2f} % (z {row[k]['z']:+.1f})"
                                           for k in KEYS), flush=True)
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w") as f:
        json.dump(rows, f, indent=1)
    for k in KEYS:
        err = np.array([abs(r[k]["rel_err"]) for r in rows])
        z = np.array([r[k]["z"] for r in rows])
        print(f"{k}: max |err| {100 * err.max():.2f} %, median {100 * np.median(err):.3f} %, "
              f"covered {int(np.sum(np.abs(z) <= 1.96))}/{len(rows)}, RMS z {math.sqrt(np.mean(z ** 2)):.2f}")


if __name__ == "__main__":
    main()
