"""Closed-loop half of the concealed-effect suite: the controller in the loop, as students record.

Every case is the ``upgraded`` rig (perturbed nominal values plus the case's
hidden ``effects``) balanced by the project's real control law
(:class:`ipb_control.loop.ControlLoop`: LQR, or the PID with cart centring,
or the swing-up law that hands over to LQR), in process, through the bench's
sensing:

* 500 Hz samples at jittered instants (Gaussian, 50 us RMS, clipped at
  200 us), stamped with that instant, quantised by the rig's encoders;
* velocities the law sees are the filtered difference of those positions
  (the controller's own :class:`~ipb_control.estimator.VelocityEstimator`);
* the command the law computes from the sample at ``t`` (plus the case's
  dither) is logged at ``t`` and held by the motor on ``[t, t + 1/rate)``.

Excitations (``Case.excitation``):

``steps``    LQR, cart set point stepping between +-8 cm every 3 s, +-1.5 V random binary dither
             (level held 20 .. 100 ms)
``push``     LQR, a push (pendulum rate kick of 0.4 .. 0.8 rad/s) every 4 s, +-1 V dither
``pid``      PID on the angle with cart centring, +-1.5 V dither
``swingup``  swing-up from hanging, then LQR balancing with +-1.5 V dither

The control law and its gains are not part of what the diagnoser gets: it
sees the joint states and the commanded voltage only.

It lives in ``ipb_control`` because it runs the laws (``ipb_sim`` must not
import ``ipb_control``); ``ipb bench-suite`` is :mod:`ipb_control.cli_bench_suite`,
which calls :func:`write_suite` for ``--closed-loop``.
"""
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ipb_msgs.rig import load_rig
from ipb_sim.diagnose.errors import DiagnoseError
from ipb_sim.diagnose.suite import JITTER_S, RATE_HZ, Case, true_rig, write_case
from ipb_sim.plant import Plant
from ipb_sim.sensors import Encoders

from .loop import ControlLoop

BASE_RIG = "upgraded"
#: LQR weights of the balancing runs (Bryson x_max 0.1 m, theta_max 0.05 rad on 12 V): the
#: law's defaults, stiffer on the cart than the ``upgraded`` preset so the set point steps show.
LQR_PARAMS = {"Q": [100.0, 400.0, 0.0, 0.0], "R": 1.0 / 144.0}
#: PID with cart centring (V/rad, V/(rad s), V s/rad ...); balances the upgraded rig with the
#: cart kept within ~0.1 m (checked by the suite test).
PID_PARAMS = {"kp": 60.0, "ki": 20.0, "kd": 6.0, "kx": -12.0, "kxd": -14.0}


@dataclass
class ClosedLoopCase(Case):
    """One closed-loop suite recording: a :class:`~ipb_sim.diagnose.suite.Case` of 20 s, marked closed."""

    duration: float = 20.0
    loop: str = "closed"


def perturbation(rng):
    """Small deviations of the nominal parameters (multiplicative) the refit has to find."""
    return {"pendulum.viscous_friction": float(rng.uniform(0.7, 1.3)),
            "actuator.torque_constant": float(rng.uniform(0.95, 1.05)),
            "actuator.back_emf_constant": float(rng.uniform(0.95, 1.05)),
            "pendulum.inertia_com": float(rng.uniform(0.97, 1.03))}


def _dither(t, rng, amplitude, hold=(0.02, 0.1)):
    d = np.zeros_like(t)
    k = 0.0
    while k < t[-1] + 1e-9:
        h = rng.uniform(*hold)
        d[(t >= k) & (t < k + h)] = amplitude * rng.choice([-1.0, 1.0])
        k += h
    return d


def schedule(kind, t, rng):
    """``(law, params, x_ref(t), dither(t), pushes {sample: rate kick}, state0)`` of an excitation."""
    up = [0.0, math.pi + rng.uniform(-0.03, 0.03), 0.0, 0.0]
    x_ref = np.zeros_like(t)
    pushes = {}
    if kind == "steps":
        level = 0.08 * rng.choice([-1.0, 1.0])
        for k0 in np.arange(1.0, t[-1], 3.0):
            x_ref[t >= k0] = level
            level = -level
        return "lqr", dict(LQR_PARAMS), x_ref, _dither(t, rng, 1.5), pushes, up
    if kind == "push":
        for k0 in np.arange(1.5, t[-1] - 1.0, 4.0):
            pushes[int(round(k0 * RATE_HZ))] = rng.uniform(0.4, 0.8) * rng.choice([-1.0, 1.0])
        return "lqr", dict(LQR_PARAMS), x_ref, _dither(t, rng, 1.0), pushes, up
    if kind == "pid":
        return "pid", dict(PID_PARAMS), x_ref, _dither(t, rng, 1.5), pushes, up
    if kind == "swingup":
        hang = [0.0, rng.uniform(-0.05, 0.05), 0.0, 0.0]
        return "swingup", {"lqr_Q": LQR_PARAMS["Q"], "lqr_R": LQR_PARAMS["R"]}, x_ref, \
            _dither(t, rng, 1.5) * (t > 0.3 * t[-1]), pushes, hang
    raise DiagnoseError(f"unknown closed-loop excitation {kind!r}")


