"""The term search's part of the HTML report: what was tried, what was found, the residual-force plots.

The plots show where to look when nothing passes: the estimated residual
force (cart) and torque (pivot) over time with the 1-sigma band of the
estimate, and the same against the state variables (a spring shows as a
line against the angle or position, friction as a step at zero speed).
"""
import base64
import html

import numpy as np

from ..numbers import num

#: Variables the residual force is plotted against: (label, states column, scale, unit).
AGAINST = (("x", 0, 1e3, "mm"), ("theta", 1, 1.0, "rad"), ("x_dot", 2, 1e3, "mm/s"),
           ("theta_dot", 3, 1.0, "rad/s"))


def figures(diag):
    """``{"residual_force": png, "residual_force_vs_state": png}`` or ``{}`` when the search did not run."""
    disc = getattr(diag, "discovery", None)
    if disc is None or disc.estimate is None:
        return {}
    from ..plotting import png as _png, pyplot
    plt = pyplot()
    est = disc.estimate
    coords = est.coordinates()
    v = est.valid
    fig, axes = plt.subplots(len(coords), 1, figsize=(10, 2.8 * len(coords)), squeeze=False)
    for ax, on in zip(axes[:, 0], coords):
        y, s = est.signal(on)
        unit = "N" if on == "cart" else "N m"
        ax.fill_between(est.t[v], -s[v], s[v], color="0.85", label="1-sigma of the estimate (encoder noise)")
        ax.plot(est.t[v], y[v], "tab:purple", lw=0.7, label=f"unexplained {'force' if on == 'cart' else 'torque'}")
        ax.axvline(est.t[diag.cut], color="k", ls=":", lw=1)
        ax.set_ylabel(f"{on} [{unit}]")
        ax.legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("t [s]  (inverse dynamics on the filtered states; dotted: held-out part starts)")
    out = {"residual_force": _png(fig)}
    fig, axes = plt.subplots(len(coords), len(AGAINST), figsize=(12, 2.6 * len(coords)), squeeze=False)
    idx = np.nonzero(v)[0][::max(1, int(v.sum() // 3000))]
    for row, on in zip(axes, coords):
        y = est.signal(on)[0]
        for ax, (name, col, scale, unit) in zip(row, AGAINST):
            ax.plot(est.states[idx, col] * scale, y[idx], ".", ms=1.5, color="tab:purple")
            ax.set_xlabel(f"{name} [{unit}]", fontsize=8)
            ax.tick_params(labelsize=7)
        row[0].set_ylabel(f"{on} [{'N' if on == 'cart' else 'N m'}]")
    out["residual_force_vs_state"] = _png(fig)
    return out


def section(diag, table, figs):
    """HTML parts of the term search (empty list when it did not run)."""
    disc = getattr(diag, "discovery", None)
    if disc is None:
        return []
    res = diag.result
    info = res["fit"]["discovery"]
    parts = ["<h2>2b. Outside the catalogue: term search</h2>"]
    if not disc.ran:
        return parts + [f"<p>Not run: {html.escape(info['reason'])}.</p>"]
    parts.append(f"<p>Run because {html.escape(info['reason'])}. The unexplained generalised force was "
                 f"estimated by inverse dynamics and regressed (PySINDy STLSQ) on the term library; each "
                 f"proposal was fitted into the model and scored on the held-out part like a catalogue "
                 f"effect.</p>")
    rows = [(on, ", ".join(s["support"]) or "nothing", f"{100 * s['explained']:.0f} %", f"{s['bic_gain']:.0f}")
            for on, s in info["selections"].items()]
    parts.append(table(rows, ["on", "STLSQ support", "variance explained", "BIC gain"]))
    if info["tried"]:
        parts.append(table([(t["on"], t["expression"], f"{t['coefficient']:.4g} ± {t['stderr']:.2g}",
                             "FINDING" if t["finding"] else "-",
                             num(100 * t['evidence']['heldout_improvement'], ".1f", "%"),
                             num(t['evidence']['heldout_t'], ".1f"), num(t['evidence']['delta_bic'], ".0f"),
                             _held(t.get("constancy")))
                            for t in info["tried"]],
                           ["on", "term", "coefficient", "verdict", "held-out gain", "t", "dBIC",
                            "held-out part alone"]))
    for d in res["discovered"]:
        parts.append(f"<p><b>Found:</b> {html.escape(d['summary'])}</p>")
    if not res["discovered"]:
        parts.append(f"<p>{html.escape(info['verdict'])}.</p>")
    for name in ("residual_force", "residual_force_vs_state"):
        if name in figs:
            parts.append(f'<p><img alt="{name}" src="data:image/png;base64,{base64.b64encode(figs[name]).decode()}">'
                         f"</p>")
    return parts


def _held(c):
    """The held-out-only coefficient of a tried term (:mod:`.constancy`), or "-" when not refitted."""
    if not c:
        return "-"
    if c["heldout"] is None:
        return "refit failed: not constant"
    drift = "-" if c["drift"] is None else f"{100 * c['drift']:+.0f} %"
    z = "inf" if c["z"] is None else f"{c['z']:.1f}"
    return f"{c['heldout']:.4g} ({drift}, z {z}){'' if c['constant'] else ': not constant'}"
