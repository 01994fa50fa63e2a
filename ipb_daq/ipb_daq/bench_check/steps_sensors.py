"""Bench-check steps without travel: the pendulum encoder, motor polarity, the dead band.

Each function takes the :class:`~.session.BenchSession`, the prompter, the
rig and the :class:`~.result.BenchFacts` so far, updates the facts and
returns one :class:`~.result.StepResult`.  The pendulum is the reference a
hand can set (one full turn, 90 deg), and it then tells the cart's true
direction: when the cart accelerates towards +x the hanging bob lags
towards -x, whatever the cart encoder or the switches say.
"""
import math

import numpy as np

from .result import FAIL, PASS, SKIP, StepResult

#: Tolerance of a hand's full turn [fraction of a turn] (~7 deg).
TURN_TOLERANCE = 0.02
#: Largest offset of the swing centre from the hanging count [deg].
REST_TOLERANCE_DEG = 1.0
#: Cart counts that mean "it moved" (0.11 mm on the thesis encoder).
MOVED_COUNTS = 30
#: Cart counts in the driven direction that mean "it broke away" (0.38 mm on the thesis encoder).
BREAKAWAY_COUNTS = 100
#: Dead-band ramp rate [V/s].
RAMP_V_PER_S = 0.75


def _median(session, part, key):
    return float(np.median(session.columns(part)[key]))


def pendulum_encoder(session, prompter, rig, facts):
    """One full turn by hand must count +counts_per_rev."""
    title = "pendulum encoder direction and scale (one full turn by hand)"
    if not prompter.has_hand:
        return StepResult("pendulum_encoder", title, SKIP, cause="no hand at the bench (--hand skip); "
                          "the pendulum's sign is assumed right")
    before = _median(session, session.idle(0.3), "pend")
    prompter.hand(session, "turn")
    after = _median(session, session.idle(0.5), "pend")
    cpr = int(rig.encoders["counts_per_rev"])
    delta = after - before
    m = {"counts_per_turn": delta, "rig_counts_per_rev": cpr}
    if abs(delta) < 0.1 * cpr:
        return StepResult("pendulum_encoder", title, FAIL, m, f"a full turn counted only {delta:+.0f} counts",
                          "check the pendulum encoder's cable, connector and supply (5 V)",
                          ["pendulum_encoder_dead"])
    facts.pend_sign = 1 if delta > 0 else -1
    facts.pend_cpr = int(round(abs(delta)))
    faults, causes, fixes = [], [], []
    if delta < 0:
        faults.append("swap_pendulum_encoder")
        causes.append("a counter-clockwise turn counts down: channels A and B are swapped")
        fixes.append("swap the pendulum encoder's A and B wires")
    if abs(abs(delta) / cpr - 1) > TURN_TOLERANCE:
        faults.append("pendulum_cpr")
        causes.append(f"a turn is {abs(delta):.0f} counts, the rig says {cpr}")
        fixes.append(f"set encoders.counts_per_rev to the encoder's real value (~{abs(delta):.0f}: "
                     "PPR x 4) or fix the encoder's resolution setting")
    if faults:
        return StepResult("pendulum_encoder", title, FAIL, m, "; ".join(causes), "; ".join(fixes), faults)
    return StepResult("pendulum_encoder", title, PASS, m, f"{delta:+.0f} counts per turn")


def swing_centre(y):
    """Centre of a slowly decaying swing ``y``: (peak + 2 trough + next peak) / 4 cancels the decay.

    Extremes are taken between the zero crossings of ``y`` (its offset from
    the hanging count is small against the swing); returns the plain
    mid-range when fewer than three half swings are seen.
    """
    sign = np.sign(y)
    edges = np.nonzero(np.diff(sign) != 0)[0]
    halves = [y[a + 1:b + 1] for a, b in zip(edges[:-1], edges[1:]) if b > a + 1]
    ext = [h.max() if h.mean() > 0 else h.min() for h in halves]
    if len(ext) < 3:
        return 0.5 * (y.max() + y.min())
    return float(np.mean([(ext[i] + 2 * ext[i + 1] + ext[i + 2]) / 4 for i in range(len(ext) - 2)]))


def pendulum_rest(session, prompter, rig, facts):
    """Lifted to 90 deg and let go, the swing must centre on the hanging count."""
    title = "pendulum rest angle under gravity (lift to 90 deg, let go)"
    if not prompter.has_hand:
        return StepResult("pendulum_rest", title, SKIP, cause="no hand at the bench (--hand skip)")
    rest = _median(session, session.idle(0.3), "pend")
    prompter.hand(session, "lift")
    c = session.columns(session.idle(4.0))
    late = c["pend"][c["t"] >= c["t"][0] + 1.0].astype(float)
    cpr = facts.pend_cpr or int(rig.encoders["counts_per_rev"])
    centre = swing_centre(late - rest) + rest
    offset = (centre - rest) * 360.0 / cpr
    amplitude = 0.5 * (late.max() - late.min()) * 360.0 / cpr
    prompter.hand(session, "stop")
    m = {"swing_centre_offset_deg": offset, "swing_amplitude_deg": amplitude}
    if amplitude < 5.0:
        return StepResult("pendulum_rest", title, FAIL, m, f"the pendulum hardly swung ({amplitude:.1f} deg)",
                          "make sure the pivot turns freely (bearing, set screw, cable drag)", ["pendulum_stiff"])
    if abs(offset) > REST_TOLERANCE_DEG:
        return StepResult("pendulum_rest", title, FAIL, m,
                          f"the swing centres {offset:+.2f} deg away from the hanging count: counts were lost",
                          "check the encoder cable and its shield, and the decoder's edge rate", ["pendulum_counts_lost"])
    return StepResult("pendulum_rest", title, PASS, m, f"swing centred within {abs(offset):.2f} deg")


