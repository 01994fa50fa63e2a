"""How well a nominal refit conceals an effect (open-loop suite): the two concealment criteria.

1. **Residual**: the refit nominal model's residual RMS over the encoder
   quantisation RMS (worst signal); concealed when <= 2.
2. **Aggregate**: an observable that summarises what the effect does to a
   whole recording is computed twice, from the recording and from one
   open-loop simulation of the refit nominal model (its re-tuned viscous
   frictions, motor gain, moving mass, inertia and encoder offset, started
   from the refit's first segment state, driven by the recorded input).  The
   effect is concealed when, for each of its aggregates,

       |A_data - A_model| <= Z_TOLERANCE * sigma,

   ``sigma`` the measurement uncertainty of that difference on this
   recording: the standard error of the same difference measured on
   ``BLOCKS`` equal blocks (what it scatters by over independent parts of
   the run: encoder noise, stamp jitter, and whatever the nominal model
   misses there), combined with the refit's own uncertainty of the model's
   aggregate (the refit parameters' Jacobian covariance propagated linearly
   through one open-loop run per parameter), ``Z_TOLERANCE = 2`` a two-sided
   ~95 % interval.  Paired blocks make the tolerance as tight as the data
   allow: what data and model share (the excitation, the phase of a swing)
   cancels.

3. **Aggregate fit** (the closed-loop suite's KPI fit, open loop): the
   nominal model's values are tuned inside the tolerance of the rig file's
   values (:data:`TOLERANCE`) until its open-loop run reproduces each of the
   effect's aggregates within ``Z_TOLERANCE`` standard errors of the paired
   blocks (:func:`aggregate_fit`): the effect is then indistinguishable, by
   what it does to the whole recording, from nominal values that are off by
   no more than the rig file's own uncertainty.

Aggregates (all from measured positions only):

=================  =========================================================  ======
``decay_time``     time constant of the swing amplitude, ``-1 / slope`` of     s
                   ln(sqrt 2 RMS of theta about its block mean) over blocks
``speed_per_volt`` least-squares slope of cart speed on the input              m/(V s)
``drift_speed``    its intercept: cart speed at zero input                      m/s
``response_lag``   lag of the peak of the input / cart-speed cross-correlation  s
                   (parabolic sub-sample peak)
``mean_angle``     mean measured pendulum angle                                 rad
=================  =========================================================  ======

Which aggregates belong to which effect is :data:`EFFECT_AGGREGATES` (the
issue's examples: decay time for pivot friction and drag, steady speed per
volt for cart friction and dead zone, drift and rest angle for tilt,
response timing for delay and belt, mean angle offset for encoder slip).
"""
import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import savgol_filter

from ipb_sim.diagnose.errors import DiagnoseError
from ipb_sim.diagnose.intervals import RIG_VALUE_TOLERANCE

#: Blocks the recording is cut into for the measurement uncertainty.
BLOCKS = 8
#: Tolerance in standard errors of the data's aggregate (two-sided ~95 %).
Z_TOLERANCE = 2.0
#: Residual criterion: refit RMS within this factor of the quantisation RMS.
NOISE_FACTOR = 2.0
#: Savitzky-Golay window for the cart speed [s] (as the shooting states use).
SPEED_WINDOW_S = 0.06
#: Largest lag searched by :func:`response_lag` [s].
MAX_LAG_S = 0.3

EFFECT_AGGREGATES = {
    "pendulum_coulomb_friction": ("decay_time",),
    "pendulum_air_drag": ("decay_time",),
    "cart_coulomb_friction": ("speed_per_volt",),
    "voltage_deadzone": ("speed_per_volt",),
    "track_tilt": ("drift_speed", "mean_angle"),
    "input_delay": ("response_lag",),
    "belt_compliance": ("response_lag",),
    "pendulum_encoder_slip": ("mean_angle",),
}

