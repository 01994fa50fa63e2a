"""The designed excitation: voltage steps both ways, back and forth, played inside the soft limits.

Each level is a pair: ``+V`` for ``hold`` seconds, then ``-V`` for the same
time, so the cart comes back near where it started; a slow position hold
re-centres it before the next pair.  ``hold`` is five of the rig's own
time constants (the speed is within 1 % of steady), at least 0.5 s.  The
levels span from just above the dead band to 80 % of the supply; a level
whose travel would leave the soft limits is cut short (the step is then
marked so; it still counts for the transient).  Steps are the identification
data; the re-centring moves are recorded too but not used by the fit.
"""
from dataclasses import dataclass, field

import numpy as np

from ipb_daq.bench_check import steps_travel
from ipb_daq.bench_check.result import BenchFacts

from .model_quantities import combinations

#: Fractions of the supply for the step levels (both signs each).
LEVELS = (0.12, 0.2, 0.3, 0.42, 0.55, 0.68, 0.8)
#: Soft limit: farthest a step may take the cart from the centre [m], braking margin included.
SOFT_HALF_SPAN = 0.5


@dataclass
class StepRecord:
    """One played step: sample indices ``[i0, i1)`` of the session, its voltage, whether it was cut."""

    i0: int
    i1: int
    volts: float
    cut: bool = False


@dataclass
class Plan:
    """Step levels [V] and hold time [s]."""

    levels: list
    hold: float
    steps: list = field(default_factory=list)

    @property
    def bench_seconds(self):
        """Bench time of the steps alone [s] (the re-centring adds about 1 s per pair)."""
        return 2 * len(self.levels) * self.hold


def design(rig, breakaway=0.0, levels=LEVELS):
    """A :class:`Plan` for ``rig`` (voltages above ``breakaway`` [V])."""
    supply = rig.voltage_limit
    tau = combinations(rig)["t_mech"]
    hold = max(5.0 * tau, 0.5)
    volts = sorted({round(max(f * supply, breakaway + 0.3), 2) for f in levels})
    return Plan(volts, hold)


def centre_from_check(path):
    """``(centre count, facts)`` from a ``check.json`` of the same power-up (ends at both switches)."""
    import json
    doc = json.loads(open(path).read())
    ends = doc["facts"]["ends"]
    if set(ends) != {"1", "-1"} or any(v[1] is None for v in ends.values()):
        raise ValueError(f"{path}: the check did not reach both switches")
    facts = BenchFacts(motor_sign=doc["facts"]["motor_sign"], cart_sign=doc["facts"]["cart_sign"])
    return (ends["1"][1] + ends["-1"][1]) // 2, facts


def find_centre(session, rig, log=print):
    """Find both switches slowly (wiring as ``ipb bench check`` passed it) and return the centre count."""
    c = combinations(rig)
    facts = BenchFacts(motor_sign=1, cart_sign=1, counts_per_volt_s=c["g"] / session.scale.x_step)
    ends = {}
    for d in (1, -1):
        outcome, count = steps_travel._go_to_end(session, facts, d, steps_travel.SEARCH_SPEED)
        if outcome != ("right" if d > 0 else "left"):
            raise ValueError(f"the cart did not stop at the {'right' if d > 0 else 'left'} switch "
                             f"({outcome}): run `ipb bench check` first")
        ends[d] = count
        log(f"... {'right' if d > 0 else 'left'} switch at count {count}")
    return (ends[1] + ends[-1]) // 2


def recentre(session, centre, rig, max_s=4.0):
    """Position hold back to the ``centre`` count (P control on the cart count)."""
    step = session.scale.x_step
    g = combinations(rig)["g"]
    gain = 2.0 / g  # closed loop ~2/s: no overshoot with t_mech ~0.1 s
    vmax = 0.3 * session.supply

    def profile(_t):
        return float(np.clip(gain * (centre - session.last.count_cart) * step, -vmax, vmax))

    def there(ses):
        cart = ses._cols["cart"]
        return abs(cart[-1] - centre) * step < 0.01 and len(cart) > 50 and abs(cart[-1] - cart[-50]) * step < 1e-3

    session.drive(profile, max_s, until=there, phase="identify re-centre")
    session.settle(1.0)


def play(session, plan, centre, rig, log=print):
    """Play ``plan``'s step pairs from the ``centre`` count; fills ``plan.steps``."""
    step = session.scale.x_step
    tau = combinations(rig)["t_mech"]
    for k, level in enumerate(plan.levels):
        recentre(session, centre, rig)
        for sign in (1, -1):
            volts = sign * level

            def outside(ses, s=sign):
                x = (ses.last.count_cart - centre) * step
                cart = ses._cols["cart"]
                v = (cart[-1] - cart[-10]) * step / 0.009 if len(cart) > 10 else 0.0
                return s * (x + v * 3 * tau) > SOFT_HALF_SPAN

            part, reason = session.drive(volts, plan.hold, until=outside, phase="identify steps")
            plan.steps.append(StepRecord(part.start, part.stop, volts, cut=reason != "time"))
            if reason == "limit":
                raise ValueError("a limit switch pressed during a step: the centre or the track is not "
                                 "where the check found it")
        log(f"... level {k + 1}/{len(plan.levels)}: +-{level:.2f} V")
    recentre(session, centre, rig)
    return plan


def run(session, rig, check=None, log=print):
    """The whole experiment on a connected ``session``: centre, design, play; returns the steps.

    ``check`` is a ``check.json`` of this power-up (its switch counts give the
    centre), else both switches are found slowly first.
    """
    from .steps import from_session
    centre = centre_from_check(check)[0] if check else find_centre(session, rig, log)
    plan = design(rig)
    log(f"... {len(plan.levels)} levels x 2 directions, {plan.hold:.2f} s each")
    play(session, plan, centre, rig, log)
    return from_session(session, plan)
