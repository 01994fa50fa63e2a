"""Where the nominal model fails: time windows and state regions of the residual.

Windows: the residual's RMS over a sliding window (0.5 s) is compared with
the recording-wide RMS; windows above ``1.5x`` of it (and above twice the
noise) are merged into intervals and the largest are reported with their
signal and RMS.  Regions: the residual's mean square under named state or
input conditions (pendulum velocity reversals, cart reversals, right after
voltage steps, small voltages, high pendulum speed), as a ratio to the
recording-wide mean square: a ratio well above 1 says the model fails
*there*.
"""
import numpy as np

SIGNALS = ("x", "theta")
UNITS = {"x": "m", "theta": "rad"}


def _rolling_rms(r, width):
    c = np.concatenate([[0.0], np.cumsum(r * r)])
    n = r.size
    half = width // 2
    lo = np.clip(np.arange(n) - half, 0, n)
    hi = np.clip(np.arange(n) + half + 1, 0, n)
    return np.sqrt((c[hi] - c[lo]) / (hi - lo))


def windows(t, residual, signals, noise_rms, width_s=0.5, factor=1.5, top=6):
    """Intervals where a signal's residual is concentrated.

    Returns a list of ``{"start": s, "end": s, "signal": name, "rms": value}``
    (SI units of the signal), largest RMS first.
    """
    dt = (t[-1] - t[0]) / (t.size - 1)
    width = max(3, int(round(width_s / dt)))
    out = []
    for s in signals:
        r = residual[:, s]
        total = float(np.sqrt(np.mean(r * r)))
        roll = _rolling_rms(r, width)
        hot = roll > max(factor * total, 2.0 * noise_rms[s])
        if not np.any(hot):
            continue
        edges = np.diff(np.concatenate([[0], hot.astype(int), [0]]))
        starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
        for a, b in zip(starts, ends):
            seg = r[a:b]
            out.append({"start": float(t[a]), "end": float(t[b - 1]), "signal": SIGNALS[s],
                        "rms": float(np.sqrt(np.mean(seg * seg)))})
    out.sort(key=lambda w: -w["rms"] / noise_rms[SIGNALS.index(w["signal"])])
    return out[:top]


def conditions(t, q, u, mode):
    """Boolean masks ``{name: (n,) bool}`` of the named regions (module docstring)."""
    dt = (t[-1] - t[0]) / (t.size - 1)
    n = t.size
    near = max(1, int(round(0.05 / dt)))

    def around(idx, before, after):
        m = np.zeros(n, bool)
        for i in idx:
            m[max(0, i - before):min(n, i + after)] = True
        return m

    def rate(j):
        k = max(3, int(round(0.02 / dt)))
        kernel = np.ones(k) / k
        return np.gradient(np.convolve(q[:, j], kernel, mode="same"), dt)

    out = {}
    if mode != 2:
        thd = rate(1)
        rev = np.nonzero(np.diff(np.sign(thd)) != 0)[0]
        if rev.size:
            out["at pendulum velocity reversals"] = around(rev, near, near)
        out["at high pendulum speed"] = np.abs(thd) > np.quantile(np.abs(thd), 0.8)
    if mode != 1:
        xd = rate(0)
        moving = np.abs(xd) > 0.05 * (np.max(np.abs(xd)) + 1e-12)
        sgn = np.sign(xd) * moving
        idx = np.nonzero(sgn)[0]
        if idx.size > 1:
            flips = idx[1:][np.diff(sgn[idx]) != 0]
            if flips.size:
                out["when the cart reverses"] = around(flips, near, near)
        if np.any(u):
            du = np.abs(np.diff(u))
            steps = np.nonzero(du > 0.2 * (np.max(np.abs(u)) + 1e-12))[0]
            if 0 < steps.size < n // 20:
                out["right after each voltage step"] = around(steps, 0, int(round(0.3 / dt)))
            small = np.abs(u) < 0.1 * np.max(np.abs(u))
            if 0.02 < small.mean() < 0.9:
                out["at small voltages"] = small
    return {k: v for k, v in out.items() if 0.01 < v.mean() < 0.95}


def regions(t, q, u, residual, signals, mode, min_ratio=1.5):
    """Regions whose residual mean square exceeds the overall by ``min_ratio``.

    Returns ``[{"region": words, "signal": name, "ratio": x, "rms": value,
    "fraction_of_time": f}]``, largest ratio first.
    """
    out = []
    for name, mask in conditions(t, q, u, mode).items():
        for s in signals:
            r = residual[:, s]
            total = float(np.mean(r * r))
            if total <= 0:
                continue
            inside = float(np.mean(r[mask] ** 2))
            ratio = inside / total
            if ratio >= min_ratio:
                out.append({"region": name, "signal": SIGNALS[s], "ratio": ratio,
                            "rms": float(np.sqrt(inside)), "fraction_of_time": float(mask.mean())})
    out.sort(key=lambda r: -r["ratio"])
    return out


def describe(window_list, region_list, t0=0.0):
    """Terminal lines for the findings of :func:`windows` and :func:`regions`.

    Window times are shown in seconds from ``t0`` (the recording's start, as in the HTML report).
    """
    lines = []
    for w in window_list:
        lines.append(f"  {w['start'] - t0:7.2f} .. {w['end'] - t0:7.2f} s  {w['signal']:5s} residual RMS "
                     f"{_fmt(w['rms'], w['signal'])}")
    for r in region_list:
        lines.append(f"  {r['region']}: {r['signal']} residual RMS {_fmt(r['rms'], r['signal'])}, "
                     f"{r['ratio']:.1f}x its average ({100 * r['fraction_of_time']:.0f} % of the time)")
    return lines


def _fmt(value, signal):
    from .numbers import rms_text
    return rms_text({signal: value}).split(" ", 1)[1]
