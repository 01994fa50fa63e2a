"""Sparse regression of the residual force on the term library, with PySINDy's STLSQ.

For each moving coordinate (cart force, pivot torque) separately, on the
fit part of the recording:

1. **Columns.**  Every :mod:`.library` term on that coordinate, evaluated at
   the filtered states and smoothed by the estimate's own filter, plus two
   kinds of *hint* columns that no ``term`` can express: the input's recent
   past (``u`` 2, 6 and 12 ms ago on the cart: a drive lag) and the
   acceleration couplings ``cos(theta) theta''`` / ``cos(theta) x''`` (the
   pendulum's ``m l`` differs from the rig file).
2. **Projection.**  The nominal model's own features are projected out of
   the target and the columns (Frisch-Waugh): for the pivot ``theta''``
   (inertia), ``theta'`` (viscous friction), ``cos theta`` (encoder offset)
   and a constant; for the cart ``x''`` (moving mass), ``x'`` (back-EMF,
   viscous friction), ``u`` (motor gain) and a constant.  The nominal refit
   already moved those parameters to absorb what it could of the missing
   term; the projection gives the term back its full size.  A column left
   with less than ``MIN_RESIDUAL_SHARE`` of its RMS after the projection is
   not identifiable here (it looks like a nominal parameter) and is dropped.
3. **Weights and scale.**  Rows are weighted by the estimate's ``1/sigma``,
   columns scaled to unit RMS.
4. **STLSQ path.**  :class:`pysindy.STLSQ` at thresholds from
   ``0.02`` to ``2`` target RMS (standardised coefficients); each support is
   cleared of near-collinear members (:func:`prune_collinear`, variance
   inflation above ``MAX_VIF``) and refit by least squares; the one with
   the lowest BIC wins, the BIC computed with the effective sample count
   ``n / tau`` (``tau`` the autocorrelation time of the regression residual:
   neighbouring samples share the filter window).

A selected term is a *proposal*: :mod:`.verdict` fits it into the model and
tests it on held-out data like a catalogue effect.
"""
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..candidates import autocorrelation_time
from . import library
from .force_estimate import smooth

#: A column keeping less than this share of its RMS after projecting out the nominal features is dropped.
MIN_RESIDUAL_SHARE = 0.01
#: STLSQ thresholds, in standardised coefficient units (fraction of the target's RMS).
THRESHOLDS = tuple(np.geomspace(0.02, 2.0, 16))
#: The selection, and each proposed term alone, must explain at least this share of the projected
#: residual force's variance.
MIN_EXPLAINED = 0.05
#: ... and lower the regression BIC by at least this much (effective samples).
MIN_BIC_GAIN = 10.0
#: Projected columns at least this correlated with a selected one are tried as its alternatives.
ALTERNATIVE_CORRELATION = 0.9
#: Largest variance inflation factor of a selected column (:func:`prune_collinear`).
MAX_VIF = 10.0
#: Input lags of the hint columns [s].
INPUT_LAGS_S = (0.002, 0.006, 0.012)


@dataclass
class Column:
    """One regression column: a library term or a hint."""

    name: str
    on: str
    family: str
    values: np.ndarray
    term: object = None   # the LibraryTerm, None for a hint
    words: str = ""


