"""identified.yaml, identification.json and the one-page index.html of a motor identification."""
import base64
import html
import json
from pathlib import Path

import numpy as np

from ..diagnose.plotting import png, pyplot
from .compare import speed
from .fit import simulate_force_model
from .model_quantities import LABELS


def identified_rig(rig, consts, u0, min_deadband=0.02):
    """The rig file with the identified actuator (and the dead band as a ``voltage_deadzone`` effect)."""
    effects = [e for e in rig.effects if e.get("name") != "voltage_deadzone"]
    if u0 > min_deadband:
        effects.append({"name": "voltage_deadzone", "threshold": float(u0)})
    over = {f"actuator.{k}": float(v) for k, v in consts.items()}
    over["effects"] = effects
    return rig.with_overrides(over)


def _plot(step, models):
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.2))
    t = np.arange(step.x.size) * step.dt
    ax.plot(t, speed(step.x, step.dt), "k", lw=2, label="measured")
    for name, (model, values) in models.items():
        ax.plot(t, speed(simulate_force_model(model, values, step)[:, 0], step.dt), lw=1.2, label=name)
    ax.set_xlabel("time in step [s]")
    ax.set_ylabel("cart speed [m/s]")
    ax.set_title(f"held-out step at {step.volts:+.2f} V")
    ax.legend(fontsize=8)
    return png(fig)


def write(out_dir, doc, rig_out, held_out, models):
    """Write the three files; returns the output directory."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rig_out.save(out / "identified.yaml", header=f"identified by `ipb identify motor` from {doc['source']}\n"
                 + "\n".join(doc["notes"]))
    (out / "identification.json").write_text(json.dumps(doc, indent=1, default=float))
    plots = "".join(f'<img src="data:image/png;base64,{base64.b64encode(_plot(s, models)).decode()}">'
                    for s in sorted(held_out, key=lambda s: -abs(s.volts))[:2])
    rows = "".join(f"<tr><td>{html.escape(LABELS[k][2])}</td><td>{html.escape(LABELS[k][0])}</td>"
                   f"<td>{v['value']:.5g} &plusmn; {1.96 * v['stderr']:.2g}</td><td>{LABELS[k][1]}</td>"
                   f"<td>{v.get('rig_file', float('nan')):.5g}</td></tr>" for k, v in doc["combinations"].items())
    table = "".join(f"<tr><td>{html.escape(n)}</td><td>{r['steady_pct']:.2f}</td><td>{r['transient_pct']:.2f}</td></tr>"
                    for n, r in doc["held_out"].items())
    consts = "".join(f"<tr><td>{k}</td><td>{v:.5g}</td></tr>" for k, v in doc["constants"].items())
    speeds = "".join(f"<tr><td>{p['volts']:+.2f}</td><td>{p['speed']:+.4f}</td></tr>" for p in doc["steady_speed"])
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in doc["notes"] + doc["undetermined"] + doc["discarded"])
    (out / "index.html").write_text(f"""<!doctype html><html><head><meta charset="utf-8"><title>ipb identify motor</title>
<style>body{{font-family:sans-serif;max-width:70em;margin:1em auto}}td,th{{border-bottom:1px solid #ddd;padding:3px 8px;
text-align:left}}table{{border-collapse:collapse;margin-bottom:1em}}</style></head><body>
<h1>Motor identification: {html.escape(doc['rig'])}</h1>
<p>From {html.escape(doc['source'])}: {doc['n_steps']} steps fitted, {doc['n_held_out']} held out,
{len(doc['discarded'])} discarded. Scale from the {html.escape(doc['scale_from'])}. Bench time {doc.get('bench_time_s', 0):.1f} s.</p>
<h2>Identifiable combinations (95 % intervals)</h2>
<table><tr><th>what</th><th>symbol</th><th>fitted</th><th>unit</th><th>rig file</th></tr>{rows}</table>
<h2>Held-out steps (thesis table 3.7 style)</h2>
<table><tr><th>model</th><th>steady-state speed error [%]</th><th>transient error [%]</th></tr>{table}</table>
{plots}
<h2>Steady speed against voltage</h2><table><tr><th>V</th><th>m/s</th></tr>{speeds}</table>
<h2>Motor constants written to identified.yaml</h2><table>{consts}</table>
<h2>Notes</h2><ul>{notes}</ul></body></html>
""")
    return out
