"""Robustness in the thesis's sense: stable on a random sample of plants within an uncertainty range.

The thesis (section 2, after its reference [7]) calls a controller robust when
it "is stable for a large random sample of system models with parameters that
fall within a certain uncertainty range".  :func:`draw_plants` draws such a
sample around a nominal rig; the law and its estimator stay designed on the
nominal rig, the simulated bench gets the drawn one (``run_closed_loop(...,
plant_rig=...)``), and :class:`Actuator` adds what the sample-by-sample
bench does not apply itself: a command delay and a dead band.

Ranges (:data:`RANGES`; the widths are issue 22's, the reasons they are
plausible are in ``source``): each factor is drawn independently, uniform
(the pivot friction log-uniform, so x0.5 and x2 are equally likely).
"""
import math
from dataclasses import dataclass

import numpy as np

#: name -> (low, high, how it is drawn, what it changes, source of the range)
RANGES = {
    "motor_constant": (0.8, 1.2, "uniform", "actuator.torque_constant and back_emf_constant (one factor)",
                       "issue 22 (+-20 %); Kt = Kb were identified on one 70:1 motor (thesis table 3.4) and "
                       "scaled to 6.25:1 without gearbox efficiency (upgraded.yaml: model no-load speed "
                       "1713 rpm against the datasheet's 1600 rpm)"),
    "resistance": (0.8, 1.2, "uniform", "actuator.resistance",
                   "issue 22 (+-20 %); Ra of thesis table 3.2, a winding's resistance rises ~0.4 %/K with heat"),
    "cart_mass": (0.9, 1.1, "uniform", "cart.mass", "issue 22 (+-10 %); weighed, thesis table 4.1"),
    "pendulum_mass": (0.9, 1.1, "uniform", "pendulum.mass and inertia_com (same shape, scaled)",
                      "issue 22 (+-10 %); thesis table 3.9"),
    "pivot_friction": (0.5, 2.0, "log-uniform", "pendulum.viscous_friction",
                       "issue 22 (x0.5-2); B2 of thesis table 3.8, one identification run"),
    "delay_s": (0.0, 0.008, "uniform", "command delay [s] (Actuator)",
                "issue 22 (0-8 ms); serial link and scheduling (docs/control.md, Timing)"),
    "deadband_v": (0.0, 0.5, "uniform", "drive dead band half-width [V] (Actuator)",
                   "issue 22 (0-0.5 V); H-bridge and gearbox static friction"),
}


@dataclass
class PlantDraw:
    """One drawn plant: the factors and delays of :data:`RANGES` and the rig they give."""

    index: int
    factors: dict
    rig: object

    @property
    def delay_s(self):
        return self.factors["delay_s"]

    @property
    def deadband_v(self):
        return self.factors["deadband_v"]


def draw_factors(rng):
    """One independent draw of every entry of :data:`RANGES`."""
    out = {}
    for name, (lo, hi, how, _what, _src) in RANGES.items():
        out[name] = float(math.exp(rng.uniform(math.log(lo), math.log(hi))) if how == "log-uniform"
                          else rng.uniform(lo, hi))
    return out


def perturbed_rig(rig, factors):
    """``rig`` with the drawn factors applied (the delay and dead band are the actuator's, not the rig's)."""
    act, cart, pend = rig.actuator, rig.cart, rig.pendulum
    return rig.with_overrides({
        "actuator.torque_constant": act["torque_constant"] * factors["motor_constant"],
        "actuator.back_emf_constant": act["back_emf_constant"] * factors["motor_constant"],
        "actuator.resistance": act["resistance"] * factors["resistance"],
        "cart.mass": cart["mass"] * factors["cart_mass"],
        "pendulum.mass": pend["mass"] * factors["pendulum_mass"],
        "pendulum.inertia_com": pend["inertia_com"] * factors["pendulum_mass"],
        "pendulum.viscous_friction": pend["viscous_friction"] * factors["pivot_friction"],
    })


def draw_plants(rig, n, seed=0):
    """``n`` :class:`PlantDraw` around ``rig`` from a seeded generator."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(int(n)):
        f = draw_factors(rng)
        out.append(PlantDraw(i, f, perturbed_rig(rig, f)))
    return out


class Actuator:
    """Command delay (any fraction of a sample) then a dead band, one call per sample.

    The delayed zero-order hold's mean over each sample (as
    :class:`ipb_sim.effects.input_delay.InputDelay`): with ``delay = (n + f) dt``,
    the motor gets ``(1 - f) u[k - n] + f u[k - n - 1]``; then the dead band
    ``sign(u) max(|u| - u0, 0)`` (as :class:`ipb_sim.effects.deadzone.VoltageDeadzone`).

    Parameters
    ----------
    delay_s : float
        Delay [s] >= 0.
    deadband_v : float
        Dead band half-width [V] >= 0.
    dt : float
        Sample period [s].
    """

    def __init__(self, delay_s, deadband_v, dt):
        if not (delay_s >= 0 and deadband_v >= 0 and dt > 0):
            raise ValueError("delay, dead band must be >= 0 and dt > 0")
        steps = delay_s / dt
        self.whole = int(math.floor(steps + 1e-12))
        self.fraction = steps - self.whole
        self.deadband = float(deadband_v)
        self.history = [0.0] * (self.whole + 2)  # newest last

    def __call__(self, volts):
        h = self.history
        h.append(float(volts))
        del h[0]
        newest = len(h) - 1 - self.whole
        u = (1.0 - self.fraction) * h[newest] + self.fraction * h[newest - 1]
        return math.copysign(max(abs(u) - self.deadband, 0.0), u)


def upright_deviation_deg(theta):
    """``theta - pi`` wrapped to [-180, 180) deg."""
    return np.degrees(np.remainder(np.asarray(theta, dtype=float), 2 * math.pi) - math.pi)


def is_stable(run, duration, tail_s=2.0, max_deviation_deg=2.0):
    """The robustness verdict of one run: ``(stable, reason)``.

    Stable when the run lasted ``duration`` [s] without a latched trip (limit
    switch, soft limit: the run stops there) and over its last ``tail_s`` [s]
    the pendulum stayed within ``max_deviation_deg`` of upright.
    """
    if run.t[-1] < duration - 1e-9:
        return False, f"tripped at {run.t[-1]:.2f} s ({run.reasons[-1]})"
    tail = run.t >= run.t[-1] - tail_s
    dev = np.max(np.abs(upright_deviation_deg(run.state[tail, 1])))
    if not np.isfinite(dev) or dev > max_deviation_deg:
        return False, f"{dev:.1f} deg from upright in the last {tail_s:g} s"
    return True, "ok"