#: Multiplicative range [low, high] around the rig file's value of each nominal parameter the
#: aggregate fit may tune: the rig values' tolerances of the diagnoser's intervals (why each is
#: uncertain: ``ipb_sim.diagnose.intervals``).  The encoder offset stays at its refit value.
TOLERANCE = dict(RIG_VALUE_TOLERANCE)
#: Open-loop runs one aggregate fit may spend.
AGGREGATE_FIT_MAX_RUNS = 200

UNITS = {"decay_time": "s", "speed_per_volt": "m/(V s)", "drift_speed": "m/s", "response_lag": "s",
         "mean_angle": "rad"}


class ConcealmentError(DiagnoseError):
    """An aggregate cannot be measured on this recording (e.g. no input, no swing)."""


def cart_speed(t, x, window_s=SPEED_WINDOW_S):
    """Cart speed [m/s]: Savitzky-Golay (cubic) derivative of positions ``x`` [m] at times ``t`` [s]."""
    t = np.asarray(t, dtype=float)
    dt = (t[-1] - t[0]) / (t.size - 1)
    win = max(7, int(round(window_s / dt)) | 1)
    if win >= t.size:
        raise ConcealmentError(f"{t.size} samples are too few for a {window_s} s speed window")
    return savgol_filter(np.asarray(x, dtype=float), win, 3, deriv=1, delta=dt)


def _speed_fit(t, x, u):
    u = np.asarray(u, dtype=float)
    if np.ptp(u) <= 0:
        raise ConcealmentError("the input is constant: no speed per volt")
    v = cart_speed(t, x)
    a = np.stack([np.ones_like(u), u], axis=1)
    coef, *_ = np.linalg.lstsq(a, v, rcond=None)
    return coef


def speed_per_volt(t, x, u):
    """Least-squares slope of the cart speed on the input [m/s per V]."""
    return float(_speed_fit(t, x, u)[1])


def drift_speed(t, x, u):
    """Intercept of the cart-speed-on-input fit: cart speed at zero input [m/s]."""
    return float(_speed_fit(t, x, u)[0])


