"""Which limit-switch wiring explains what the cart saw: the fewest faults that fit.

Observations: the inputs pressed with the cart in the middle, and for each
physical end (+1 right, -1 left) what ended the drive there: the input that
pressed (``"left"``/``"right"``), ``"none"`` (the cart stalled at the end
stop), or ``"blocked"`` (the firmware latched at once: it refuses to drive
towards an input that is already pressed).  Where a hand was at the bench,
also the inputs that came on while the hand pressed each physical switch
(``hand``: ``{"left": {...}, "right": {...}}``): only these split a dead
switch from a stuck one on the other side with the inputs swapped, since
the motor drives see the same ends either way.  A hypothesis is a wiring
(inputs swapped or not) and a state per physical switch (ok, dead, stuck);
:func:`explain` returns the hypotheses that predict the observations with
the fewest faults.
"""
import itertools

STATES = ("ok", "dead", "stuck")
SIDES = ("left", "right")


def _input_of(side, swapped):
    return {"left": "right", "right": "left"}[side] if swapped else side


def predict_hand(swapped, states):
    """``{"left": inputs, "right": inputs}`` that come on while a hand presses each physical switch."""
    return {s: frozenset([_input_of(s, swapped)] if states[s] == "ok" else []) for s in SIDES}


def predict(swapped, states, motor_sign):
    """``(pressed_at_rest, {+1: outcome, -1: outcome})`` of a hypothesis.

    Parameters
    ----------
    swapped : bool
        Left and right inputs swapped.
    states : dict
        ``{"left": state, "right": state}`` of the physical switches.
    motor_sign : int
        Physical direction (+1/-1) a positive voltage drives the cart.
    """
    rest = frozenset(_input_of(s, swapped) for s in SIDES if states[s] == "stuck")
    ends = {}
    for d in (1, -1):
        towards = "right" if d * motor_sign > 0 else "left"  # the firmware's rule: +duty towards right
        side = "right" if d > 0 else "left"
        if towards in rest:
            ends[d] = "blocked"
        elif states[side] == "ok":
            ends[d] = _input_of(side, swapped)
        else:
            ends[d] = "none"
    return rest, ends


def faults_of(swapped, states):
    """Fault names of a hypothesis (the bench check's names), sorted."""
    out = [f"{states[s]}_limit_{s}" for s in SIDES if states[s] != "ok"]
    return sorted(out + (["swap_limits"] if swapped else []))


def explain(pressed_at_rest, ends, motor_sign, hand=None):
    """The simplest hypotheses (lists of fault names) that predict the observations.

    ``ends`` may omit a direction that was not driven (or be empty: no drive),
    ``hand`` a switch that was not pressed by hand (or be None); an empty list
    means no hypothesis fits (something else is wrong: a switch that chatters,
    a cart that stalled before an end).
    """
    seen = frozenset(pressed_at_rest)
    hand = {s: frozenset(v) for s, v in (hand or {}).items()}
    fits = []
    for swapped in (False, True):
        for left, right in itertools.product(STATES, STATES):
            states = {"left": left, "right": right}
            rest, pred = predict(swapped, states, motor_sign or 1)
            by_hand = predict_hand(swapped, states)
            if (rest == seen and all(pred[d] == ends[d] for d in ends)
                    and all(by_hand[s] == hand[s] for s in hand)):
                fits.append(faults_of(swapped, {"left": left, "right": right}))
    if not fits:
        return []
    fewest = min(len(f) for f in fits)
    return [f for f in fits if len(f) == fewest]
