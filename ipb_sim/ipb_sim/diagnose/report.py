"""HTML report of a diagnosis, with its plots embedded as PNG (and also saved as files).

Plots: one open-loop simulation of the nominal and the improved model from
the first state against the measurement (how ``ipb simulate`` drifts), the
multiple-shooting prediction (overlay, held-out part shaded), residuals before/after with the located windows, and the residual
autocorrelation before/after (a model that explains the data leaves white
residuals).  For a closed-loop recording with its law recorded, the
recording's law run against the rig file, the nominal refit and the improved
model (:mod:`ipb_sim.diagnose.closed_loop`).

Times are shown as seconds from the recording's start; the start itself
(a stamp, often epoch seconds) appears once, in the header.  An absent value
is shown as an em dash.
"""
import base64
import html
from pathlib import Path

import numpy as np

from ipb_msgs.report_format import ABSENT, fmt_start, fmt_value

from .candidates import autocorrelation
from .plotting import png as _png, pyplot as _plt
from .discover import report_section as discover_report
from .numbers import NOT_FINITE_HELDOUT, finite, json_text, num, rms_text
from .shooting import open_loop

SIGNALS = ("x", "theta")
LABELS = {"x": "cart x [mm]", "theta": "pendulum theta [mrad]"}


def figures(diag):
    """``{name: png bytes}`` of the report's plots."""
    plt = _plt()
    rec, cut, sig = diag.rec, diag.cut, diag.signals
    t = rec.t - rec.t[0]
    pred_nom = rec.q - diag.nominal.holdout_residual
    pred_imp = rec.q - diag.improved.holdout_residual
    out = {}
    fig, axes = plt.subplots(len(sig), 1, figsize=(10, 3 * len(sig)), squeeze=False)
    rig_values = {**diag.nominal.values, **diag.nominal.model.nominal_values()}
    rig_values = {k: v for k, v in rig_values.items() if k in diag.nominal.values}
    loop_rig = open_loop(diag.nominal, rec, values=rig_values)
    loop_nom = open_loop(diag.nominal, rec)
    loop_imp = open_loop(diag.improved, rec) if diag.improved.effects else None
    for ax, s in zip(axes[:, 0], sig):
        ax.plot(t, rec.q[:, s] * 1e3, "k", lw=1.2, label="measured")
        ax.plot(t, loop_rig[:, s] * 1e3, "tab:orange", lw=0.8, label="rig file values, one simulation")
        ax.plot(t, loop_nom[:, s] * 1e3, "tab:red", lw=0.8, label="nominal (refit), one simulation")
        if loop_imp is not None:
            ax.plot(t, loop_imp[:, s] * 1e3, "tab:blue", lw=0.8, ls="--", label="improved, one simulation")
        ax.axvspan(t[cut], t[-1], color="0.9", zorder=0, label="held out")
        ax.set_ylabel(LABELS[SIGNALS[s]])
        ax.legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("t [s]  (open loop from the first state, as ipb simulate runs it)")
    out["open_loop"] = _png(fig)
    fig, axes = plt.subplots(len(sig), 1, figsize=(10, 3 * len(sig)), squeeze=False)
    for ax, s in zip(axes[:, 0], sig):
        ax.plot(t, rec.q[:, s] * 1e3, "k", lw=1.2, label="measured")
        ax.plot(t, pred_nom[:, s] * 1e3, "tab:red", lw=0.8, label="nominal (refit)")
        if diag.improved.effects:
            ax.plot(t, pred_imp[:, s] * 1e3, "tab:blue", lw=0.8, ls="--",
                    label="improved: " + ", ".join(diag.improved.effects))
        ax.axvspan(t[cut], t[-1], color="0.9", zorder=0, label="held out")
        ax.set_ylabel(LABELS[SIGNALS[s]])
        ax.legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("t [s]")
    out["overlay"] = _png(fig)
    fig, axes = plt.subplots(len(sig), 1, figsize=(10, 3 * len(sig)), squeeze=False)
    for ax, s in zip(axes[:, 0], sig):
        ax.plot(t, diag.nominal.holdout_residual[:, s] * 1e3, "tab:red", lw=0.6, label="nominal (refit)")
        if diag.improved.effects:
            ax.plot(t, diag.improved.holdout_residual[:, s] * 1e3, "tab:blue", lw=0.6, label="improved")
        for w in diag.result["mismatch"]["windows"]:
            if w["signal"] == SIGNALS[s]:
                ax.axvspan(w["start"] - rec.t[0], w["end"] - rec.t[0], color="gold", alpha=0.3, zorder=0)
        ax.axvline(t[cut], color="k", ls=":", lw=1)
        ax.set_ylabel("residual " + LABELS[SIGNALS[s]])
        ax.legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("t [s]  (dotted: start of the held-out part; yellow: located windows)")
    out["residuals"] = _png(fig)
    # the held-out part is the shorter one: a lag must stay inside it
    lags = np.arange(0, min(int(round(2.0 / rec.dt)), cut // 2, rec.t.size - cut - 1))
    fig, axes = plt.subplots(1, len(sig), figsize=(10, 3), squeeze=False)
    for ax, s in zip(axes[0], sig):
        ax.plot(lags * rec.dt, autocorrelation(diag.nominal.holdout_residual[cut:, s], lags), "tab:red",
                label="nominal (refit)")
        if diag.improved.effects:
            ax.plot(lags * rec.dt, autocorrelation(diag.improved.holdout_residual[cut:, s], lags),
                    "tab:blue", label="improved")
        ax.axhline(0, color="k", lw=0.5)
        ax.set_title(f"held-out {SIGNALS[s]} residual autocorrelation", fontsize=9)
        ax.set_xlabel("lag [s]")
        ax.legend(fontsize=8)
    out["autocorrelation"] = _png(fig)
    traces = (diag.closed_loop or {}).get("traces") or {}
    if traces:
        out["closed_loop"] = closed_loop_figure(rec, traces, sig)
    return out


#: Line style of each replayed model in the closed-loop figure.
LOOP_STYLE = {"rig file": ("tab:orange", "-"), "nominal (refit)": ("tab:red", "-"),
              "improved": ("tab:blue", "--")}


def closed_loop_figure(rec, traces, sig=(0, 1)):
    """PNG: measured cart and angle against the closed-loop replay of each model."""
    plt = _plt()
    fig, axes = plt.subplots(len(sig), 1, figsize=(10, 3 * len(sig)), squeeze=False)
    for ax, s in zip(axes[:, 0], sig):
        first = next(iter(traces.values()))
        ax.plot(first.t - rec.t[0], first.q_rec[:, s] * 1e3, "k", lw=1.2, label="measured")
        for label, tr in traces.items():
            color, ls = LOOP_STYLE.get(label, ("tab:green", "-"))
            rms = tr.rms[SIGNALS[s]] * 1e3
            ax.plot(tr.t - rec.t[0], tr.q_sim[:, s] * 1e3, color=color, ls=ls, lw=0.8,
                    label=f"{label}, closed loop (RMS {rms:.3g} {'mm' if s == 0 else 'mrad'})")
            if tr.trip is not None:  # the simulated envelope stopped the law here (0 V after)
                ax.axvline(tr.trip[0] - rec.t[0], color=color, ls=":", lw=1)
        ax.set_ylabel(LABELS[SIGNALS[s]])
        ax.legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("t [s] from the start  (the recording's law against each model, as ipb "
                           "simulate --closed-loop runs it; dotted: the model's safety trip)")
    return _png(fig)


def closed_loop_html(closed):
    """The report's closed-loop section (HTML), or "" when the recording is not closed loop."""
    if not closed:
        return ""
    parts = ["<h2>5. Closed-loop simulation (the recording's own law)</h2>"]
    info = closed["json"]
    if "skipped" in info:
        return parts[0] + f"<p>Not run: {html.escape(info['skipped'])}.</p>"
    traces = closed["traces"]
    first = next(iter(traces.values()))
    parts.append(f"<p>Law: <code>{html.escape(first.law)}</code> ({html.escape(first.law_source)}); "
                 f"from the {html.escape(first.initial_state_source)}; each command applied "
                 f"{first.command_delay} sample(s) after its state; the law on the recorded "
                 f"measurements matches the recorded commands to {fmt_value(first.law_match_rms, '.3g')} V "
                 "RMS. Open loop, a balancing run diverges in any model; this is the "
                 "comparison that means something.</p>")
    rows = [(label, f"{tr.rms['x'] * 1e3:.3g} mm", f"{tr.rms['theta'] * 1e3:.3g} mrad",
             ABSENT if tr.trip is None else f"{tr.trip[1]} at {tr.trip[0] - first.t[0]:.2f} s")
            for label, tr in traces.items()]
    parts.append(_table(rows, ["model", "cart RMS sim vs measured", "angle RMS", "simulated trip"]))
    for note in first.notes:
        parts.append(f"<p>Note: {html.escape(note)}.</p>")
    return "".join(parts)


def _img(name, png):
    return f'<p><img alt="{name}" src="data:image/png;base64,{base64.b64encode(png).decode()}"></p>'


def _table(rows, head):
    cells = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{cells}</tr>{body}</table>"


def write_report(diag, folder, improved_rig_path=None):
    """Write ``index.html``, the PNGs and ``diagnosis.json`` into ``folder``; returns the HTML path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    res = diag.result
    figs = figures(diag)
    figs.update(discover_report.figures(diag))
    for name, data in figs.items():
        (folder / f"{name}.png").write_bytes(data)
    (folder / "diagnosis.json").write_text(json_text(res))
    fit = res["fit"]
    t0 = float(diag.rec.t[0])
    parts = [f"<h1>ipb diagnose: {html.escape(fit['recording']['name'])}</h1>",
             f"<p>Rig <b>{html.escape(fit['recording']['rig'])}</b> ({html.escape(fit['recording']['mode'])}), "
             f"{fit['recording']['duration']:.1f} s at {fit['recording']['rate_hz']:.0f} Hz, starting at "
             f"stamp {fmt_start(t0)}; times below are seconds from that start. "
             f"Fitted on the first {100 * diag.cut / diag.rec.t.size:.0f} %, scored on the rest.</p>",
             f"<h2>Verdict</h2><p>{html.escape(fit['verdict'])}</p>"]
    for tie in fit["separating_experiments"]:
        parts.append(f"<p><b>Indistinguishable on this recording:</b> {html.escape(' and '.join(tie['effects']))}."
                     f" To separate them: {html.escape(tie['experiment'])}.</p>")
    parts.append("<h2>1. Where the nominal model fails</h2>")
    win = res["mismatch"]["windows"]
    parts.append(_table([(f"{w['start'] - t0:.2f}", f"{w['end'] - t0:.2f}", w["signal"],
                          f"{w['rms'] * 1e3:.3g} {'mm' if w['signal'] == 'x' else 'mrad'}") for w in win],
                        ["start [s]", "end [s]", "signal", "residual RMS"]) if win
                 else "<p>No window stands out (residual spread evenly).</p>")
    reg = res["mismatch"]["regions"]
    if reg:
        parts.append(_table([(r["region"], r["signal"], f"{r['ratio']:.1f}x",
                              f"{100 * r['fraction_of_time']:.0f} %") for r in reg],
                            ["state region", "signal", "mean-square residual vs average", "share of time"]))
    parts.append("<h2>2. What physics is missing</h2>")
    rows = []
    for c in fit["candidates"]:
        if "skipped" in c:
            rows.append((c["effect"], "skipped: " + c["skipped"], "", "", "", "", ""))
            continue
        ev = c["evidence"]
        params = ", ".join(f"{k}={v:.3g}±{c['stderr'].get(k, 0):.2g}" for k, v in c["parameters"].items())
        rows.append((c["effect"], "FINDING" if c["finding"] else "-", params,
                     num(100 * ev['heldout_improvement'], ".1f", "%"), num(ev['heldout_t'], ".1f"),
                     num(ev['delta_bic'], ".0f"), num(ev['residual_correlation'], ".2f")))
    parts.append(_table(rows, ["effect", "verdict", "parameters (alone)", "held-out gain", "t",
                               "dBIC", "residual corr."]))
    if fit.get("pairs"):
        parts.append("<p>No effect alone was a finding, so pairs of the likeliest effects were "
                     "fitted together:</p>")
        parts.append(_table([(" + ".join(p["effects"]), "FINDING" if p["finding"] else "-",
                              num(100 * p['heldout_improvement'], ".1f", "%"), num(p['delta_bic'], ".0f"),
                              ", ".join(f"{k}: {num(100 * v, '.1f', '%')}"
                                        for k, v in p["member_heldout_improvement"].items()))
                             for p in fit["pairs"]],
                            ["pair", "verdict", "held-out gain", "dBIC", "held-out gain of each on top of the other"]))
    for f in res["findings"]:
        parts.append(f"<p>{html.escape(f['summary'])}</p>")
    parts += discover_report.section(diag, _table, figs)
    parts.append("<h2>3. The improved model</h2>")
    if improved_rig_path:
        parts.append(f"<p>Written to <code>{html.escape(str(improved_rig_path))}</code>; "
                     f"<code>ipb simulate --rig {html.escape(str(improved_rig_path))}</code> uses it.</p>")
    rig_vals = fit["improved"].get("rig_values", fit["nominal"]["rig_values"])
    parts.append(_table([(k, fmt_value(rig_vals.get(k)), fmt_value(v))
                         for k, v in fit["improved"]["parameters"].items()],
                        ["parameter", "rig file", "fitted"]))
    parts.append("<h2>4. The fit improving (held-out data)</h2>")
    hold = fit["holdout"]
    parts.append(f"<p>Held out {hold['start'] - t0:.1f} .. {hold['end'] - t0:.1f} s: nominal {rms_text(hold['nominal_rms'])}; "
                 f"improved {rms_text(hold['improved_rms'])} (weighted squared error "
                 f"{num(-100 * hold['improvement'], '+.1f', '%')}"
                 f"{'' if finite(hold['improvement']) else ': ' + NOT_FINITE_HELDOUT}). Encoder quantisation noise "
                 f"{rms_text(fit['nominal']['noise_rms'])}.</p>")
    for name in ("open_loop", "overlay", "residuals", "autocorrelation"):
        parts.append(_img(name, figs[name]))
    loop_part = closed_loop_html(diag.closed_loop)
    if loop_part:
        parts.append(loop_part)
        if "closed_loop" in figs:
            parts.append(_img("closed_loop", figs["closed_loop"]))
    style = ("body{font-family:sans-serif;max-width:1000px;margin:2em auto}table{border-collapse:collapse}"
             "td,th{border:1px solid #bbb;padding:2px 6px;font-size:90%}")
    page = (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>ipb diagnose</title>"
            f"<style>{style}</style></head><body>{''.join(parts)}</body></html>")
    path = folder / "index.html"
    path.write_text(page)
    return path