def response_lag(t, x, u, max_lag_s=MAX_LAG_S):
    """Lag [s] at which the cart speed best correlates with the input (peak of the cross-correlation).

    The peak's position is refined by a parabola through the three samples
    around it, so lags below one sample interval are resolved.
    """
    t = np.asarray(t, dtype=float)
    dt = (t[-1] - t[0]) / (t.size - 1)
    u = np.asarray(u, dtype=float) - np.mean(u)
    if not np.any(u):
        raise ConcealmentError("the input is constant: no response lag")
    v = cart_speed(t, x)
    v = v - np.mean(v)
    nlag = max(2, min(int(round(max_lag_s / dt)), t.size // 2))
    c = np.array([np.dot(u[:u.size - k], v[k:]) / (u.size - k) for k in range(nlag + 1)])
    k = int(np.argmax(c))
    if 0 < k < nlag:
        den = c[k - 1] - 2 * c[k] + c[k + 1]
        shift = 0.5 * (c[k - 1] - c[k + 1]) / den if den < 0 else 0.0
    else:
        shift = 0.0
    return float((k + shift) * dt)


def mean_angle(t, theta):
    """Mean measured pendulum angle [rad]."""
    return float(np.mean(theta))


def swing_amplitudes(t, theta, blocks=BLOCKS):
    """Block mid times [s] and swing amplitudes ``sqrt(2) * RMS(theta - block mean)`` [rad]."""
    t = np.asarray(t, dtype=float)
    idx = np.array_split(np.arange(t.size), blocks)
    mids = np.array([0.5 * (t[i[0]] + t[i[-1]]) for i in idx])
    amps = np.array([math.sqrt(2.0) * np.std(theta[i]) for i in idx])
    return mids, amps


def decay_time(t, theta, blocks=BLOCKS):
    """Swing amplitude time constant [s] and its regression standard error [s].

    ``ln A`` of the block amplitudes (:func:`swing_amplitudes`) is fitted by a
    straight line; the decay time is ``-1 / slope``.  An amplitude that does
    does not fall raises :class:`ConcealmentError`.
    """
    mids, amps = swing_amplitudes(t, theta, blocks)
    if np.any(amps <= 0):
        raise ConcealmentError("the pendulum does not swing in every block: no decay time")
    slope, se_slope = _line_slope(mids, np.log(amps))
    if slope >= 0:
        raise ConcealmentError("the swing amplitude does not decay: no decay time")
    return -1.0 / slope, se_slope / slope ** 2


_SCALAR = {"speed_per_volt": speed_per_volt, "drift_speed": drift_speed, "response_lag": response_lag}


def _scalar_fn(name):
    if name == "mean_angle":
        return lambda t, q, u: mean_angle(t, q[:, 1])
    if name in _SCALAR:
        return lambda t, q, u: _SCALAR[name](t, q[:, 0], u)
    raise ConcealmentError(f"unknown aggregate {name!r} (known: {', '.join(UNITS)})")


def aggregate(name, t, q, u, blocks=BLOCKS):
    """Aggregate ``name`` of a recording ``(t, q=[x, theta], u)`` [unit in :data:`UNITS`]."""
    t, q, u = np.asarray(t, dtype=float), np.asarray(q, dtype=float), np.asarray(u, dtype=float)
    if name == "decay_time":
        return decay_time(t, q[:, 1], blocks)[0]
    return float(_scalar_fn(name)(t, q, u))


def paired_difference(name, t, q_data, q_model, u, blocks=BLOCKS):
    """Data-minus-model difference of aggregate ``name`` and its standard error.

    The standard error comes from the same difference measured on ``blocks``
    equal blocks (scatter / sqrt(blocks)): what the two runs share (the
    excitation, the swing's phase) cancels, what the data has on top (noise,
    unmodelled behaviour) does not.  For ``decay_time`` the difference is that
    of the decay *rates* [1/s], from the straight-line fit of
    ``ln(A_data / A_model)`` over the blocks, with its regression standard error.
    """
    t, u = np.asarray(t, dtype=float), np.asarray(u, dtype=float)
    q_data, q_model = np.asarray(q_data, dtype=float), np.asarray(q_model, dtype=float)
    if name == "decay_time":
        mids, a_data = swing_amplitudes(t, q_data[:, 1], blocks)
        _, a_model = swing_amplitudes(t, q_model[:, 1], blocks)
        if np.any(a_data <= 0) or np.any(a_model <= 0):
            raise ConcealmentError("the pendulum does not swing in every block: no decay time")
        slope, se = _line_slope(mids, np.log(a_data / a_model))
        return -slope, se  # decay rate data minus model [1/s]
    fn = _scalar_fn(name)
    diff = fn(t, q_data, u) - fn(t, q_model, u)
    per = [fn(t[i], q_data[i], u[i]) - fn(t[i], q_model[i], u[i])
           for i in np.array_split(np.arange(t.size), blocks)]
    return float(diff), float(np.std(per, ddof=1) / math.sqrt(blocks))


def _line_slope(x, y):
    a = np.stack([np.ones_like(x), x], axis=1)
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    resid = y - a @ coef
    dof = max(1, x.size - 2)
    se = math.sqrt(float(resid @ resid) / dof / float(np.sum((x - x.mean()) ** 2)))
    return float(coef[1]), se


@dataclass
class AggregateMatch:
    """One aggregate from the data and from the refit nominal model, and their paired difference.

    ``difference`` and ``sigma`` are in the aggregate's unit, except for
    ``decay_time`` where they are decay rates [1/s] (see :func:`paired_difference`).
    """

    name: str
    unit: str
    data: float
    model: float
    difference: float
    sigma_data: float
    sigma_refit: float = 0.0

    @property
    def sigma(self):
        """Standard error of the difference: data's (paired blocks) and refit's, combined."""
        return math.hypot(self.sigma_data, self.sigma_refit)

    @property
    def z(self):
        """``|difference| / sigma`` (inf when sigma is 0 and they differ)."""
        d = abs(self.difference)
        if d == 0:
            return 0.0
        return d / self.sigma if self.sigma > 0 else math.inf

    @property
    def matched(self):
        """True when the model is within ``Z_TOLERANCE`` standard errors of the data."""
        return bool(self.z <= Z_TOLERANCE)

    @property
    def relative(self):
        """``(model - data) / |data|``."""
        return (self.model - self.data) / abs(self.data) if self.data else math.inf

    def to_dict(self):
        """Plain dict (for JSON)."""
        return {"aggregate": self.name, "unit": self.unit, "data": self.data, "model": self.model,
                "difference": self.difference, "sigma": self.sigma, "sigma_data": self.sigma_data,
                "sigma_refit": self.sigma_refit, "z": self.z,
                "relative": self.relative, "matched": self.matched}


def compare(names, t, q_data, q_model, u, blocks=BLOCKS, model_variants=None):
    """:class:`AggregateMatch` for each aggregate in ``names`` (data ``q_data``, model ``q_model``).

    ``model_variants`` (optional): ``(gradients, cov)`` with ``gradients`` a
    list of ``(q_perturbed, step)`` model predictions, each with one refit
    parameter moved by ``step``, and ``cov`` the refit parameters' covariance;
    the refit's uncertainty of the model's aggregate is then propagated
    linearly, ``sigma_refit^2 = g^T cov g``.
    """
    out = []
    for name in names:
        diff, sigma = paired_difference(name, t, q_data, q_model, u, blocks)
        model = aggregate(name, t, q_model, u, blocks)
        sigma_refit = 0.0
        if model_variants is not None:
            variants, cov = model_variants
            base = _comparable(name, model)
            g = np.array([(_comparable(name, aggregate(name, t, qp, u, blocks)) - base) / step
                          for qp, step in variants])
            sigma_refit = math.sqrt(max(float(g @ cov @ g), 0.0))
        out.append(AggregateMatch(name, UNITS[name], aggregate(name, t, q_data, u, blocks), model, diff,
                                  sigma, sigma_refit))
    return out


def _comparable(name, value):
    """An aggregate in the units of :func:`paired_difference` (decay time -> decay rate)."""
    return 1.0 / value if name == "decay_time" else value


def aggregates_for(effects):
    """Aggregates (in order, no repeats) that belong to the effects named in ``effects``."""
    out = []
    for e in effects:
        if e not in EFFECT_AGGREGATES:
            raise ConcealmentError(f"no aggregate defined for effect {e!r}")
        out += [a for a in EFFECT_AGGREGATES[e] if a not in out]
    return out


def open_loop_prediction(score, rec, values=None):
    """One open-loop run of ``score``'s model over ``rec`` (:func:`.shooting.open_loop`)."""
    from ipb_sim.diagnose.shooting import open_loop
    return open_loop(score, rec, values)


def refit_variants(score, rec, inflation=1.0):
    """Open-loop predictions with each refit parameter moved by its standard error, and the covariance.

    ``inflation`` multiplies the Jacobian covariance (1 in :func:`concealment`).
    Returns ``None`` when the score carries no covariance.
    """
    if score.cov is None or not len(score.cov_names):
        return None
    cov = np.asarray(score.cov, dtype=float) * inflation
    variants = []
    for i, key in enumerate(score.cov_names):
        step = math.sqrt(max(cov[i, i], 0.0)) or score.model.free[key].scale * 1e-3
        values = dict(score.values)
        values[key] = values[key] + step
        variants.append((open_loop_prediction(score, rec, values), step))
    return variants, cov


def concealment(effects, rec, score, rms_over_noise):
    """Both concealment measures of a case with true ``effects`` (names).

    Parameters
    ----------
    effects : sequence of str
        The effects actually present (empty for a null case: then the
        aggregates of every effect family are compared, as a check that the
        comparison itself is unbiased).
    rec : Recording
        The part the nominal refit was fitted on.
    score : candidates.Score
        The nominal refit.
    rms_over_noise : dict
        Refit residual RMS over quantisation RMS per signal.

    Returns
    -------
    dict
        ``residual_ratio`` (worst signal), ``residual_concealed``,
        ``aggregates`` (list of dicts), ``aggregate_concealed`` (all matched),
        ``concealed_by`` (list of "residual", "aggregate").
    """
    names = aggregates_for(effects) if effects else list(UNITS)
    q_model = open_loop_prediction(score, rec)
    # The plain Jacobian covariance (residual variance, not inflated by the residual's
    # autocorrelation time as the reported standard errors are): an inflated sigma would
    # grow with the very misfit being tested and make concealment easier.
    variants = refit_variants(score, rec)
    matches, unmeasurable = [], []
    for n in names:
        try:
            matches += compare([n], rec.t, rec.q, q_model, rec.u, model_variants=variants)
        except ConcealmentError as exc:
            # E.g. input aggregates of a free swing: on a null case simply not compared; for
            # an effect case an aggregate that cannot be measured does not conceal it.
            if effects:
                unmeasurable.append({"aggregate": n, "unit": UNITS[n], "error": str(exc), "matched": False,
                                     "data": math.nan, "model": math.nan, "difference": math.nan,
                                     "sigma": math.nan, "sigma_data": math.nan, "sigma_refit": math.nan,
                                     "z": math.inf, "relative": math.nan})
    ratio = float(max(rms_over_noise.values()))
    by = []
    if ratio <= NOISE_FACTOR:
        by.append("residual")
    agg_ok = bool(matches) and not unmeasurable and all(m.matched for m in matches)
    if not effects:
        agg_ok = False  # a null case has no effect to conceal; its matches only check the comparison
    if agg_ok:
        by.append("aggregate")
    fit = None
    if effects and not by and not unmeasurable:
        fit = aggregate_fit(names, rec, score, {m.name: m.sigma_data for m in matches})
        if fit["concealed"]:
            by.append("aggregate_fit")
    return {"residual_ratio": ratio, "residual_concealed": ratio <= NOISE_FACTOR,
            "aggregates": [m.to_dict() for m in matches] + unmeasurable, "aggregate_concealed": agg_ok,
            "aggregate_fit": fit, "concealed_by": by}


def signed_z(d, se):
    """``d / se``; with no scatter (``se`` 0) 0 when ``d`` is 0, else 1e6 standard errors of ``d``'s sign."""
    return d / se if se > 0 else (0.0 if d == 0 else math.copysign(1e6, d))


def aggregate_fit(names, rec, score, se, tolerance=None, max_runs=AGGREGATE_FIT_MAX_RUNS):
    """Tune the nominal values inside their tolerance until the aggregates ``names`` match the data.

    :func:`tolerance_search` over the factors (of the rig file's values;
    ranges ``tolerance``, default :data:`TOLERANCE`) of the free nominal
    parameters the model has, starting from the refit's values, on the z of
    the paired differences, each over ``se[name]``, the standard error of the
    refit's paired blocks (:class:`AggregateMatch` ``sigma_data``; held fixed:
    were it re-measured for every tuned model, the search could "match" by
    making the model scatter more; no refit covariance: the tuned model is
    one model, not an estimate).

    Returns
    -------
    dict
        ``{"factors": {key: factor of the rig value}, "z": {aggregate: z}, "runs": int,
        "concealed": bool}`` of the best model found.
    """
    from ipb_sim.diagnose.model import FitModel
    tolerance = dict(TOLERANCE if tolerance is None else tolerance)
    fresh = FitModel(score.model.rig)
    fresh.add_nominal_params()
    rig_values = fresh.nominal_values()
    keys = [k for k in sorted(tolerance) if k in score.values and rig_values.get(k)]
    def z_of(factors):
        values = dict(score.values)
        values.update({k: rig_values[k] * f for k, f in factors.items()})
        q_model = open_loop_prediction(score, rec, values)
        try:
            d = {n: paired_difference(n, rec.t, rec.q, q_model, rec.u)[0] for n in names}
        except ConcealmentError:
            return None
        return {n: signed_z(d[n], se[n]) for n in names}

    x0 = {k: score.values[k] / rig_values[k] for k in keys}
    return tolerance_search(z_of, {k: tolerance[k] for k in keys}, x0, max_runs)


def tolerance_search(z_of, tolerance, start=None, max_runs=AGGREGATE_FIT_MAX_RUNS, progress=None):
    """Factors inside ``tolerance`` that bring every z of ``z_of(factors)`` within ``Z_TOLERANCE``.

    Works on the logarithms of the factors, from ``start`` (default: all 1;
    clipped into range).  First bounded least squares on the signed z
    (``scipy.optimize.least_squares``, trust region reflective, forward
    differences of 2 %: quick where the z are smooth in the factors), with a
    third of the budget; then Nelder-Mead on the sum of squared z from the
    best point so far (robust where a closed loop makes them jagged), its
    first simplex halfway to each factor's farther bound, restarted with
    half the steps when it stalls.  It stops at the first model that matches
    or after ``max_runs`` evaluations of ``z_of``.  ``z_of`` returns
    ``{name: signed z}``, or ``None`` when the model cannot be compared
    (counted as far off).

    Returns
    -------
    dict
        ``{"factors": {key: factor}, "z": {name: |z|}, "runs": int, "concealed": bool}`` of the
        best model found.
    """
    from scipy.optimize import least_squares, minimize

    keys = sorted(tolerance)
    lo = np.log([tolerance[k][0] for k in keys])
    hi = np.log([tolerance[k][1] for k in keys])
    # Strictly inside: least_squares needs lo < x0 < hi.
    x0 = np.clip(np.log([(start or {}).get(k, 1.0) for k in keys]), lo + 1e-9, hi - 1e-9)
    best = {"cost": math.inf, "runs": 0, "names": None, "x": x0}

    class _Done(Exception):
        pass

    def residual(v, budget):
        v = np.clip(v, lo, hi)
        factors = {k: float(f) for k, f in zip(keys, np.exp(v))}
        z = z_of(factors)
        best["runs"] += 1
        if z is not None and best["names"] is None:
            best["names"] = sorted(z)
        if z is None:
            r = np.full(len(best["names"] or [0]), 1e6)
        else:
            r = np.array([z[n] for n in best["names"]], dtype=float)
            if float(r @ r) < best["cost"]:
                best.update(cost=float(r @ r), z={n: abs(z[n]) for n in z}, factors=factors, x=v)
                if progress:
                    progress(f"run {best['runs']}: max z {max(abs(r)):.2f}")
            if max(abs(r)) <= Z_TOLERANCE:
                raise _Done
        if best["runs"] >= max_runs:
            raise _Done
        if best["runs"] >= budget:
            raise StopIteration
        return r

    try:
        try:
            least_squares(residual, x0, bounds=(lo, hi), method="trf", diff_step=0.02,
                          max_nfev=max_runs, kwargs={"budget": max(len(keys) + 2, max_runs // 3)})
        except (StopIteration, ValueError):  # budget spent, or a first model that failed fixed
            pass                             # the residual's length wrongly: Nelder-Mead goes on
        step = 0.5
        while True:
            x = best["x"]
            far = np.where(hi - x >= x - lo, hi, lo)
            simplex = np.vstack([x] + [x + np.eye(len(keys))[i] * step * (far[i] - x[i])
                                       for i in range(len(keys))])
            minimize(lambda v: float(np.sum(residual(v, max_runs + 1) ** 2)), x, method="Nelder-Mead",
                     options={"initial_simplex": simplex, "maxfev": max_runs, "xatol": 1e-3, "fatol": 1e-3})
            step *= 0.5
    except _Done:
        pass
    return {"factors": best.get("factors", {}), "z": best.get("z") or {}, "runs": best["runs"],
            "concealed": bool(best.get("z")) and max(best["z"].values()) <= Z_TOLERANCE}
