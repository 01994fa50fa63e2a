"""``check.json`` and the one-page ``index.html`` of a bench check."""
import html
import json
from pathlib import Path

from .result import FAIL, PASS

#: Thesis Appendix J.3.1 checklist items no sensor of the bench can see: done by hand.
BY_HAND = (
    "Belt tension: hold the belt and give it a sharp nudge both ways; no slip (J.3.1, J.3.2).",
    "Cart coupled to the belt: nudge the cart between thumb and forefinger; it must not budge (J.3.1, J.3.3).",
    "C-clamps: both end blocks clamped tight to the desk (J.3.1, fig. J.2).",
    "Supplies: motor driver 5.5-24 V / <= 12 A, microcontrollers 5 V / 1 A, wired as appendix D (J.3.1).",
    "Linear bearings: the four U-clamp screws tight, the cart does not wobble (J.7 Q2).",
    "Which Arduino is on which port: plug them in one at a time and note the port (J.4).",
)


def summary(results):
    """``"PASS"`` if no step failed, else ``"FAIL"``; and the counts per status."""
    counts = {}
    for r in results:
        counts[r.status] = counts.get(r.status, 0) + 1
    return (FAIL if counts.get(FAIL) else PASS), counts


def _json_safe(value):
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if hasattr(value, "item"):  # numpy scalar
        value = value.item()
    if isinstance(value, float) and value != value:
        return None
    if isinstance(value, float) and abs(value) == float("inf"):
        return "inf"
    return value


def write_report(out_dir, results, meta, facts):
    """Write ``check.json`` and ``index.html`` into ``out_dir``; returns the JSON path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    verdict, counts = summary(results)
    faults = sorted({f for r in results if r.status == FAIL for f in r.faults})
    doc = {"verdict": verdict, "counts": counts, "faults": faults, "meta": meta,
           "steps": [r.as_dict() for r in results], "facts": facts.as_dict(), "by_hand": list(BY_HAND)}
    path = out / "check.json"
    path.write_text(json.dumps(_json_safe(doc), indent=1, allow_nan=False))
    (out / "index.html").write_text(_html(doc))
    return path


def _html(doc):
    colour = {"PASS": "#2e7d32", "FAIL": "#c62828", "SKIP": "#757575"}
    rows = []
    for s in doc["steps"]:
        measured = ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}"
                             for k, v in s["measured"].items() if not isinstance(v, (dict, list)))
        rows.append(f"<tr><td style='color:{colour[s['status']]};font-weight:bold'>{s['status']}</td>"
                    f"<td>{html.escape(s['title'])}</td><td>{html.escape(s['cause'])}</td>"
                    f"<td>{html.escape(s['fix'] if s['status'] == 'FAIL' else '')}</td>"
                    f"<td style='font-size:80%'>{html.escape(measured)}</td></tr>")
    meta = doc["meta"]
    phases = ", ".join(f"{k} {v:.1f} s" for k, v in meta.get("bench_time_by_phase", {}).items())
    hand = "".join(f"<li>{html.escape(item)}</li>" for item in doc["by_hand"])
    return f"""<!doctype html><html><head><meta charset="utf-8"><title>ipb bench check</title>
<style>body{{font-family:sans-serif;max-width:70em;margin:1em auto}}td,th{{border-bottom:1px solid #ddd;
padding:4px;vertical-align:top;text-align:left}}table{{border-collapse:collapse}}</style></head><body>
<h1>Bench check: <span style="color:{colour[doc['verdict']]}">{doc['verdict']}</span></h1>
<p>Rig <b>{html.escape(str(meta.get('rig')))}</b> on {html.escape(str(meta.get('port')))}, {meta.get('date', '')}.
Bench time {meta.get('bench_time_s', 0):.1f} s ({html.escape(phases)}); wall time {meta.get('wall_time_s', 0):.1f} s.
Faults found: {html.escape(', '.join(doc['faults']) or 'none')}.</p>
<table><tr><th></th><th>step</th><th>cause</th><th>fix</th><th>measured</th></tr>{''.join(rows)}</table>
<h2>Not checked by software: do these by hand (thesis Appendix J)</h2><ul>{hand}</ul>
</body></html>
"""
