"""Parameter constancy of a proposed term: the held-out part alone must give it the same coefficient.

A physical term has one coefficient; a library form standing in for a
different function does not.  A pivot detent ``-T tanh(theta / 5 mrad)``
fitted as ``c theta**3`` is the example the held-out test cannot reject (it
cuts the held-out error by 67 % and leaves 1.2x the encoder noise): the
cubic that best mimics a detent depends on how far the pendulum swings (a
describing-function argument: the detent's equivalent stiffness at swing
amplitude ``A`` is ``4 T / (pi A)``, a cubic spring's ``(3/4) c A**2``), so
on a part of the recording with other amplitudes the fitted ``c`` is another
number.  The test is the classical one of structural stability (Chow's test
of equal coefficients in two sub-samples), done where the verdict looks:

1. the model with the term is fitted on the fit part as usual (nominal
   parameters, catalogue findings and the term's coefficient ``c_fit``
   together);
2. with every other parameter held at those values, the term's coefficient
   alone (and the shooting segments' states) is refitted on the held-out
   part: ``c_held``; its 1-sigma ``s_held`` and the fit part's ``s_fit`` are
   both *conditional* ones (only the coefficient free, at the fit part's
   optimum, where the conditional estimate is ``c_fit`` itself), each inflated
   for its residual's autocorrelation (``sqrt(tau / stride)``, as
   :meth:`Engine.stderr_inflation`), so the two estimates differ by their
   noise alone when the term is right;
3. the coefficient is *not constant* when ``|c_held - c_fit|`` exceeds
   :data:`MAX_Z` times ``sqrt(s_fit**2 + s_held**2)``.

Holding the nominal parameters at their fit-part values keeps the held-out
refit to the one number the test is about; freeing them on the 30 % held-out
part lets the inertia and damping trade against the term (the coefficient's
error grows 10-100x there, and the test would pass everything).  The
marginal fit-part error (the coefficient's error with the nominal parameters
free, what the report states) is 10-100x the conditional one for a term
nearly collinear with a nominal feature (``theta`` with the pivot inertia on
a swing) and would hide a drift: the detent's ``+0.0026 theta`` drifts 5 %
at z = 0.3 on the marginal errors, z = 19 on the conditional ones.

On the discovery suite (2026-12-16, measured before the rule was used) the right library terms gave
``c_held / c_fit`` of 0.98-1.01 at ``|z|`` <= 1.8 (the 14 found cases of both generators; 1.8 the
quadratic cart drag, all others <= 0.9); the
detents' softening cubics 0.73 (z = 12.5) and 0.59 (z = 11.6), the anti-springs ``+0.0026 theta``
and ``+0.0031 theta`` that were tried next 0.95 (z = 19.5) and 0.96 (z = 5.7).  ``MAX_Z = 3`` is
the conventional 3 sigma, picked with these numbers in view (so the suite's counts are in-sample
for this rule; the margins are wide on both sides).  Out of sample, on the suite's recordings at
seed 1: the right terms 0.99-1.01 at ``|z|`` <= 1.0, the detent's cubic 0.48 (z = 13.0), its
anti-spring 0.97 (z = 6.8) (docs/results.md).  A coefficient that really drifts (with
temperature, say) over the recording is reported as not constant too, with both values.  So is a
real term whose form is only approximately right: on the real MultiArm swing the same test says the
catalogue's own dry friction and air drag (found there with 78 % and 75 % held-out gains) are not
constant (the small swings at the end want 21 % and 84 % more; docs/results.md,
``benchmarks/diagnose_constancy_of_findings.py``).
"""
import math
from dataclasses import dataclass

import numpy as np

from ..candidates import autocorrelation_time, stride_for
from ..errors import DiagnoseError

#: The held-out coefficient must lie within this many combined (conditional) standard errors of the fit part's.
MAX_Z = 3.0
#: Levenberg-Marquardt iterations of the held-out refit (one coefficient and the segment states).
MAX_ITER = 30


@dataclass
class Constancy:
    """The two coefficients of one term and the verdict (module docstring)."""

    fit: float
    fit_stderr: float
    heldout: float
    heldout_stderr: float

    @property
    def z(self):
        """``(c_held - c_fit) / sqrt(s_fit**2 + s_held**2)`` (inf when both errors are 0)."""
        s = math.hypot(self.fit_stderr, self.heldout_stderr)
        d = self.heldout - self.fit
        return d / s if s > 0 else (0.0 if d == 0 else math.copysign(math.inf, d))

    @property
    def drift(self):
        """``c_held / c_fit - 1``."""
        return self.heldout / self.fit - 1.0 if self.fit != 0 else math.inf

    @property
    def constant(self):
        """True when the coefficients differ by at most ``MAX_Z`` combined standard errors."""
        if not (math.isfinite(self.heldout) and math.isfinite(self.fit)):
            return False
        return abs(self.z) <= MAX_Z

    def to_json(self):
        """Plain dict for the diagnosis JSON (a non-finite number as None: strict JSON has no inf)."""
        vals = {"fit": self.fit, "fit_stderr": self.fit_stderr, "heldout": self.heldout,
                "heldout_stderr": self.heldout_stderr, "z": self.z, "drift": self.drift}
        out = {k: float(v) if math.isfinite(v) else None for k, v in vals.items()}
        out["constant"] = bool(self.constant)
        return out


def conditional_coefficient(engine, cand, name, rec=None, states=None, max_iter=MAX_ITER):
    """``(c, s)``: parameter ``name`` of Score ``cand`` refitted alone on ``rec`` (default: the fit part).

    Every other parameter stays at its value in ``cand``; the shooting segments' states start
    from ``states`` (default: estimated from the data) and are refined.  ``s`` is the
    conditional 1-sigma inflated for the residual's autocorrelation.  Raises
    :class:`DiagnoseError` when ``rec`` is too short or ``name`` gets no standard error.
    """
    rec = engine.train if rec is None else rec
    if rec.t.size < 10:
        raise DiagnoseError("too few samples to refit a coefficient")
    prob = engine.problem(cand.model, rec)
    fit = prob.fit(dict(cand.values), [name], states=states, max_nfev=max_iter)
    se = fit.stderr.get(name)
    if se is None or not np.isfinite(se) or se <= 0:
        raise DiagnoseError(f"no standard error for {name} on {rec.name}")
    sig = cand.model.signals()
    tau = float(np.mean([autocorrelation_time(fit.residual[:, s]) for s in sig]))
    return float(fit.values[name]), float(se) * math.sqrt(max(1.0, tau / stride_for(rec)))


def check(engine, cand, name, max_iter=MAX_ITER):
    """:class:`Constancy` of parameter ``name`` of Score ``cand`` (fitted on ``engine``'s fit part).

    The fit part's conditional error comes from a refit started at ``cand``'s own optimum
    (segment states included), which moves the coefficient by nothing but round-off.
    """
    c_f, s_f = conditional_coefficient(engine, cand, name, states=cand.states, max_iter=2)
    held = engine.rec.slice(engine.cut, engine.rec.t.size, " [held-out]")
    c_h, s_h = conditional_coefficient(engine, cand, name, rec=held, max_iter=max_iter)
    return Constancy(c_f, s_f, c_h, s_h)
