"""Concealed-effect benchmark suite: recordings of the thesis rig with known hidden physics.

Every case is the thesis rig (or the rig given) plus the case's ``effects``
(rig ``effects:`` entries, so the truth is a rig file the simulator accepts),
with nominal parameters perturbed a little (the diagnoser must refit them),
driven by one excitation and sensed as the bench senses:

* 500 Hz samples whose true sampling instants jitter (Gaussian, 50 us RMS,
  clipped at 200 us) and are stamped with that instant;
* positions quantised by :class:`ipb_sim.sensors.Encoders`;
* the commanded voltage logged at the 500 Hz control ticks.

Excitations: ``swing`` (released from an angle, 0 V), ``steps`` (random
voltage steps), ``chirp`` (a 0.2 .. 2 Hz sweep), ``steps_swing`` (steps while
swinging).  Sizes are chosen so that every effect case is concealed by at
least one of the issue's two criteria (``benchmarks/diagnose_concealment.py``: refit residual
within 2x the encoder noise, or the effect's aggregates reproduced by the refit
nominal model); the scoring script measures and prints both per case.
"""
import dataclasses
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..plant import Plant
from ipb_msgs.rig import load_rig
from ..sensors import Encoders

RATE_HZ = 500.0
JITTER_S = 50e-6


@dataclass
class Case:
    """One suite recording: truth effects, excitation and seed."""

    name: str
    effects: list
    excitation: str
    seed: int
    duration: float = 24.0
    perturb: dict = field(default_factory=dict)


def excitation(kind, t, rng, u_max=12.0):
    """Input [V] and initial angle [rad] of an excitation ``kind`` at times ``t``."""
    u = np.zeros_like(t)
    theta0 = 0.0
    if kind in ("swing", "steps_swing"):
        theta0 = rng.uniform(0.6, 1.2) * rng.choice([-1, 1])
    if kind in ("steps", "steps_swing"):
        k, level = 0.5, 0.0
        while k < t[-1]:
            hold = rng.uniform(1.0, 2.5)
            level = rng.choice([-1, 1]) * rng.uniform(2.0, 6.0) if level == 0 or rng.random() < 0.8 else 0.0
            u[(t >= k) & (t < k + hold)] = level
            k += hold
    if kind == "chirp":
        f0, f1 = 0.2, 2.0
        phase = 2 * math.pi * (f0 * t + (f1 - f0) * t ** 2 / (2 * t[-1]))
        u = rng.uniform(3.0, 5.0) * np.sin(phase)
        u[t < 0.5] = 0.0
    return np.clip(u, -u_max, u_max), theta0


def perturbation(rng):
    """Small deviations of the nominal parameters the refit has to find (multiplicative)."""
    return {"pendulum.viscous_friction": float(rng.uniform(0.7, 1.3)),
            "actuator.torque_constant": float(rng.uniform(0.95, 1.05)),
            "actuator.back_emf_constant": float(rng.uniform(0.95, 1.05)),
            "pendulum.inertia_com": float(rng.uniform(0.97, 1.03))}


def true_rig(base, case):
    """The rig a case is simulated with: perturbed nominal values plus its effects."""
    over = {}
    data = base.to_dict()
    for key, factor in case.perturb.items():
        section, name = key.split(".")
        if data.get(section) and name in data[section]:
            over[key] = data[section][name] * factor
    over["effects"] = [dict(e) for e in case.effects]
    return base.with_overrides(over)


def simulate_case(case, base="thesis"):
    """Arrays of a case: ``(stamps, q_measured, t_u, u, truth_states)``."""
    base = load_rig(base)
    rng = np.random.default_rng(case.seed)
    if not case.perturb:
        case.perturb = perturbation(rng)
    t = np.arange(0.0, case.duration, 1.0 / RATE_HZ)
    u, theta0 = excitation(case.excitation, t, rng, base.voltage_limit)
    if any("random_share" in e for e in case.effects):  # h10open: random-size slips
        case.effects = resolve_random_slips(case, Plant(true_rig(base, _without_slips(case))),
                                            t, u, theta0, base)
    rig = true_rig(base, case)
    plant = Plant(rig)
    states = plant.simulate([0.0, theta0, 0.0, 0.0], t, u)
    jitter = np.clip(rng.normal(0.0, JITTER_S, t.size), -4 * JITTER_S, 4 * JITTER_S)
    jitter[0] = max(jitter[0], 0.0)
    stamps = t + jitter
    # Position at the jittered instant: first-order Taylor step from the grid sample
    # (|jitter| <= 200 us, so the second-order term is < 1e-7 rad at 5 rad/s^2).
    truth = states[:, :2] + jitter[:, None] * states[:, 2:4]
    measured = Encoders(base).quantize(plant.measure(stamps, truth))
    return stamps, measured, t, u, states