@dataclass
class Selection:
    """Result of :func:`fit` on one coordinate."""

    on: str
    columns: list                 # Column objects that entered the regression
    dropped: dict                 # name -> why
    coef: dict                    # name -> coefficient (physical units)
    stderr: dict                  # name -> 1-sigma (effective-sample OLS on the support)
    explained: float              # share of projected target variance explained by the support
    bic_gain: float
    contributions: dict = field(default_factory=dict)  # name -> share of explained variance
    n_eff: float = 0.0
    X: np.ndarray = None          # projected, scaled columns (rows of the fit part)
    y: np.ndarray = None          # projected, weighted target
    scales: np.ndarray = None     # RMS of each projected column (physical -> standardised)

    def alternatives(self, name, min_correlation=ALTERNATIVE_CORRELATION):
        """Library terms (not catalogue, not selected) whose projected column correlates with ``name``'s.

        After the nominal features are projected out, e.g. ``theta`` and
        ``theta**3`` can be nearly the same column; which one STLSQ keeps is
        then up to the noise, so both are worth a held-out test.
        """
        names = [c.name for c in self.columns]
        if self.X is None or name not in names:
            return []
        a = self.X[:, names.index(name)]
        out = []
        for j, col in enumerate(self.columns):
            if col.name == name or col.name in self.coef or col.term is None or col.term.catalogue:
                continue
            r = abs(float(a @ self.X[:, j]) / max(float(np.linalg.norm(a) * np.linalg.norm(self.X[:, j])), 1e-300))
            if r >= min_correlation:
                xj = self.X[:, j]
                out.append((r, col.term, float(xj @ self.y / (xj @ xj) / self.scales[j])))
        return [(t, c) for _, t, c in sorted(out, key=lambda o: -o[0])]

    @property
    def support(self):
        """Selected column names, largest contribution first."""
        return sorted(self.coef, key=lambda k: -self.contributions.get(k, 0.0))

    def proposals(self):
        """Selected *library* terms that are not catalogue effects, largest contribution first."""
        by_name = {c.name: c for c in self.columns}
        out = []
        if self.explained < MIN_EXPLAINED or self.bic_gain < MIN_BIC_GAIN:
            return out
        for name in self.support:
            col = by_name[name]
            if self.contributions.get(name, 0.0) < MIN_EXPLAINED:
                continue
            if col.term is not None and not col.term.catalogue:
                out.append((col.term, self.coef[name], self.stderr[name]))
        return out


def columns(est, on):
    """Regression columns (library terms and hints) for coordinate ``on`` of estimate ``est``."""
    s = est.states
    x, th, xd, thd = (s[:, j] for j in range(4))
    xdd, thdd = est.model_acc[:, 0], est.model_acc[:, 1]
    out = []
    for term in library.terms(on):
        v = smooth(term.function()(x, th, xd, thd, est.u), est.window)
        out.append(Column(term.expression, on, term.family, v, term, term.words))
    if on == "cart":
        dt = float(est.t[1] - est.t[0])
        for lag in INPUT_LAGS_S:
            k = max(1, int(round(lag / dt)))
            v = np.concatenate([np.full(k, est.u[0]), est.u[:-k]])
            out.append(Column(f"u(t-{1e3 * lag:.0f}ms)", on, "input_history", smooth(v, est.window),
                              words=f"the input {1e3 * lag:.0f} ms earlier"))
        out.append(Column("cos(theta)*theta_ddot", on, "coupling_inertia", np.cos(th) * thdd,
                          words="the pendulum's acceleration coupling (m l)"))
    else:
        out.append(Column("cos(theta)*x_ddot", on, "coupling_inertia", np.cos(th) * xdd,
                          words="the cart's acceleration coupling (m l)"))
    return out


def absorbers(est, on):
    """Columns of the nominal model's own features for coordinate ``on`` (module docstring)."""
    s, a = est.averaged, est.model_acc
    one = np.ones(len(s))
    if on == "pivot":
        return np.column_stack([a[:, 1], s[:, 3], np.cos(s[:, 1]), one])
    return np.column_stack([a[:, 0], s[:, 2], est.u_averaged, one])


def _project(A, y):
    q, _ = np.linalg.qr(A)
    return y - q @ (q.T @ y)


def prune_collinear(X, y, support, max_vif=None):
    """``support`` without near-collinear members: while a selected column's variance inflation factor
    exceeds ``max_vif`` (default :data:`MAX_VIF`), drop the one of those whose removal raises the
    residual least.

    After the projection, forms like ``theta``, ``theta**3`` and ``sin(theta)`` can be nearly
    linearly dependent (Taylor); least squares then fits a cancelling combination with large
    opposite coefficients, which is no physics.  Computed on the Gram matrix ``X^T X`` (the
    residuals of the candidate supports follow from it without touching the samples again).
    """
    max_vif = MAX_VIF if max_vif is None else max_vif
    supp = list(support)
    if len(supp) < 2:
        return tuple(supp)
    n = X.shape[0]
    G, b, yy = X.T @ X, X.T @ y, float(y @ y)
    mean = X.mean(axis=0)
    cov = (G - n * np.outer(mean, mean)) / max(n - 1, 1)

    def rss(keep):
        Gk = G[np.ix_(keep, keep)]
        c = np.linalg.lstsq(Gk, b[keep], rcond=None)[0]
        return yy - float(b[keep] @ c)

    while len(supp) >= 2:
        c = cov[np.ix_(supp, supp)]
        d = np.sqrt(np.maximum(np.diag(c), 1e-300))
        try:
            vif = np.diag(np.linalg.inv(c / np.outer(d, d)))
        except np.linalg.LinAlgError:
            vif = np.full(len(supp), np.inf)
        high = [j for j in range(len(supp)) if vif[j] > max_vif]
        if not high:
            break
        costs = [rss([k for i, k in enumerate(supp) if i != j]) for j in high]
        del supp[high[int(np.argmin(costs))]]
    return tuple(supp)


