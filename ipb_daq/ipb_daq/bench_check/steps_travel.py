"""Bench-check steps that travel the track: the drive to an end, the track length, repeatability, the link.

The first search for the switches goes slowly (``SEARCH_SPEED``: the cart
coasts under dynamic braking ~1 cm after a switch latches, inside the
2 cm before the end stop) because nothing is known yet; once both switch
counts are known the repeatability trips cruise faster and slow down
``APPROACH`` before each switch, like the controller's braking margin.
"""
import math

import numpy as np

from .. import protocol as P
from .result import FAIL, PASS, SKIP, StepResult, masking

SEARCH_SPEED = 0.08     #: m/s, first switch search
CRUISE_SPEED = 0.3      #: m/s, repeatability trips (80 k edges/s on the thesis encoder, under the 83 k the firmware counts)
APPROACH = 0.15         #: m before a known switch where a trip slows to SEARCH_SPEED
HARD_START_S = 0.04     #: s at 80 % of the supply at the start of a trip (the belt's hard pull)
SOFT_START_S = 0.5      #: s of a ramp to cruise (a return that must not slip back what the hard start slipped)
TRACK_TOLERANCE = 0.03  #: relative, switch-to-switch travel against the rig's track length
REPEAT_TOLERANCE = 1e-3  #: m, spread of the count at the same switch
TRIPS = 1
RATE_NOMINAL = 1000.0   #: Hz, the firmware's telemetry rate (firmware/PROTOCOL.md)


def _pressed(flags):
    return {name for bit, name in ((P.FLAG_LIMIT_LEFT, "left"), (P.FLAG_LIMIT_RIGHT, "right")) if flags & bit}


def _volts_for(session, facts, speed):
    """|V| for a cart speed [m/s] (rig scale) from the polarity pulse's speed per volt."""
    base = max([v for v in facts.breakaway.values() if math.isfinite(v)] or [0.0])
    cps = (facts.counts_per_volt_s or 1.0) * session.scale.x_step  # m/s per V
    return float(np.clip(base + speed / max(cps, 1e-9), base + 0.2, 0.6 * session.supply))


def _stalled(session, since_t):
    c = session._cols
    if session.t - since_t < 1.0 or len(c["cart"]) < 500:
        return False
    return abs(c["cart"][-1] - c["cart"][-500]) < 5


def _go_to_end(session, facts, d, speed):
    """Drive towards physical end ``d``; returns (outcome, count) and clears the latch."""
    sign = d * facts.motor_sign
    if ("right" if sign > 0 else "left") in facts.rest_pressed:
        return "blocked", None
    volts = sign * _volts_for(session, facts, speed)
    track = session.rig.track["length"] + 2 * session.rig.track.get("end_stop_margin", 0.0)
    t0 = session.t
    part, reason = session.drive(volts, 1.5 * track / speed + 2.0, until=lambda s: _stalled(s, t0),
                                 phase="limit search")
    session.idle(0.3)
    c = session.columns(part)
    at_start = _pressed(c["flags"][0]) | set(facts.rest_pressed)  # e.g. still on the other switch
    new = [sorted(_pressed(f) - at_start) for f in c["flags"]]
    hit = next((i for i, n in enumerate(new) if n), None)
    session.clear_latch()
    if reason == "limit" and hit is None and abs(int(c["cart"][-1]) - int(c["cart"][0])) < 30:
        return "refused", int(session.last.count_cart)  # latched at once: it thinks we drive into a pressed switch
    if reason != "limit" or hit is None:
        return "none", int(session.last.count_cart)
    latched = session.last.flags & (P.FLAG_LATCH_LEFT | P.FLAG_LATCH_RIGHT)
    return new[hit][0], int(c["limit_count"][-1] if latched else c["cart"][hit])


def track_length(session, prompter, rig, facts):
    """Switch-to-switch counts against the rig's track length: the cart encoder's scale."""
    title = "cart encoder scale (switch to switch against the track length)"
    ends = facts.ends
    if set(ends) != {1, -1} or any(o == "blocked" for o, _ in ends.values()):
        return StepResult("track_length", title, SKIP, cause="the cart could not reach both ends "
                          "(reversed motor leads or a switch block it): fix them and run again",
                          masked_by=masking(facts))
    length, margin = rig.track["length"], rig.track.get("end_stop_margin", 0.0)
    stalls = sum(o == "none" for o, _ in ends.values())
    expected = length + stalls * margin
    span = abs(ends[1][1] - ends[-1][1])
    measured = span * session.scale.x_step
    tolerance = TRACK_TOLERANCE * expected + stalls * margin
    cpr = int(rig.encoders["counts_per_rev"])
    m = {"span_counts": span, "measured_m": measured, "expected_m": expected}
    facts.cart_m_per_count = expected / span if span else None
    if abs(measured - expected) > tolerance:
        est = cpr * measured / expected
        return StepResult("track_length", title, FAIL, m,
                          f"switch to switch reads {measured:.3f} m, the rig's track is {expected:.3f} m: "
                          f"the cart encoder has ~{est:.0f} counts/rev, not {cpr}",
                          "set encoders.counts_per_rev (or cart_pulley_radius) to the real values, or "
                          "measure track.length again", ["cart_cpr"])
    facts.cart_m_per_count = session.scale.x_step
    note = f" (one end is the end stop: +-{tolerance * 1000:.0f} mm)" if stalls else ""
    return StepResult("track_length", title, PASS, m, f"{measured:.3f} m against {expected:.3f} m{note}")