def simulate_case(case, base=BASE_RIG, plant_rig=None):
    """Arrays of a case: ``(stamps, q_measured, t_u, u, truth_states)``.

    The law is designed on the rig file's nominal values (as a student's
    controller is); the plant is the case's true rig, or ``plant_rig`` (a
    twin run of another model with the same law, schedule and seed).
    """
    design_rig = load_rig(base)
    rng = np.random.default_rng(case.seed)
    drawn = perturbation(rng)  # always drawn: the schedule's draws follow (twin runs match)
    if not case.perturb:
        case.perturb = drawn
    rig = true_rig(design_rig, case) if plant_rig is None else plant_rig
    n = int(round(case.duration * RATE_HZ))
    t = np.arange(n) / RATE_HZ
    law, params, x_ref, dither, pushes, s0 = schedule(case.excitation, t, rng)
    plant = Plant(rig)
    enc = Encoders(design_rig)
    loop = ControlLoop(design_rig, law, params, RATE_HZ)
    has_ref = hasattr(loop.controller, "x_ref") or "x_ref" in getattr(loop.controller, "params", {})
    jitter = np.clip(rng.normal(0.0, JITTER_S, n), -4 * JITTER_S, 4 * JITTER_S)
    jitter[0] = max(jitter[0], 0.0)
    stamps = t + jitter
    states = np.empty((n, plant.n_states))
    q_meas = np.empty((n, 2))
    u = np.empty(n)
    s = np.zeros(plant.n_states)
    s[:4] = s0
    if plant.n_states == 6:
        s[4], s[5] = s[0], s[2]
    transforms = input_transforms(plant)
    t_ext = np.append(t, t[-1] + 1.0 / RATE_HZ)
    for k in range(n):
        if k in pushes:
            s[3] += pushes[k]
        states[k] = s
        # Position at the jittered instant (first-order step from the grid state).
        truth = s[:2] + jitter[k] * s[2:4]
        q_meas[k] = enc.quantize(plant.measure(stamps[k:k + 1], truth[None, :]))[0]
        if has_ref:
            _set_reference(loop.controller, x_ref[k])
        loop.on_state(stamps[k], q_meas[k], np.array([math.nan, math.nan]))
        loop.on_limits(False, False)
        u[k] = float(np.clip(loop.tick(stamps[k]) + dither[k], -design_rig.voltage_limit,
                             design_rig.voltage_limit))
        if loop.envelope.latched is not None:
            raise DiagnoseError(f"closed-loop case {case.name}: the envelope tripped at t = {t[k]:.2f} s "
                                f"({loop.reason})")
        s = plant.step(s, _applied(transforms, t_ext, u, k), 1.0 / RATE_HZ)
    return stamps, q_meas, t, u, states


#: Samples of command history the input transforms (a delay) see per step: delays up to 0.12 s.
HISTORY = 64


def input_transforms(plant):
    """The plant's terms that transform the input (delays, dead zones), in order."""
    from ipb_sim.terms import Term
    return [term for term in plant.terms if type(term).transform_input is not Term.transform_input]


def _applied(transforms, t_ext, u, k):
    """What the motor gets on ``[t[k], t[k+1])``: the input transforms applied to the history.

    As :meth:`ipb_sim.plant.Plant.simulate` applies them to a whole series; the
    interval ending at ``t[k+1]`` uses commands up to ``u[k]`` only.
    """
    if not transforms:
        return u[k]
    i0 = max(0, k - HISTORY)
    tt = t_ext[i0:k + 2]
    uu = np.append(u[i0:k + 1], u[k])
    for term in transforms:
        uu = np.asarray(term.transform_input(tt, uu), dtype=float)
    return float(uu[-2])


def reference(case, t):
    """The cart set point [m] the case's law followed at times ``t`` (as :func:`simulate_case`)."""
    rng = np.random.default_rng(case.seed)
    perturbation(rng)
    return schedule(case.excitation, t, rng)[2]


def _set_reference(controller, x_ref):
    """Move the law's cart set point (LQR, PID; the swing-up's inner LQR)."""
    if hasattr(controller, "lqr"):
        controller.lqr.x_ref = float(x_ref)
    elif hasattr(controller, "x_ref"):
        controller.x_ref = float(x_ref)
    elif "x_ref" in controller.params:
        controller.params["x_ref"] = float(x_ref)


# --- the suite --------------------------------------------------------------------------------

