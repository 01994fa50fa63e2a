"""Vision vs encoder: lag, lag-compensated error statistics, error vs assumed latency, by region.

The analysis of the thesis's chapter 6 and appendix G, from two stamped
series: the encoders ``(t_e, [x, theta])`` and the vision estimate
``(t_v, [x, theta])``.  Vision that lags by ``tau`` satisfies
``vision(t) ~ encoder(t - tau)``.

* Lag: normalised cross-correlation of the vision samples with the encoder
  series shifted by each candidate lag (a grid of the encoder period), at the
  frame times, so gaps from lost markers need no special care; the peak is
  refined to a fraction of a grid step by a parabola through three samples.
* Errors: ``vision(t_v) - encoder(t_v - tau)`` at each frame (angle wrapped
  to (-pi, pi]), with the estimated lag (compensated) and with none.
* Error vs assumed latency: RMS error as a function of the ``tau`` assumed.
* Regions: the compensated errors split by cart position, left / centre /
  right of the camera.
"""
import math

import numpy as np
from ipb_msgs.errors import IpbError

CART, ANGLE = 0, 1
REGIONS = ("left", "centre", "right")
#: Smallest encoder range [rad], [m] over which a lag is estimated (below, it would fit noise).
MIN_ANGLE_RANGE = 0.02
MIN_CART_RANGE = 0.01


class CompareError(IpbError, ValueError):
    """The two series cannot be compared (too short, no overlap, not finite)."""


def _check(t, pos, what):
    t = np.asarray(t, dtype=float)
    pos = np.asarray(pos, dtype=float).reshape(len(t), -1)
    if len(t) < 3:
        raise CompareError(f"{what}: need at least 3 samples, got {len(t)}")
    keep = np.isfinite(t) & np.all(np.isfinite(pos[:, :2]), axis=1)
    if keep.sum() < 3:
        raise CompareError(f"{what}: only {int(keep.sum())} of {len(t)} samples are finite (NaN/inf)")
    t, pos = t[keep], pos[keep, :2]
    order = np.argsort(t, kind="stable")
    t, pos = t[order], pos[order]
    uniq = np.concatenate([[True], np.diff(t) > 0])
    return t[uniq], pos[uniq]


def error_stats(err):
    """``{n, mean, mean_abs, rms, p95, max}`` of an error array (NaN-free); units as given."""
    err = np.asarray(err, dtype=float)
    if err.size == 0:
        return {"n": 0, "mean": math.nan, "mean_abs": math.nan, "rms": math.nan, "p95": math.nan,
                "max": math.nan}
    a = np.abs(err)
    return {"n": int(err.size), "mean": float(err.mean()), "mean_abs": float(a.mean()),
            "rms": float(np.sqrt(np.mean(err ** 2))), "p95": float(np.percentile(a, 95)), "max": float(a.max())}


def errors_at_lag(t_e, pos_e, t_v, pos_v, lag):
    """Per-frame errors ``(n, 2)`` [m, rad] of vision against the encoder delayed by ``lag`` [s].

    Frames whose delayed time falls outside the encoder record are NaN.
    """
    shifted = t_v - lag
    out = np.full((len(t_v), 2), np.nan)
    inside = (shifted >= t_e[0]) & (shifted <= t_e[-1])
    for k in (CART, ANGLE):
        out[inside, k] = pos_v[inside, k] - np.interp(shifted[inside], t_e, pos_e[:, k])
    out[:, ANGLE] = np.remainder(out[:, ANGLE] + np.pi, 2.0 * np.pi) - np.pi
    return out


