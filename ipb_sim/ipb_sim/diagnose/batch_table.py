"""The folder command's summary: one row per recording (verdict, top finding, fit gain, time).

A row is a dict ``{"recording", "status", "verdict", "top_finding", "fit_gain", "seconds"}``;
``fit_gain`` is the held-out weighted squared error saved by the improved model
(0.25: 25 % less than the nominal refit), ``None`` when not computed, and
``status`` is ``"done"``, ``"done before"`` (resumed) or ``"failed: REASON"``.
"""
from .numbers import finite
from .verdict import NULL_VERDICT

HEAD = ("recording", "status", "verdict", "top finding", "held-out gain", "time")


def short_verdict(result):
    """The verdict of a diagnosis ``result`` (the JSON dict) in a few words."""
    fit = result["fit"]
    findings = [f["effect"] for f in result["findings"]]
    terms = result.get("discovered") or []
    if result.get("complete") is False:
        words = "incomplete (interrupted)"
    elif fit["nominal"].get("failure"):
        words = "could not be fitted"
    elif findings or terms:
        words = ", ".join(p for p in (f"{len(findings)} finding{'s' * (len(findings) != 1)}" if findings else "",
                                      f"{len(terms)} term{'s' * (len(terms) != 1)} outside the catalogue"
                                      if terms else "") if p)
    elif fit["verdict"] == NULL_VERDICT:
        words = "explained to the noise level"
    else:
        words = "unexplained residual"
    return words


def row_of(name, result):
    """The summary row of a finished diagnosis."""
    gain = result["fit"]["holdout"]["improvement"]
    top = result["findings"][0]["effect"] if result["findings"] else None
    if top is None and result.get("discovered"):
        top = f"term on the {result['discovered'][0]['on']}"
    return {"recording": name, "status": "done", "verdict": short_verdict(result), "top_finding": top,
            "fit_gain": float(gain) if finite(gain) else None,
            "seconds": float(result["fit"]["seconds"])}


def failed_row(name, reason, seconds=None):
    """The summary row of a recording whose diagnosis failed."""
    return {"recording": name, "status": f"failed: {reason}", "verdict": None, "top_finding": None,
            "fit_gain": None, "seconds": seconds}


def cells(row):
    """The row as text cells (:data:`HEAD` order); an absent value is an em dash."""
    gain = row["fit_gain"]
    return (row["recording"], row["status"], row["verdict"] or "\u2014", row["top_finding"] or "\u2014",
            "\u2014" if gain is None else f"{100 * gain:.1f} %",
            "\u2014" if row["seconds"] is None else f"{row['seconds']:.1f} s")


def markdown(rows):
    """The summary as a Markdown table (also what the terminal shows)."""
    lines = ["| " + " | ".join(HEAD) + " |", "|" + "---|" * len(HEAD)]
    lines += ["| " + " | ".join(str(c).replace("|", "/") for c in cells(r)) + " |" for r in rows]
    return lines


def progress_line(k, n, row):
    """``[k/n] name: verdict, top finding, gain (time)`` for one finished recording."""
    c = dict(zip(HEAD, cells(row)))
    if row["status"].startswith("failed"):
        return f"[{k}/{n}] {row['recording']}: {row['status']}"
    return (f"[{k}/{n}] {row['recording']}: {c['verdict']}; top finding {c['top finding']}; held-out gain "
            f"{c['held-out gain']} ({c['time']})")