#: Effect -> sizes of the single-effect cases (closed loop).  Delays are whole samples (2 ms).
SINGLE = {
    "pendulum_coulomb_friction": [{"torque": v} for v in (2e-4, 4e-4, 8e-4)],
    "cart_coulomb_friction": [{"force": v} for v in (0.1, 0.2, 0.4)],
    "input_delay": [{"delay": v} for v in (0.002, 0.006, 0.010)],
    "voltage_deadzone": [{"threshold": v} for v in (0.1, 0.2, 0.4)],
    # The softest belt was 5e3 N/m, 10 N s/m: the LQR designed on a rigid drive chatters on it
    # (command RMS 9.0 V against 5.3 V, concealed by no criterion: a student sees it at once);
    # 7e3 N/m with 14 N s/m is the softest of the scanned sizes that balances without chattering.
    "belt_compliance": [{"stiffness": k, "damping": c} for k, c in ((2e4, 20.0), (1e4, 15.0), (7e3, 14.0))],
    "track_tilt": [{"angle": a} for a in (0.002, -0.004, 0.008)],
}
#: Excitation of each single case, by size index (the three sizes run under different excitations).
SINGLE_EXCITATIONS = ("steps", "push", "steps")

PAIRS = [
    ({"name": "pendulum_coulomb_friction", "torque": 4e-4}, {"name": "input_delay", "delay": 0.004}, "steps"),
    ({"name": "cart_coulomb_friction", "force": 0.2}, {"name": "track_tilt", "angle": 0.004}, "steps"),
    ({"name": "voltage_deadzone", "threshold": 0.2}, {"name": "pendulum_coulomb_friction", "torque": 4e-4},
     "push"),
    ({"name": "belt_compliance", "stiffness": 1e4, "damping": 15.0},
     {"name": "cart_coulomb_friction", "force": 0.2}, "steps"),
    # Tilt -0.004 rad here moved the PID's centred cart by more than any nominal value within
    # its tolerance does (KPI z 2.05 after the KPI fit); -0.002 is the suite's smallest tilt.
    ({"name": "input_delay", "delay": 0.006}, {"name": "track_tilt", "angle": -0.002}, "pid"),
    ({"name": "pendulum_coulomb_friction", "torque": 4e-4}, {"name": "cart_coulomb_friction", "force": 0.2},
     "swingup"),
]

NULL_EXCITATIONS = ("steps", "push", "pid", "swingup", "steps", "push", "steps", "pid", "swingup", "steps")

#: Catalogue effects a balancing run cannot reveal, with the reason (reported by the scoring script).
NOT_EXCITABLE = {
    "pendulum_air_drag": "balancing keeps the pivot rate below ~1 rad/s, where a quadratic drag torque of a "
                         "size that matters in a free swing is 100x below the pivot's viscous and Coulomb "
                         "torques; it needs large swings (release from 30-90 deg)",
    "pendulum_encoder_slip": "a balancing run reverses the cart hundreds of times, more than the "
                             "event model's 24 slots (effects/encoder_slip.py), and the stray counts "
                             "the thesis saw come from fast direction changes: not in this suite yet",
}


def suite_cases(seed=0, duration=20.0):
    """Closed-loop cases: each excitable effect at three sizes, six pairs, ten nulls (34)."""
    cases, k = [], 0
    for name, sizes in SINGLE.items():
        for j, params in enumerate(sizes):
            cases.append(ClosedLoopCase(f"cl_{name}_{j + 1}", [{"name": name, **params}],
                                        SINGLE_EXCITATIONS[j], 7000 + seed * 1000 + k, duration))
            k += 1
    for a, b, exc in PAIRS:
        cases.append(ClosedLoopCase(f"cl_pair_{a['name']}+{b['name']}", [dict(a), dict(b)], exc,
                                    7000 + seed * 1000 + k, duration))
        k += 1
    for j, exc in enumerate(NULL_EXCITATIONS):
        cases.append(ClosedLoopCase(f"cl_null_{j + 1}_{exc}", [], exc, 7000 + seed * 1000 + k, duration))
        k += 1
    return cases


def write_suite(folder, seed=0, only=None, progress=None, duration=20.0):
    """Write every closed-loop case's bag and ``manifest.json`` into ``folder``; returns the manifest."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    cases = [c for c in suite_cases(seed, duration) if only is None or any(o in c.name for o in only)]
    entries = []
    for k, case in enumerate(cases, 1):
        entries.append(write_case(case, folder, BASE_RIG, simulate=simulate_case))
        if progress:
            progress(f"[{k}/{len(cases)}] {case.name}")
    manifest = {"rig": BASE_RIG, "loop": "closed", "rate_hz": RATE_HZ, "jitter_s": JITTER_S,
                "not_excitable": NOT_EXCITABLE, "cases": entries}
    (folder / "manifest.json").write_text(json.dumps(manifest, indent=2))
    return manifest