def cross_correlation_lag(t_e, sig_e, t_v, sig_v, max_lag=1.0, grid_dt=None, circular=False, min_range=0.0):
    """Lag [s] of ``sig_v`` behind ``sig_e`` by normalised cross-correlation, parabola-refined.

    For each candidate lag ``tau`` on a grid of step ``grid_dt`` (default: the
    encoder period, clipped to 0.5-5 ms) the Pearson correlation of the vision
    samples ``sig_v(t_i)`` with the encoder at ``t_i - tau`` (linearly
    interpolated; the encoder is the dense series) is computed over the frames
    for which ``t_i - tau`` lies inside the encoder record.  Working at the
    frame times needs no resampling of the sparse, gappy vision series, and a
    per-lag normalisation does not favour the lags with the longest overlap.
    The peak is refined by a parabola through it and its two neighbours.

    ``circular`` (angles): the similarity is the mean of ``cos(v_i - e(t_i - tau))``
    instead, blind to whole turns between the two series (vision restarts its
    turn count after a long gap; the encoders count on).

    A signal whose encoder range over the overlap is below ``min_range`` (e.g. a
    cart that stood still) raises :class:`CompareError`: its lag is noise.

    Returns ``(lag, lags, correlation)``.
    """
    if grid_dt is None:
        grid_dt = float(np.clip(np.median(np.diff(t_e)), 5e-4, 5e-3))
    t0, t1 = max(t_e[0], t_v[0]), min(t_e[-1], t_v[-1])
    if t1 - t0 < 1.0:
        raise CompareError(f"series overlap {max(t1 - t0, 0.0):.3f} s only; need at least 1 s")
    during = (t_e >= t0) & (t_e <= t1)
    if np.ptp(sig_e[during]) <= min_range:
        raise CompareError("signal does not move: no lag can be estimated")
    k_max = int(round(max_lag / grid_dt))
    lags = np.arange(-k_max, k_max + 1) * grid_dt
    corr = np.full(len(lags), np.nan)
    chunk = max(1, 2_000_000 // max(len(t_v), 1))  # bound the (lags x frames) work arrays
    for j0 in range(0, len(lags), chunk):
        tau = lags[j0:j0 + chunk, None]
        shifted = t_v[None, :] - tau
        inside = (shifted >= t_e[0]) & (shifted <= t_e[-1])
        e = np.interp(shifted, t_e, sig_e)
        v = np.broadcast_to(sig_v, e.shape)
        n = inside.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            if circular:
                corr[j0:j0 + chunk] = np.where(n >= 3, np.where(inside, np.cos(v - e), 0.0).sum(axis=1) / n,
                                               np.nan)
                continue
            mv = np.where(inside, v, 0.0).sum(axis=1) / n
            me = np.where(inside, e, 0.0).sum(axis=1) / n
            dv = np.where(inside, v - mv[:, None], 0.0)
            de = np.where(inside, e - me[:, None], 0.0)
            r = (dv * de).sum(axis=1) / np.sqrt((dv * dv).sum(axis=1) * (de * de).sum(axis=1))
        corr[j0:j0 + chunk] = np.where(n >= 3, r, np.nan)
    if not np.any(np.isfinite(corr)) or np.nanmax(corr) - np.nanmin(corr) < 1e-9:
        raise CompareError("signal does not move: no lag can be estimated")
    i = int(np.nanargmax(corr))
    delta = 0.0
    if 0 < i < len(corr) - 1 and np.isfinite(corr[i - 1]) and np.isfinite(corr[i + 1]):
        den = corr[i - 1] - 2.0 * corr[i] + corr[i + 1]
        if den < 0:
            delta = 0.5 * (corr[i - 1] - corr[i + 1]) / den
    return float(lags[i] + delta * grid_dt), lags, corr


def latency_curve(t_e, pos_e, t_v, pos_v, lags):
    """RMS angle [rad] and cart [m] error for each assumed latency in ``lags`` [s]."""
    rms = np.empty((len(lags), 2))
    for j, lag in enumerate(lags):
        err = errors_at_lag(t_e, pos_e, t_v, pos_v, lag)
        rms[j] = np.sqrt(np.nanmean(err ** 2, axis=0))
    return rms


def region_of(x, half_width):
    """Index into :data:`REGIONS` of cart positions ``x`` [m] (centre = within ``half_width``)."""
    return np.where(x < -half_width, 0, np.where(x > half_width, 2, 1))


def compare(t_e, pos_e, t_v, pos_v, max_lag=1.0, region_half_width=0.2, curve_points=121):
    """The whole comparison as a JSON-ready dict plus the arrays the plots need.

    Parameters
    ----------
    t_e, pos_e : array_like
        Encoder stamps [s] and positions ``(n, 2)`` [x m, theta rad].
    t_v, pos_v : array_like
        Vision stamps [s] (capture time) and positions ``(m, 2)``.
    max_lag : float
        Largest lag searched [s].
    region_half_width : float
        Half width of the centre region [m].
    curve_points : int
        Samples of the error-vs-latency curve, which spans ``[-T/4, T]`` with
        ``T = max(2 |lag|, 0.1 s)``.

    Returns
    -------
    summary : dict
        Lags [s], error statistics (angle in degrees, cart in millimetres), regions, counts.
    series : dict
        Arrays for plotting (see :mod:`ipb_vision.report`).
    """
    t_e, pos_e = _check(t_e, pos_e, "encoder")
    t_v, pos_v = _check(t_v, pos_v, "vision")
    if t_v[-1] <= t_e[0] or t_v[0] >= t_e[-1]:
        raise CompareError("encoder and vision stamps do not overlap in time")
    lag_theta, lags, corr_theta = cross_correlation_lag(t_e, pos_e[:, ANGLE], t_v, pos_v[:, ANGLE], max_lag,
                                                        circular=True, min_range=MIN_ANGLE_RANGE)
    try:
        lag_x, _, corr_x = cross_correlation_lag(t_e, pos_e[:, CART], t_v, pos_v[:, CART], max_lag,
                                                 min_range=MIN_CART_RANGE)
    except CompareError:
        lag_x, corr_x = math.nan, np.full_like(corr_theta, np.nan)
    lag = lag_theta
    err = errors_at_lag(t_e, pos_e, t_v, pos_v, lag)
    raw = errors_at_lag(t_e, pos_e, t_v, pos_v, 0.0)
    ok = np.all(np.isfinite(err), axis=1)
    top = max(2.0 * abs(lag), 0.1)
    curve_lags = np.linspace(min(0.0, -top / 4), top, curve_points)
    curve = latency_curve(t_e, pos_e, t_v, pos_v, curve_lags)
    best = int(np.argmin(curve[:, ANGLE]))
    region = region_of(pos_v[:, CART], region_half_width)
    frame_dt = float(np.median(np.diff(t_v)))
    summary = {
        "lag_s": {"angle_xcorr": lag_theta, "cart_xcorr": lag_x, "used": lag,
                  "angle_min_rms_curve": float(curve_lags[best])},
        "angle_error_deg": {"compensated": error_stats(np.degrees(err[ok, ANGLE])),
                            "uncompensated": error_stats(np.degrees(raw[np.isfinite(raw[:, ANGLE]), ANGLE]))},
        "cart_error_mm": {"compensated": error_stats(1e3 * err[ok, CART]),
                          "uncompensated": error_stats(1e3 * raw[np.isfinite(raw[:, CART]), CART])},
        "regions": {name: {"x_range_m": rng,
                           "angle_error_deg": error_stats(np.degrees(err[ok & (region == k), ANGLE])),
                           "cart_error_mm": error_stats(1e3 * err[ok & (region == k), CART])}
                    for k, (name, rng) in enumerate(zip(REGIONS, (
                        [None, -region_half_width], [-region_half_width, region_half_width],
                        [region_half_width, None])))},
        "counts": {"encoder_samples": int(len(t_e)), "vision_samples": int(len(t_v)),
                   "vision_rate_hz": 1.0 / frame_dt if frame_dt > 0 else math.nan,
                   "vision_gaps": int(np.sum(np.diff(t_v) > 1.5 * frame_dt)),
                   "span_s": float(min(t_e[-1], t_v[-1]) - max(t_e[0], t_v[0]))},
    }
    series = {"t_e": t_e, "pos_e": pos_e, "t_v": t_v, "pos_v": pos_v, "err": err, "ok": ok, "region": region,
              "lags": lags, "corr_theta": corr_theta, "corr_x": corr_x, "curve_lags": curve_lags,
              "curve": curve, "lag": lag}
    return summary, series
