"""Physical words for a discovered term, and the verdict when nothing in the library passes."""

SYMBOL = {"N m/rad": "k", "N/m": "k", "N m s/rad": "c", "N": "F", "N m": "T"}


def _where(on):
    return "a torque at the pivot" if on == "pivot" else "a force on the cart"


def describe(lib_term, coef, stderr, heldout_improvement):
    """One sentence: what the term is, its size with 1-sigma, where it may come from, its gain.

    When the fitted sign is the one the library's words describe, the words
    are used with the magnitude (``k = 6.1e-3 ± 0.3e-3 N m/rad``); otherwise
    the term is given as its expression.
    """
    sym = SYMBOL.get(lib_term.unit, "c")
    gain = f"cuts the held-out prediction error by {100 * heldout_improvement:.0f} %"
    form = f"{coef:.4g} * {lib_term.expression} on the {lib_term.on}"
    if coef * lib_term.sign > 0:
        hint = f": {lib_term.hint}" if lib_term.hint else ""
        head = lib_term.words[0].upper() + lib_term.words[1:]
        return (f"{head}, {sym} = {abs(coef):.3g} ± {stderr:.2g} {lib_term.unit}{hint} "
                f"(rig term: {form}); it {gain}.")
    return (f"{_where(lib_term.on)[0].upper()}{_where(lib_term.on)[1:]} of the form {lib_term.expression}, "
            f"coefficient {coef:.3g} ± {stderr:.2g} {lib_term.unit} (the opposite sign to "
            f"{lib_term.words}); it {gain}.")


def _num(v):
    return "no value (the refit failed)" if v is None else f"{v:.3g}"


def nothing_passed(tried, hints, unstable=()):
    """Verdict words when no proposed term is a finding.

    ``tried``: expressions fitted and rejected; ``hints``: words of selected
    hint columns (drive lag, m l) that no ``term`` can express; ``unstable``:
    ``(expression, fit coefficient, held-out coefficient)`` of terms that passed
    the held-out test but whose coefficient the held-out part alone does not
    reproduce (:mod:`.constancy`).
    """
    parts = []
    rest = [e for e in tried if e not in {u[0] for u in unstable}]
    if rest:
        parts.append(f"the library's best candidates ({', '.join(dict.fromkeys(rest))}) did not pass the "
                     f"held-out test")
    elif not unstable:
        parts.append("no term of the library explains the residual force")
    for expr, c_fit, c_held in unstable:
        parts.append(f"{expr} predicts the held-out part, but its coefficient is not constant ({_num(c_fit)} on "
                     f"the fit part, {_num(c_held)} on the held-out part alone): it stands in for a different "
                     f"function of the state, outside the library")
    if hints:
        parts.append(f"the residual force follows {', '.join(hints)} (not expressible as a term: check the "
                     f"drive's lag or the pendulum's mass and centre-of-mass distance)")
    parts.append("the residual-force plots of the report show where to look")
    return "; ".join(parts)


def partial(found, left):
    """Verdict words when terms passed the held-out test but the model with them still leaves
    ``left`` times the encoder noise (more than the search's trigger)."""
    forms = "; ".join(f"{f['coefficient']:.3g} * {f['expression']} on the {f['on']} (held-out error "
                      f"-{100 * f['evidence']['heldout_improvement']:.0f} %)" for f in found)
    return (f"no library term explains the residual: the best ({forms}) still leave {left:.1f}x the encoder "
            f"noise, so they stand in for physics outside the library (not proposed; a hint of where to look, "
            f"with the residual-force plots of the report)")