def _without_slips(case):
    return Case(case.name, [e for e in case.effects if "random_share" not in e], case.excitation,
                case.seed, case.duration, case.perturb)


def resolve_random_slips(case, plant, t, u, theta0, base):
    """The case's effects with each random slip entry replaced by explicit events.

    An entry ``{"name": "pendulum_encoder_slip", "random_share": p, "max_counts": c}``
    slips at each cart reversal of the (slip-free) true motion with probability
    ``p`` (at least one in the first 70 %, the diagnoser's fit part), by 1 .. ``c`` pivot counts of random
    sign (the thesis's stray counts, section 5.3.1); the events become ``time_k``/``size_k`` parameters, so the
    manifest holds the truth.  Its own random stream (seeded by the case) leaves
    the excitation and perturbation draws unchanged.
    """
    from ..effects.encoder_slip import MAX_EVENTS, event_params
    from ..effects import cart_reversal_times
    states = plant.simulate([0.0, theta0, 0.0, 0.0], t, u)
    rev = cart_reversal_times(t, states[:, 0])
    count = 2 * math.pi / base.encoders["counts_per_rev"]
    rng = np.random.default_rng(case.seed + 7919)
    out = []
    for spec in case.effects:
        if "random_share" not in spec:
            out.append(spec)
            continue
        hit = rev[rng.random(rev.size) < spec["random_share"]][:MAX_EVENTS]
        seen = rev[rev < 0.7 * t[-1]]  # what the diagnoser's fit part (70 %) can see
        if not np.any(hit < 0.7 * t[-1]) and seen.size:  # at least one slip there, else a null
            hit = np.sort(np.append(hit, seen[int(rng.integers(seen.size))]))[:MAX_EVENTS]
        sizes = rng.integers(1, int(spec.get("max_counts", 4)) + 1, hit.size) * rng.choice([-1, 1], hit.size)
        out.append({"name": "pendulum_encoder_slip", **event_params(hit, sizes * count)})
    return out


def write_case(case, folder, base="thesis", simulate=None):
    """Write ``<name>.mcap`` and return its manifest entry (``simulate`` defaults to :func:`simulate_case`)."""
    from ipb_msgs.bag import BagWriter
    from ipb_msgs import contract
    stamps, q, t_u, u, _ = (simulate or simulate_case)(case, base)
    path = Path(folder) / f"{case.name}.mcap"
    with BagWriter(path) as bag:
        j = 0
        for k in range(t_u.size):
            bag.write_float64(contract.MOTOR_VOLTAGE, t_u[k], u[k])
            bag.write_joint_state(contract.JOINT_STATES, stamps[k], q[k])
            j += 1
    entry = asdict(case)
    entry["bag"] = path.name
    return entry


# --- the suite ----------------------------------------------------------------------------

#: Effect -> (excitation, sizes) of the single-effect cases.  Sizes are small enough that a
#: nominal refit nearly absorbs them (see the scoring script's concealment column).
SINGLE = {
    "pendulum_coulomb_friction": ("swing", [{"torque": v} for v in (1.3e-4, 2e-4, 2.6e-4)]),
    # 4.5e-5 in the middle was concealed by neither criterion (refit residual 2.14x the noise,
    # decay time 1.1 % off at z = 2.02): 4e-5 instead.
    "pendulum_air_drag": ("swing", [{"coefficient": v} for v in (3e-5, 4e-5, 6e-5)]),
    "cart_coulomb_friction": ("steps", [{"force": v} for v in (0.015, 0.025, 0.035)]),
    "input_delay": ("steps", [{"delay": v} for v in (0.0003, 0.0005, 0.0008)]),
    "voltage_deadzone": ("chirp", [{"threshold": v} for v in (0.005, 0.01, 0.015)]),
    # Whole lost counts (one count = 2 pi / 10000 rad per slipping reversal).
    "pendulum_encoder_slip": ("steps_swing", [{"events": e, "offset": -e * 2 * math.pi / 10000}
                                              for e in (2, 3, 5)]),
    "belt_compliance": ("steps", [{"stiffness": k, "damping": c} for k, c in
                                  ((1e5, 40.0), (5e4, 30.0), (3.5e4, 30.0))]),
    "track_tilt": ("steps", [{"angle": a} for a in (0.001, -0.002, 0.003)]),
}

