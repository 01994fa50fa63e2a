"""Rank the library's terms by a score test in the shooting problem itself (no fit per term).

The inverse-dynamics force estimate (:mod:`.force_estimate`) is noisy on a
cart driven through a large back-EMF damping: a velocity error of the filter
becomes a force error thousands of times larger, and a real term of a few
hundredths of a newton (quadratic drag) drowns in it, so the sparse
regression proposes nothing although a fit with the term passes the
held-out test easily.  The score (Lagrange-multiplier) test looks at the
term where the verdict looks, in the prediction error of the shooting fit:

* the Jacobian ``J`` of the reference model's shooting residual ``r`` (the
  nominal refit plus any findings, at its fitted point) with respect to its
  free parameters and segment states *and* every library coefficient at 0
  (one Jacobian: about one simulation per column, all terms in the one
  compiled :mod:`.library_term` plant);
* for each term ``j``, with ``P`` the projection off the reference's own
  columns (what its parameters and states would re-absorb): the predicted
  fall of the fit-part cost ``dS_j = (J_j^T P r)^2 / (J_j^T P J_j)`` and the
  Gauss-Newton coefficient ``c_j = -(J_j^T P r) / (J_j^T P J_j)``;
* the predicted ``dBIC_j = n_eff ln(S / (S - dS_j)) - ln n_eff`` with the
  effective sample count of the reference residual (its autocorrelation
  time; the catalogue's evidence uses the same kind of count).

Terms with a predicted ``dBIC`` of at least ``verdict.MIN_BIC`` are
candidates next to the sparse regression's proposals; every candidate is
then fitted and judged on held-out data as before (:mod:`.trial`), so the
test only decides what is *tried*, never what is found.
"""
from dataclasses import dataclass

import numpy as np

from .. import verdict
from ..candidates import autocorrelation_time
from ..model import FitModel
from . import library_term

#: A term's coefficient step for the Jacobian: this force [N] or torque [N m] at the expression's RMS.
PROBE = {"cart": 0.01, "pivot": 1e-3}


@dataclass
class Ranked:
    """One library term's score test: predicted cost fall (share), dBIC and Gauss-Newton coefficient."""

    term: object
    share: float
    delta_bic: float
    coefficient: float


def rank(engine, base, est):
    """:class:`Ranked` for every non-catalogue library term on a coordinate ``est`` moves, best first.

    ``est`` is the :class:`~.force_estimate.ForceEstimate` (its filtered states set each
    coefficient's probe scale).
    """
    lib = library_term.library_term()
    on_ok = set(est.coordinates())
    terms = [t for t in lib.lib_terms if t.on in on_ok]
    if not terms:
        return []
    extra = list(base.model.terms[len(base.model.base_terms):])
    if any(t.name == library_term.NAME for t in extra):
        return []  # the reference already carries a discovered term: rank on the plain model only
    handles = [library_term.DiscoveredTerm(t) for t in terms]
    model = FitModel(engine.rig, extra + [lib] + handles)
    model.free = dict(base.model.free)
    s = est.states[est.valid]
    names_c = []
    for t in terms:
        f = t.function()(s[:, 0], s[:, 1], s[:, 2], s[:, 3], est.u[est.valid])
        rms = float(np.sqrt(np.mean(f ** 2)))
        if not np.isfinite(rms) or rms <= 0:
            names_c.append(None)
            continue
        names_c.append(library_term.add_coefficient(model, t, PROBE[t.on] / rms) + ".coefficient")
    keep = [(t, n) for t, n in zip(terms, names_c) if n is not None]
    if not keep:
        return []
    names0 = list(base.cov_names)
    values = dict(base.values)
    values.update({n: 0.0 for _, n in keep})
    prob = engine.problem(model)
    fit = prob.fit(values, names0 + [n for _, n in keep], states=base.states, max_nfev=0)
    J = fit.jac.toarray() if hasattr(fit.jac, "toarray") else np.asarray(fit.jac)
    r = prob._residual_vector(values, base.states)
    n0, nc = len(names0), len(keep)
    cols_c = np.arange(n0, n0 + nc)
    cols_0 = np.r_[np.arange(n0), np.arange(n0 + nc, J.shape[1])]
    A, B = J[:, cols_0], J[:, cols_c]
    # Project r and the term columns off the reference's own columns (least squares on A).
    coef, *_ = np.linalg.lstsq(A, np.column_stack([r, B]), rcond=None)
    Pr = r - A @ coef[:, 0]
    PB = B - A @ coef[:, 1:]
    sig = base.model.signals()
    S = float(base.train_cost)
    tau = float(np.mean([autocorrelation_time(base.train_residual[:, k]) for k in sig]))
    n_eff = max(2.0, engine.train.t.size * len(sig) / tau)
    out = []
    for j, (t, name) in enumerate(keep):
        info = float(PB[:, j] @ PB[:, j])
        if info <= 0:
            continue
        g = float(PB[:, j] @ Pr)
        dS = min(g * g / info, 0.999 * S)
        step = -g / info * model.free[name].scale
        dbic = n_eff * np.log(S / (S - dS)) - np.log(n_eff)
        out.append(Ranked(t, dS / S, float(dbic), float(step)))
    out.sort(key=lambda x: -x.share)
    return out


def candidates(ranked, min_bic=None):
    """The ranked terms whose predicted dBIC reaches ``min_bic`` (default ``verdict.MIN_BIC``)."""
    min_bic = verdict.MIN_BIC if min_bic is None else min_bic
    return [x for x in ranked if x.delta_bic >= min_bic]
