"""How the HTML reports (``ipb diagnose``, ``ipb compare``) write times and absent values.

Times are seconds from the recording's start: a stamp is often epoch time
(1.7e9 s), unreadable in a table ("1700000005.12 .. 1700000006.01") and on an
axis ("+1.7e9").  The start itself is printed once, in the header
(:func:`fmt_start`).  A value that does not exist is an em dash
(:data:`ABSENT`), never "nan".
"""
import datetime
import math

#: What a report shows for a value that does not exist.
ABSENT = "\u2014"

#: Stamps above this [s] are wall-clock (epoch) time: after 1973-03-03.
EPOCH_THRESHOLD = 1e8


def fmt_value(value, fmt=".6g", unit=""):
    """``value`` formatted with ``fmt`` (and `` unit``), or :data:`ABSENT` if None or not finite."""
    if isinstance(value, bool):
        return str(value)
    try:
        number = float(value)
    except (TypeError, ValueError):
        return ABSENT
    if not math.isfinite(number):
        return ABSENT
    return format(number, fmt) + (f" {unit}" if unit else "")


def fmt_start(t0):
    """The start stamp [s] for a header, with its UTC date and time when it is epoch time."""
    text = f"{t0:.3f} s"
    if t0 > EPOCH_THRESHOLD:
        when = datetime.datetime.fromtimestamp(t0, datetime.timezone.utc)
        text += f" ({when:%Y-%m-%d %H:%M:%S}.{when.microsecond // 1000:03d} UTC)"
    return text