def _bic(rss, n_eff, n, k):
    return n_eff * np.log(max(rss, 1e-300) / n) + k * np.log(n_eff)


def fit(est, on, rows):
    """:class:`Selection` for coordinate ``on`` on the sample indices ``rows`` (the fit part)."""
    import pysindy as ps
    y_all, sig_all = est.signal(on)
    rows = np.asarray(rows)
    rows = rows[est.valid[rows]]
    w = 1.0 / np.maximum(sig_all[rows], 1e-300)
    A = absorbers(est, on)[rows] * w[:, None]
    y = _project(A, y_all[rows] * w)
    cols, dropped, X, scales = [], {}, [], []
    for col in columns(est, on):
        raw = col.values[rows] * w
        proj = _project(A, raw)
        rms_raw, rms_p = float(np.sqrt(np.mean(raw ** 2))), float(np.sqrt(np.mean(proj ** 2)))
        if not np.all(np.isfinite(proj)) or rms_raw == 0 or rms_p < MIN_RESIDUAL_SHARE * rms_raw:
            dropped[col.name] = "not excited, or indistinguishable from the nominal parameters here"
            continue
        cols.append(col)
        X.append(proj / rms_p)
        scales.append(rms_p)
    n = y.size
    rss0 = float(y @ y)
    tau0 = autocorrelation_time(y)
    if not cols or rss0 <= 0:
        return Selection(on, cols, dropped, {}, {}, 0.0, 0.0, n_eff=n / tau0)
    X = np.column_stack(X)
    empty = Selection(on, cols, dropped, {}, {}, 0.0, 0.0, n_eff=n / tau0, X=X, y=y, scales=np.asarray(scales))
    y_rms = float(np.sqrt(rss0 / n))
    best, seen = None, []
    # STLSQ's ridge regressions and thresholds depend on X and y only through X^T X and X^T y, so
    # it runs on the QR-reduced system (R, Q^T y): the same coefficients at a fraction of the cost.
    Q, R = np.linalg.qr(X)
    z = Q.T @ y
    for thr in THRESHOLDS:
        opt = ps.STLSQ(threshold=thr * y_rms, alpha=1e-6 * n, max_iter=20)
        with warnings.catch_warnings():  # "eliminated all coefficients" is an expected end of the path
            warnings.simplefilter("ignore", UserWarning)
            opt.fit(R, z[:, None])
        supp = prune_collinear(X, y, tuple(np.nonzero(np.asarray(opt.coef_).ravel())[0]))
        if best is not None and any(b == supp for b in seen):
            continue
        seen.append(supp)
        c = np.zeros(X.shape[1])
        if supp:
            c[list(supp)] = np.linalg.lstsq(X[:, list(supp)], y, rcond=None)[0]
        r = y - X @ c
        tau = autocorrelation_time(r)
        n_eff = max(2.0, n / tau)
        gain = _bic(rss0, n_eff, n, 0) - _bic(float(r @ r), n_eff, n, len(supp))
        if best is None or gain > best[3]:
            best = (supp, c, r, gain, n_eff)
    supp, c, r, gain, n_eff = best
    if not supp:
        return empty
    Xs = X[:, list(supp)]
    cs, *_ = np.linalg.lstsq(Xs, y, rcond=None)
    r = y - Xs @ cs
    # OLS covariance inflated by the residual's autocorrelation time (n / n_eff).
    cov = np.linalg.pinv(Xs.T @ Xs) * float(r @ r) / max(1.0, n - len(supp)) * (n / n_eff)
    coef, stderr, contrib = {}, {}, {}
    explained_ss = rss0 - float(r @ r)
    for j, k in enumerate(supp):
        name = cols[k].name
        coef[name] = float(cs[j] / scales[k])
        stderr[name] = float(np.sqrt(max(cov[j, j], 0.0)) / scales[k])
        alone = Xs[:, j] * cs[j]
        contrib[name] = float(alone @ alone) / max(rss0, 1e-300)
    return Selection(on, cols, dropped, coef, stderr, float(explained_ss / rss0), float(gain), contrib, n_eff, X, y,
                     np.asarray(scales))
