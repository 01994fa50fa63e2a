"""PNG plots and a self-contained HTML report of :func:`ipb_vision.compare.compare`.

matplotlib with the Agg backend (no display).  The HTML embeds the PNGs as
base64 ``data:`` URIs, so the one file can be mailed or archived.  Times are
seconds from the start of the overlap shown (the absolute start once, in the
header); an absent statistic is an em dash (:mod:`ipb_msgs.report_format`).
"""
import base64
import html
import io
import json
from pathlib import Path

import numpy as np

from ipb_msgs.report_format import fmt_start, fmt_value

from .compare import ANGLE, CART, REGIONS
from .strict_json import jsonable

PLOTS = ("overlay", "error_time", "histogram", "latency_curve", "xcorr", "regions")


def _figure():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _png(fig):
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")
    return buf.getvalue()


def make_plots(summary, series):
    """``{name: PNG bytes}`` for every plot in :data:`PLOTS`."""
    plt = _figure()
    t0 = min(series["t_e"][0], series["t_v"][0])
    te, tv = series["t_e"] - t0, series["t_v"] - t0
    lag, ok, err = series["lag"], series["ok"], series["err"]
    out = {}

    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for ax, k, scale, unit in ((axes[0], ANGLE, np.degrees, "theta [deg]"), (axes[1], CART, lambda v: v, "x [m]")):
        ax.plot(te, scale(series["pos_e"][:, k]), lw=1, label="encoder")
        ax.plot(tv, scale(series["pos_v"][:, k]), ".", ms=2, label="vision (as stamped)")
        ax.plot(tv - lag, scale(series["pos_v"][:, k]), ".", ms=2, label=f"vision shifted by -{lag * 1e3:.1f} ms")
        ax.set_ylabel(unit)
        ax.legend(loc="upper right", fontsize=8)
    axes[1].set_xlabel("time [s] from the start")
    axes[0].set_title("Encoder and vision (thesis fig. G.1)")
    out["overlay"] = _png(fig)
    plt.close(fig)

    fig, axes = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
    axes[0].plot(tv[ok], np.degrees(err[ok, ANGLE]), ".", ms=2)
    axes[0].set_ylabel("angle error [deg]")
    axes[1].plot(tv[ok], 1e3 * err[ok, CART], ".", ms=2)
    axes[1].set_ylabel("cart error [mm]")
    axes[1].set_xlabel("time [s] from the start")
    axes[0].set_title(f"Lag-compensated error vs time (lag {lag * 1e3:.1f} ms)")
    out["error_time"] = _png(fig)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    axes[0].hist(np.degrees(err[ok, ANGLE]), bins=60)
    axes[0].set_xlabel("angle error [deg]")
    axes[1].hist(1e3 * err[ok, CART], bins=60)
    axes[1].set_xlabel("cart error [mm]")
    axes[0].set_ylabel("frames")
    fig.suptitle("Histogram of lag-compensated errors (thesis fig. G.13)")
    out["histogram"] = _png(fig)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(1e3 * series["curve_lags"], np.degrees(series["curve"][:, ANGLE]))
    ax.axvline(1e3 * lag, ls="--", c="k", label=f"cross-correlation lag {lag * 1e3:.1f} ms")
    ax.set_xlabel("assumed latency [ms]")
    ax.set_ylabel("RMS angle error [deg]")
    ax.set_title("Error vs assumed latency (thesis fig. 6.10)")
    ax.legend()
    out["latency_curve"] = _png(fig)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(1e3 * series["lags"], series["corr_theta"], label="angle")
    if np.any(np.isfinite(series["corr_x"])):
        ax.plot(1e3 * series["lags"], series["corr_x"], label="cart")
    ax.axvline(1e3 * lag, ls="--", c="k")
    ax.set_xlabel("lag of vision behind encoder [ms]")
    ax.set_ylabel("correlation")
    ax.set_title("Cross-correlation")
    ax.legend()
    out["xcorr"] = _png(fig)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, key, unit in ((axes[0], "angle_error_deg", "deg"), (axes[1], "cart_error_mm", "mm")):
        stats = [summary["regions"][r][key] for r in REGIONS]
        pos = np.arange(len(REGIONS))
        ax.bar(pos - 0.2, [s["mean_abs"] for s in stats], 0.4, label="mean |error|")
        ax.bar(pos + 0.2, [s["p95"] for s in stats], 0.4, label="p95 |error|")
        ax.set_xticks(pos, [f"{r}\n(n={s['n']})" for r, s in zip(REGIONS, stats)])
        ax.set_ylabel(unit)
        ax.legend(fontsize=8)
    fig.suptitle("Lag-compensated error by cart region (thesis app. G)")
    out["regions"] = _png(fig)
    plt.close(fig)
    return out


def _table(summary):
    rows = []
    for quantity, unit in (("angle_error_deg", "deg"), ("cart_error_mm", "mm")):
        for case in ("compensated", "uncompensated"):
            s = summary[quantity][case]
            rows.append(f"<tr><td>{quantity.split('_')[0]} ({case})</td><td>{s['n']}</td>"
                        + "".join(f"<td>{fmt_value(s[k], '.3f')}</td>"
                                  for k in ("mean", "mean_abs", "rms", "p95", "max"))
                        + f"<td>{unit}</td></tr>")
    return ("<table><tr><th>error</th><th>n</th><th>mean</th><th>mean |e|</th><th>RMS</th><th>p95 |e|</th>"
            "<th>max |e|</th><th>unit</th></tr>" + "".join(rows) + "</table>")


def write_report(summary, series, directory, source=""):
    """Write the PNGs, ``summary.json`` and ``index.html`` into ``directory``; returns the HTML path."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    plots = make_plots(summary, series)
    for name, png in plots.items():
        (out / f"{name}.png").write_bytes(png)
    (out / "summary.json").write_text(json.dumps(jsonable(summary), indent=2))
    lag = summary["lag_s"]
    t0 = float(min(series["t_e"][0], series["t_v"][0]))
    ms = {k: fmt_value(None if lag[k] is None else lag[k] * 1e3, ".2f", "ms")
          for k in ("used", "cart_xcorr", "angle_min_rms_curve")}
    figures = "".join(f'<h2>{html.escape(name.replace("_", " "))}</h2>'
                      f'<img alt="{name}" src="data:image/png;base64,{base64.b64encode(png).decode()}">'
                      for name, png in plots.items())
    page = f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>ipb compare {html.escape(source)}</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:auto}} td,th{{padding:2px 8px;text-align:right}}
img{{max-width:100%}}</style></head><body>
<h1>Vision vs encoder: {html.escape(source)}</h1>
<p>Recording starts at stamp {fmt_start(t0)}; the plots' times are seconds from that start.</p>
<p>Lag of vision behind the encoders (cross-correlation of the angle, sub-sample refined):
<b>{ms['used']}</b>; from the cart: {ms['cart_xcorr']}; minimum of the
error-vs-latency curve: {ms['angle_min_rms_curve']}.
Vision rate {fmt_value(summary['counts']['vision_rate_hz'], '.1f', 'Hz')}, {summary['counts']['vision_samples']} estimates,
{summary['counts']['vision_gaps']} gaps, {summary['counts']['span_s']:.1f} s overlap.</p>
{_table(summary)}
{figures}
</body></html>
"""
    page_path = out / "index.html"
    page_path.write_text(page)
    return page_path
