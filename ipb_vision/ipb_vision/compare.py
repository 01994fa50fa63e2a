"""Vision vs encoder: lag, lag-compensated error statistics, error vs assumed latency, by region.

The analysis of the thesis's chapter 6 and appendix G, from two stamped
series: the encoders ``(t_e, [x, theta])`` and the vision estimate
``(t_v, [x, theta])``.  Vision that lags by ``tau`` satisfies
``vision(t) ~ encoder(t - tau)``.

* Lag: both series are resampled on a uniform grid (the encoder period) over
  their common span, vision only where a frame is near (gaps from lost
  markers are left out), and cross-correlated; the peak is refined to a
  fraction of a grid step by a parabola through its three samples.
* Errors: ``vision(t_v) - encoder(t_v - tau)`` at each frame (angle wrapped
  to (-pi, pi]), with the estimated lag (compensated) and with none.
* Error vs assumed latency: RMS error as a function of the ``tau`` assumed.
* Regions: the compensated errors split by cart position, left / centre /
  right of the camera.
"""
import math

import numpy as np

CART, ANGLE = 0, 1
REGIONS = ("left", "centre", "right")


class CompareError(ValueError):
    """The two series cannot be compared (too short, no overlap, not finite)."""


def _check(t, pos, what):
    t = np.asarray(t, dtype=float)
    pos = np.asarray(pos, dtype=float).reshape(len(t), -1)
    if len(t) < 3:
        raise CompareError(f"{what}: need at least 3 samples, got {len(t)}")
    keep = np.isfinite(t) & np.all(np.isfinite(pos[:, :2]), axis=1)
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


def cross_correlation_lag(t_e, sig_e, t_v, sig_v, max_lag=1.0, grid_dt=None):
    """Lag [s] of ``sig_v`` behind ``sig_e`` by cross-correlation with parabolic refinement.

    Returns ``(lag, lags, correlation)``: the estimate and the normalised
    correlation curve over ``lags`` in ``[-max_lag, max_lag]``.
    """
    if grid_dt is None:
        grid_dt = float(np.clip(np.median(np.diff(t_e)), 2e-4, 5e-3))
    t0, t1 = max(t_e[0], t_v[0]), min(t_e[-1], t_v[-1])
    if t1 - t0 < 1.0:
        raise CompareError(f"series overlap {max(t1 - t0, 0.0):.3f} s only; need at least 1 s")
    grid = np.arange(t0, t1, grid_dt)
    e = np.interp(grid, t_e, sig_e)
    v = np.interp(grid, t_v, sig_v)
    frame_dt = np.median(np.diff(t_v))
    idx = np.clip(np.searchsorted(t_v, grid), 1, len(t_v) - 1)
    gap = t_v[idx] - t_v[idx - 1]
    valid = gap <= 2.5 * frame_dt  # interpolation across lost frames is not data
    mv = valid.astype(float)
    v = np.where(valid, v, 0.0)
    me = np.ones_like(e)
    n = len(grid)
    k_max = min(int(round(max_lag / grid_dt)), n // 2)
    size = 1 << int(np.ceil(np.log2(2 * n)))
    lags_idx = np.arange(-k_max, k_max + 1)
    fft = {name: np.fft.rfft(arr, size) for name, arr in
           (("v", v), ("vv", v * v), ("mv", mv), ("e", e), ("ee", e * e), ("me", me))}

    def xcorr(a, b):
        """sum_i a[i] b[i - k] for k in lags_idx (positive k: a is late)."""
        return np.fft.irfft(fft[a] * np.conj(fft[b]), size)[lags_idx % size]

    # Pearson correlation over the overlap at each lag (an unnormalised sum would favour
    # small lags, whose overlap is longest, and bias the peak towards zero).
    count = xcorr("mv", "me")
    sum_v, sum_e = xcorr("v", "me"), xcorr("mv", "e")
    cov = xcorr("v", "e") - sum_v * sum_e / count
    var_v = xcorr("vv", "me") - sum_v ** 2 / count
    var_e = xcorr("mv", "ee") - sum_e ** 2 / count
    if not (np.all(var_v > 0) and np.all(var_e > 0)):
        raise CompareError("signal does not move: no lag can be estimated")
    corr = cov / np.sqrt(var_v * var_e)
    i = int(np.argmax(corr))
    delta = 0.0
    if 0 < i < len(corr) - 1:
        den = corr[i - 1] - 2.0 * corr[i] + corr[i + 1]
        if den < 0:
            delta = 0.5 * (corr[i - 1] - corr[i + 1]) / den
    return float((lags_idx[i] + delta) * grid_dt), lags_idx * grid_dt, corr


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
    lag_theta, lags, corr_theta = cross_correlation_lag(t_e, pos_e[:, ANGLE], t_v, pos_v[:, ANGLE], max_lag)
    try:
        lag_x, _, corr_x = cross_correlation_lag(t_e, pos_e[:, CART], t_v, pos_v[:, CART], max_lag)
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
