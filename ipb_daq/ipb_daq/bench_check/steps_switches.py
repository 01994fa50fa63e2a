"""Bench-check steps of the limit switches: each pressed by hand, then both reached by the motor.

The hand presses come first (no motor driven): a switch pressed by hand
must turn on its own input.  They alone tell a dead switch from a stuck
one on the other side with the inputs swapped, which the drives cannot
(the cart stops at the same ends either way, :mod:`.limit_logic`).  The
drives then show that each switch latches where the cart really is.  Both
steps explain what they saw by the simplest wiring that fits all of it.
"""
import numpy as np

from . import limit_logic
from .result import FAIL, PASS, SKIP, StepResult
from .steps_travel import SEARCH_SPEED, _go_to_end, _pressed

#: fault name -> (cause in words, fix)
WORDS = {
    "swap_limits": ("the left and right switch inputs are swapped",
                    "swap the two switch wires at the DAQ (pins of LIMIT_LEFT/LIMIT_RIGHT)"),
    "dead_limit_left": ("the left switch never reports pressed (broken wire or contact)",
                        "check the left switch's wire and its normally-open contact"),
    "dead_limit_right": ("the right switch never reports pressed (broken wire or contact)",
                         "check the right switch's wire and its normally-open contact"),
    "stuck_limit_left": ("the left switch reports pressed with nothing on it",
                         "free the left switch's lever, check its wire for a short to ground"),
    "stuck_limit_right": ("the right switch reports pressed with nothing on it",
                          "free the right switch's lever, check its wire for a short to ground"),
}


def _verdict(name, title, fits, m, ok_text):
    if not fits:
        return StepResult(name, title, FAIL, m, "no wiring explains what the switches did",
                          "check each switch by hand with `ipb daq-monitor`", ["limit_unexplained"])
    faults = fits[0] if len(fits) == 1 else sorted(set.intersection(*map(set, fits)))
    if not fits[0]:
        return StepResult(name, title, PASS, m, ok_text)
    amb = "" if len(fits) == 1 else f" (also consistent: {' | '.join(', '.join(f) or 'none' for f in fits)})"
    return StepResult(name, title, FAIL, m, "; ".join(WORDS[f][0] for f in faults) + amb,
                      "; ".join(WORDS[f][1] for f in faults), faults)


def limit_inputs(session, prompter, rig, facts):
    """Each switch pressed by hand must turn on its own input (left at -x, right at +x)."""
    title = "limit switch inputs (each switch pressed by hand)"
    if not prompter.has_hand:
        return StepResult("limit_inputs", title, SKIP, cause="no hand at the bench (--hand skip): a dead switch "
                          "and a stuck one with swapped inputs look alike to the drives")
    for side in ("left", "right"):
        session.idle(0.1)
        first = session.sample_count()
        prompter.hand(session, f"press_{side}")
        flags = session.columns(slice(first, session.sample_count()))["flags"]
        session.idle(0.3)  # let go
        session.clear_latch()  # the firmware latched the press
        seen = _pressed(int(np.bitwise_or.reduce(flags))) if flags.size else set()
        facts.hand_pressed[side] = sorted(seen - set(facts.rest_pressed))
    m = {"pressed_in_middle": sorted(facts.rest_pressed),
         **{f"{side}_pressed_by_hand_turns_on": v or "nothing new" for side, v in facts.hand_pressed.items()}}
    fits = limit_logic.explain(facts.rest_pressed, {}, None, facts.hand_pressed)
    return _verdict("limit_inputs", title, fits, m, "each switch turns on its own input, none is on at rest")


def limit_switches(session, prompter, rig, facts):
    """Both ends: which input presses where; the simplest wiring that explains it (and the hand presses)."""
    title = "limit switches latch, on the right sides"
    if facts.motor_sign is None:
        return StepResult("limit_switches", title, SKIP, cause="motor polarity unknown (previous step)")
    if facts.motor_sign < 0:
        return StepResult("limit_switches", title, SKIP,
                          cause="not driven to the switches: with the motor leads reversed the firmware's "
                          "latch guards the wrong end", fix="swap the motor leads, then run the check again",
                          masked_by=["reverse_motor"])
    refused = []
    for d in (1, -1):
        outcome = _go_to_end(session, facts, d, SEARCH_SPEED)
        if outcome[0] == "refused":
            refused.append(d)
            break  # the cart sits on a switch the firmware will not let it leave
        facts.ends[d] = outcome
    outcomes = {d: facts.ends[d][0] for d in facts.ends}
    fits = limit_logic.explain(facts.rest_pressed, outcomes, facts.motor_sign, facts.hand_pressed)
    m = {"pressed_in_middle": sorted(facts.rest_pressed), "at_plus_x": outcomes.get(1, "not reached"),
         "at_minus_x": outcomes.get(-1, "not reached")}
    if refused:
        m["note"] = ("the firmware refused to drive off the switch the cart stopped on (it latches a pressed "
                     "input in the direction it believes the cart goes): push the cart off it by hand")
    m["ends"] = {str(d): list(v) for d, v in facts.ends.items()}
    return _verdict("limit_switches", title, fits, m, "right switch at +x, left at -x, both latch")
