"""Strict JSON for summaries that hold NaN: ``json.dumps(jsonable(summary))``.

Python's ``json`` writes ``NaN`` and ``Infinity``, which strict JSON readers
(browsers' ``JSON.parse``, jq) reject; a missing statistic is ``null``.
Shared by ``ipb compare --json`` and the compare HTML report.
"""
import math


def jsonable(value):
    """``value`` with every non-finite float (NaN, +-inf) replaced by None, recursively.

    Parameters
    ----------
    value : dict, list, tuple, float or any JSON-able value
        Tuples become lists; other values are returned unchanged.
    """
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
