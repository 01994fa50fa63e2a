"""The terminal summary of a diagnosis: where, what, the improved model, the held-out gain.

Printed by ``ipb diagnose REC`` and saved as ``summary.txt`` by the folder form (:mod:`.batch`).
"""


def summary_lines(diag, rig_out=None, html_path=None):
    """The terminal summary: where, what, the improved model, the held-out gain."""
    from .localise import describe
    from .numbers import NOT_FINITE_HELDOUT, finite
    from .refit import fmt_rms
    res = diag.result
    fit = res["fit"]
    lines = ["WHERE the nominal model (after its refit) fails (seconds from the recording's start):"]
    t0 = float(diag.rec.t[0])
    where = describe(res["mismatch"]["windows"], res["mismatch"]["regions"], t0)
    lines += where or ["  nowhere in particular (residual spread evenly)"]
    lines.append(f"  nominal refit: {fmt_rms(fit['nominal']['rms'])} "
                 f"(encoder quantisation {fmt_rms(fit['nominal']['noise_rms'])})")
    lines.append("WHAT is missing:")
    if not res["findings"] and not res.get("discovered"):
        lines.append(f"  nothing found: {fit['verdict']}")
    for k, f in enumerate(res["findings"], 1):
        lines.append(f"  {k}. {f['effect']}: {f['summary']}")
    for k, d in enumerate(res.get("discovered", []), 1):
        lines.append(f"  outside the catalogue {k}. term on the {d['on']}: {d['summary']}")
    for failed in fit.get("failed_trials", []):
        lines.append(f"  skipped {failed['trial']}: its fit failed ({failed['reason']})")
    disc = fit.get("discovery", {})
    if disc.get("ran") and not res.get("discovered"):
        lines.append(f"  term search: {disc['verdict']}")
    for tie in fit["separating_experiments"]:
        lines.append(f"  {tie['effects'][0]} and {tie['effects'][1]} are indistinguishable on this "
                     f"recording; to separate them: {tie['experiment']}")
    hold = fit["holdout"]
    change = (f"{-100 * hold['improvement']:+.1f} % weighted squared error" if finite(hold["improvement"])
              else f"weighted squared error change not computed: {NOT_FINITE_HELDOUT}")
    lines.append(f"FIT on held-out data ({hold['start'] - t0:.1f} .. {hold['end'] - t0:.1f} s from the start): nominal "
                 f"{fmt_rms(hold['nominal_rms'])} -> improved {fmt_rms(hold['improved_rms'])} ({change})")
    if rig_out:
        lines.append(f"improved rig: {rig_out}")
    if html_path:
        lines.append(f"report: {html_path}")
    lines.append(f"({fit['seconds']:.1f} s)")
    return lines