def _trip(session, facts, d, target, hard=True):
    """Hard start, cruise, slow approach to count ``target`` at end ``d`` (a switch) or stop there.

    ``hard=False`` ramps up over ``SOFT_START_S`` instead (the belt is not pulled hard).
    """
    sign = d * facts.motor_sign
    fast = _volts_for(session, facts, CRUISE_SPEED)
    slow = _volts_for(session, facts, SEARCH_SPEED)
    scale = facts.cart_m_per_count * facts.cart_sign

    def remaining():
        return d * (target - session.last.count_cart) * scale

    def profile(t):
        if hard and t < HARD_START_S:
            return sign * 0.8 * session.supply
        ramp = 1.0 if hard else min(1.0, t / SOFT_START_S)
        return sign * (ramp * fast if remaining() > APPROACH else slow)

    start = session.last.count_cart
    part, reason = session.drive(profile, 30.0, until=lambda s: remaining() < -0.01, phase="repeatability")
    session.idle(0.3)
    flags = session.last.flags
    session.clear_latch()
    travelled = abs(session.last.count_cart - start) * facts.cart_m_per_count
    if travelled < APPROACH or not flags & (P.FLAG_LATCH_LEFT | P.FLAG_LATCH_RIGHT):
        return reason, None  # refused on the spot (a pressed input that way): not an arrival
    return reason, int(session.last.limit_count)


def repeatability(session, prompter, rig, facts):
    """Round trips with hard starts: the count at the same switch must not move (belt slip, loose clamp)."""
    title = "repeatability of the count at the same switch (belt slip, loose cart coupling)"
    good = {d: c for d, (o, c) in facts.ends.items() if o in ("left", "right")}
    if not good or facts.cart_sign is None:
        return StepResult("repeatability", title, SKIP, cause="no switch end to return to",
                          masked_by=masking(facts))
    if facts.cart_m_per_count is None:  # the track step could not run: the rig's scale
        facts.cart_m_per_count = session.scale.x_step
    if set(facts.ends) == {1, -1} and all(c is not None for _, c in facts.ends.values()):
        middle = (facts.ends[1][1] + facts.ends[-1][1]) // 2
    else:  # one switch: turn half a metre before it
        d, c = next(iter(good.items()))
        middle = int(c - d * 0.5 / (facts.cart_m_per_count * facts.cart_sign))
    seen = {d: [c] for d, c in good.items()}
    for _ in range(TRIPS):
        turned = False
        for d in (1, -1):
            if d in good:
                # back from a turn in the middle gently: a hard start back would slip the belt by as
                # much as the hard start out did, the other way, and the count would return
                reason, count = _trip(session, facts, d, good[d], hard=not turned)
                if count is not None:
                    seen[d].append(count)
            elif middle is not None:
                _trip(session, facts, d, middle)
                turned = True
    seen = {d: v for d, v in seen.items() if len(v) >= 2}
    if not seen:
        return StepResult("repeatability", title, SKIP, cause="no switch was reached twice (the firmware refuses "
                          "one direction: a switch input pressed that way)", fix="fix the switches and run again",
                          masked_by=masking(facts))
    spread = {d: (max(v) - min(v)) * facts.cart_m_per_count for d, v in seen.items()}
    m = {f"spread_{'plus' if d > 0 else 'minus'}_x_mm": s * 1000 for d, s in spread.items()}
    m.update({f"counts_{'plus' if d > 0 else 'minus'}_x": v for d, v in seen.items()})
    worst = max(spread.values())
    if worst > REPEAT_TOLERANCE:
        return StepResult("repeatability", title, FAIL, m,
                          f"the count at the same switch moved by {worst * 1000:.1f} mm over {TRIPS} round trips "
                          "with hard starts: the belt slips (skips teeth) or the cart is loose on the belt",
                          "tension the belt and tighten the cart's belt clamp and the pulley set screws "
                          "(thesis Appendix J)", ["belt_slip"])
    return StepResult("repeatability", title, PASS, m, f"within {worst * 1000:.2f} mm over {TRIPS} round trips")


def link(session, prompter, rig, facts):
    """Telemetry rate and frame errors over the whole session."""
    title = "telemetry rate and frame errors of the link"
    s = session.link_stats()
    c = session.columns()
    rate = (c["t"].size - 1) / c["t"][-1] if c["t"][-1] > 0 else 0.0
    s["rate_hz"] = rate
    bad = s["frames_lost"] + s["rejected"]
    driver_fault = bool(np.any(c["flags"] & P.FLAG_DRIVER_FAULT))
    if driver_fault:
        return StepResult("link", title, FAIL, s, "the motor driver reported a fault",
                          "check the driver's supply and the motor for a short", ["driver_fault"])
    if abs(rate / RATE_NOMINAL - 1) > 0.02:
        return StepResult("link", title, FAIL, s, f"telemetry at {rate:.0f} Hz, the firmware sends {RATE_NOMINAL:.0f}",
                          "flash the ipb firmware (firmware/), check the baud rate", ["telemetry_rate"])
    if bad > 1e-4 * max(s["frames"], 1) or s["decode_errors_cart"] or s["decode_errors_pendulum"]:
        return StepResult("link", title, FAIL, s,
                          f"{s['frames_lost']} frames lost, {s['rejected']} rejected, decode errors "
                          f"{s['decode_errors_cart']}/{s['decode_errors_pendulum']} (cart/pendulum)",
                          "use a short shielded USB cable, no hub; shielded encoder cables", ["link_errors"])
    return StepResult("link", title, PASS, s, f"{rate:.0f} Hz, {s['frames']} frames, none lost or rejected")
