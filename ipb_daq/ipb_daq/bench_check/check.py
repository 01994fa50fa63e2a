"""The order of the bench check, and what each step needs from the ones before.

1. the link's first samples: a switch pressed with the cart in the middle (stuck);
2. the pendulum encoder by hand (a full turn), then its rest angle (lift, let go):
   the pendulum becomes the reference for the cart's true direction;
3. each limit switch pressed by hand (its input, before anything is driven);
4. motor polarity and the cart encoder's direction (a pulse; the bob lags);
5. the dead band (slow ramps both ways);
6. the switches at both ends, then the track length from their counts;
7. repeatability of the count at the same switch, with hard starts;
8. the link's rate and errors over everything above.

A step that cannot run because of an earlier FAIL says so: a SKIP with the
cause, and in ``masked_by`` the faults found that hide what it would detect
(:data:`DETECTS`); fixing those and running again is the way to it.
"""
import numpy as np

from . import steps_sensors as S
from . import steps_switches as W
from . import steps_travel as T
from .prompts import CONFIRM_TEXT
from .result import FAIL, SKIP, BenchFacts


#: step name -> the faults it can name (a SKIP of it hides these).
DETECTS = {
    "pendulum_encoder": ("swap_pendulum_encoder", "pendulum_cpr"),
    "motor_polarity": ("reverse_motor", "swap_cart_encoder"),
    "deadband": ("deadband",),
    "limit_inputs": tuple(sorted(W.WORDS)),
    "limit_switches": tuple(sorted(W.WORDS)),
    "track_length": ("cart_cpr",),
    "repeatability": ("belt_slip",),
}


class BenchCheck:
    """Run the check on a :class:`~.session.BenchSession`.

    Parameters
    ----------
    session : BenchSession
    prompter : Prompter
    rig : Rig
    max_deadband : float
        Largest breakaway voltage that passes [V].
    log : callable(str)
        Progress lines.
    """

    def __init__(self, session, prompter, rig, max_deadband=1.0, log=print):
        self.session, self.prompter, self.rig = session, prompter, rig
        self.max_deadband = float(max_deadband)
        self.log = log
        self.facts = BenchFacts()
        self.results = []

    def _run(self, step, *extra):
        self.log(f"... {step.__doc__.splitlines()[0]}")
        result = step(self.session, self.prompter, self.rig, self.facts, *extra)
        self.results.append(result)
        if result.status == FAIL:
            self.facts.found.extend(result.faults)
        self.log(result.line())
        return result

    def run(self):
        """All steps; returns the list of :class:`~.result.StepResult`."""
        c = self.session.columns(self.session.idle(0.5, phase="link"))
        flags = int(np.bitwise_or.reduce(c["flags"]))
        self.facts.rest_pressed = tuple(sorted(T._pressed(flags)))
        self._run(S.pendulum_encoder)
        self._run(S.pendulum_rest)
        self._run(W.limit_inputs)
        if not self.prompter.confirm(CONFIRM_TEXT):
            self.log("stopped before driving the motor (not confirmed)")
            return self.results
        self.session.clear_latch()
        self._run(S.motor_polarity)
        self._run(S.deadband, self.max_deadband)
        self._run(W.limit_switches)
        self._run(T.track_length)
        self._run(T.repeatability)
        self._run(T.link)
        return self.results

    def faults(self):
        """Every fault name the FAILs found, sorted."""
        return sorted({f for r in self.results if r.status == FAIL for f in r.faults})

    def hidden(self):
        """``{fault: [faults that hide it]}`` for every fault a masked SKIP could not look for."""
        out = {}
        for r in self.results:
            if r.status == SKIP and r.masked_by:
                for f in DETECTS.get(r.name, ()):
                    out[f] = sorted(set(out.get(f, [])) | set(r.masked_by))
        return out