def _blocked_sign(facts, sign):
    """True if the firmware refuses voltage sign ``sign``: the input it drives towards is pressed."""
    return ("right" if sign > 0 else "left") in facts.rest_pressed


def motor_polarity(session, prompter, rig, facts):
    """A voltage pulse: the bob lags opposite to the cart's acceleration; the cart count must follow."""
    title = "motor polarity and cart encoder direction (a small voltage pulse)"
    sign = 1 if not _blocked_sign(facts, 1) else -1
    if _blocked_sign(facts, sign):
        return StepResult("motor_polarity", title, SKIP, cause="both switch inputs pressed: the firmware "
                          "refuses to drive", fix="fix the limit switches first")
    volts = sign * 0.3 * session.supply
    session.settle()
    pre = session.idle(0.2)
    part, _ = session.drive(volts, 0.3, phase="polarity")
    session.idle(0.2)
    c0, c = session.columns(pre), session.columns(part)
    t = c["t"] - c["t"][0]
    window = (t >= 0.05) & (t <= 0.25)
    kick = float(np.mean(c["pend"][window]) - np.mean(c0["pend"]))
    moved = float(c["cart"][-1] - c["cart"][0])
    tail = t >= t[-1] - 0.05
    speed = abs(np.polyfit(t[tail], c["cart"][tail], 1)[0]) if tail.sum() > 5 else 0.0
    facts.counts_per_volt_s = speed / abs(volts)
    m = {"volts": volts, "pendulum_kick_counts": kick, "cart_counts": moved}
    if abs(moved) < MOVED_COUNTS:
        return StepResult("motor_polarity", title, FAIL, m, f"the cart did not move at {volts:+.1f} V",
                          "check the motor supply, the driver's enable and the motor wires", ["motor_dead"])
    if abs(kick) < 3 or facts.pend_sign is None and prompter.has_hand:
        return StepResult("motor_polarity", title, SKIP, m,
                          "the pendulum's reaction was too small to tell the cart's direction")
    pend_sign = facts.pend_sign or 1
    physical = -int(np.sign(kick)) * pend_sign  # the bob lags: cart acceleration opposite to the kick
    facts.motor_sign = physical * sign
    facts.cart_sign = int(np.sign(moved)) * physical
    faults, causes, fixes = [], [], []
    if facts.motor_sign < 0:
        faults.append("reverse_motor")
        causes.append("a positive voltage drives the cart towards -x: the motor leads are reversed")
        fixes.append("swap the two motor wires at the driver (M1A/M1B)")
    if facts.cart_sign < 0:
        faults.append("swap_cart_encoder")
        causes.append("the cart encoder counts down while the cart moves towards +x: channels A and B swapped")
        fixes.append("swap the cart encoder's A and B wires")
    assumed = "" if facts.pend_sign else " (pendulum sign assumed: no hand step)"
    if faults:
        return StepResult("motor_polarity", title, FAIL, m, "; ".join(causes) + assumed, "; ".join(fixes), faults)
    return StepResult("motor_polarity", title, PASS, m, "+V moves the cart to +x and the cart counts up" + assumed)


def deadband(session, prompter, rig, facts, max_deadband=1.0):
    """Slow voltage ramps both ways: the smallest |V| that moves the cart."""
    title = "smallest voltage that moves the cart, both ways (dead band, static friction)"
    top = min(3.0 * max_deadband, 0.5 * session.supply)
    m, blocked = {}, []
    for sign in (1, -1):
        if _blocked_sign(facts, sign):
            blocked.append(sign)
            continue
        if prompter.has_hand:
            prompter.hand(session, "stop")  # a swinging bob pushes the cart by a fraction of a mm
        session.settle()
        start = session.last.count_cart
        # the way the cart must count if it really moved (the polarity step), else either way
        way = sign * (facts.motor_sign or 0) * (facts.cart_sign or 0)

        def moved(ses, c0=start, way=way):
            d = ses.last.count_cart - c0
            return (d * way if way else abs(d)) > BREAKAWAY_COUNTS

        part, reason = session.drive(lambda t, s=sign: s * RAMP_V_PER_S * t, top / RAMP_V_PER_S,
                                     until=moved, phase="deadband")
        session.idle(0.2)
        if reason == "until":
            facts.breakaway[sign] = abs(session.columns(part)["u"][-1])
        elif reason == "time":
            facts.breakaway[sign] = math.inf
        else:
            blocked.append(sign)
    facts.blocked = tuple(blocked)
    m = {f"breakaway_{'pos' if s > 0 else 'neg'}_V": v for s, v in facts.breakaway.items()}
    if not facts.breakaway:
        return StepResult("deadband", title, SKIP, m, "the firmware refused both directions")
    worst = max(facts.breakaway.values())
    if facts.counts_per_volt_s and math.isfinite(worst):
        facts.counts_per_volt_s *= 0.3 * session.supply / max(0.3 * session.supply - worst, 0.1)
    text = ", ".join(f"{'+' if s > 0 else '-'}{v:.2f} V" for s, v in sorted(facts.breakaway.items(), reverse=True))
    if worst > max_deadband:
        return StepResult("deadband", title, FAIL, m,
                          f"the cart first moved at {text} (over {max_deadband:g} V): dead band or static friction",
                          "check belt tension and the cart bearings for binding; a dead band that stays is "
                          "fitted by `ipb identify motor` (voltage_deadzone)", ["deadband"])
    return StepResult("deadband", title, PASS, m, f"breakaway at {text} (ramp {RAMP_V_PER_S:g} V/s)")