#: Pairs.  Three were concealed by neither criterion at first and were changed: the delay
#: with pivot friction was 0.6 ms (cart residual 2.6x the noise, response lag off by 4.1
#: standard errors), the dead zone + tilt pair ran on the chirp (whose zero-mean drive
#: measures the tilt's drift to 8.3 standard errors; steps as for the single tilts), the
#: slip + air drag pair was 3 slipped counts with 5e-5 (angle residual 4.0x the noise, decay
#: time off by 2.6 standard errors; the slipped counts bias the refit's decay, so smaller
#: drag alone did not help): one slipped count with 2e-5.
PAIRS = [
    ({"name": "pendulum_coulomb_friction", "torque": 2e-4}, {"name": "input_delay", "delay": 0.0003},
     "steps_swing"),
    ({"name": "pendulum_air_drag", "coefficient": 5e-5}, {"name": "cart_coulomb_friction", "force": 0.03},
     "steps_swing"),
    ({"name": "voltage_deadzone", "threshold": 0.012}, {"name": "track_tilt", "angle": 0.002}, "steps"),
    ({"name": "belt_compliance", "stiffness": 4e4, "damping": 30.0},
     {"name": "pendulum_coulomb_friction", "torque": 2e-4}, "steps_swing"),
    ({"name": "pendulum_encoder_slip", "events": 1, "offset": -2 * math.pi / 10000},
     {"name": "pendulum_air_drag", "coefficient": 2e-5}, "steps_swing"),
    ({"name": "input_delay", "delay": 0.0006}, {"name": "cart_coulomb_friction", "force": 0.025}, "chirp"),
]

#: Random-size slips (h10open, issue 10 s.6): at a random half of the cart reversals, 1 .. 4
#: counts of either sign, as the thesis describes (the catalogue fits one jump per event).
RANDOM_SLIPS = [{"name": "pendulum_encoder_slip", "random_share": 0.5, "max_counts": c} for c in (2, 3, 4)]

#: Delay + friction pairs (h10open, issue 10 s.6: a delay with friction came back as friction, a
#: soft belt and a 1 ms delay on an independent model's recordings).
DELAY_PAIRS = [
    ({"name": "input_delay", "delay": 0.002}, {"name": "pendulum_coulomb_friction", "torque": 2e-4},
     "steps_swing"),
    ({"name": "input_delay", "delay": 0.006}, {"name": "pendulum_coulomb_friction", "torque": 2.5e-4},
     "steps_swing"),
    ({"name": "input_delay", "delay": 0.001}, {"name": "cart_coulomb_friction", "force": 0.03}, "steps"),
]

NULL_EXCITATIONS = ("swing", "steps", "chirp", "steps_swing", "swing", "steps", "chirp", "steps_swing",
                    "swing", "steps")


def suite_cases(seed=0):
    """The suite: every effect alone at three sizes, pairs, and null cases (>= 40 in all)."""
    cases, k = [], 0
    for name, (exc, sizes) in SINGLE.items():
        for j, params in enumerate(sizes):
            cases.append(Case(f"{name}_{j + 1}", [{"name": name, **params}], exc, seed * 1000 + k))
            k += 1
    for j, (a, b, exc) in enumerate(PAIRS):
        cases.append(Case(f"pair_{a['name']}+{b['name']}", [dict(a), dict(b)], exc, seed * 1000 + k))
        k += 1
    for j, spec in enumerate(RANDOM_SLIPS):
        cases.append(Case(f"pendulum_encoder_slip_random_{j + 1}", [dict(spec)], "steps_swing", seed * 1000 + k))
        k += 1
    for j, (a, b, exc) in enumerate(DELAY_PAIRS):
        cases.append(Case(f"pair_{a['name']}_{a['delay'] * 1e3:g}ms+{b['name']}", [dict(a), dict(b)], exc,
                          seed * 1000 + k))
        k += 1
    for j, exc in enumerate(NULL_EXCITATIONS):
        cases.append(Case(f"null_{j + 1}_{exc}", [], exc, seed * 1000 + k))
        k += 1
    return cases


def write_suite(folder, base="thesis", seed=0, only=None, progress=None, duration=None):
    """Write every case's bag and ``manifest.json`` into ``folder``; returns the manifest.

    ``duration`` [s] replaces every case's length (default: each case's own, 24 s).
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    entries = []
    cases = [c for c in suite_cases(seed) if only is None or any(o in c.name for o in only)]
    if duration is not None:
        cases = [dataclasses.replace(c, duration=float(duration)) for c in cases]
    for k, case in enumerate(cases, 1):
        entries.append(write_case(case, folder, base))
        if progress:
            progress(f"[{k}/{len(cases)}] {case.name}")
    manifest = {"rig": str(base), "rate_hz": RATE_HZ, "jitter_s": JITTER_S, "cases": entries}
    (folder / "manifest.json").write_text(json.dumps(manifest, indent=2))
    return manifest
