"""Numbers in the diagnoser's words and JSON: a value that could not be computed is said so, never ``nan``.

A held-out score is not finite when a model's simulation diverges on the
held-out part (its prediction error is then infinite or undefined); a ratio of
two such scores is ``nan``.  Text says "not computed" and why
(:data:`NOT_FINITE_HELDOUT`); the JSON holds ``null`` (:func:`json_text`).
"""
import json
import math

#: Why a held-out score is missing.
NOT_FINITE_HELDOUT = "the held-out prediction is not finite: the model's simulation diverges there"


def finite(value):
    """Whether ``value`` is a finite number."""
    try:
        return math.isfinite(float(value))
    except (TypeError, ValueError):
        return False


def num(value, fmt, unit=""):
    """``value`` with ``fmt`` (and `` unit``), or ``"not computed"``."""
    if not finite(value):
        return "not computed"
    return format(float(value), fmt) + (f" {unit}" if unit else "")


def heldout_change(improvement, what="held-out error"):
    """``"held-out error -12.3 %"`` for a held-out improvement of 0.123, or "... not computed (why)"."""
    lead = f"{what} " if what else ""
    if not finite(improvement):
        return f"{lead}not computed ({NOT_FINITE_HELDOUT})"
    return f"{lead}{-100 * float(improvement):+.1f} %"


def heldout_evidence(ev):
    """``"held-out error -12.3 %, t 4.5, dBIC 80"`` of an evidence dict, without any ``nan``."""
    if not finite(ev["heldout_improvement"]):
        return heldout_change(ev["heldout_improvement"])
    return f"{heldout_change(ev['heldout_improvement'])}, t {num(ev['heldout_t'], '.1f')}, " \
           f"dBIC {num(ev['delta_bic'], '.0f')}"


def finite_json(value):
    """``value`` (JSON-like) with every non-finite float replaced by ``None``."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_json(v) for v in value]
    return value


def json_text(result):
    """The JSON text of a diagnosis result: valid JSON (no ``NaN``), indented."""
    return json.dumps(finite_json(result), indent=2, allow_nan=False)


def rms_text(rms):
    """``{"x": m, "theta": rad}`` as ``"x 1.2 mm, theta 0.3 mrad"`` (a missing value: "not computed")."""
    units = {"x": "mm", "theta": "mrad"}
    return ", ".join(f"{k} {num(1e3 * rms[k] if finite(rms[k]) else rms[k], '.3g', units[k])}"
                     for k in ("x", "theta") if k in rms)
