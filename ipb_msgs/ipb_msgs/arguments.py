"""Numeric command-line arguments with their valid range, checked where they are declared.

``type=float`` accepts ``nan``, ``inf`` and ``1e12``; each then fails deep
inside a tool (a 72 TiB allocation, a seed numpy refuses, a division by 0)
or, worse, runs.  Every numeric option of the ``ipb`` tools is declared with
:func:`number` instead, which refuses non-finite values and values outside
the option's range with one line (argparse adds the option's name)::

    parser.add_argument("--fps", type=number(0, 1000, low_open=True), default=60.0)
    parser.add_argument("--seed", type=number(0, integer=True), default=0)
"""
import argparse
import math

#: Largest ROS domain id a DDS participant can use on Linux (Fast DDS port arithmetic: 7400 + 250 * id).
MAX_DOMAIN_ID = 232


def number(low=None, high=None, *, low_open=False, high_open=False, integer=False):
    """An argparse ``type``: a finite float (or int) within ``[low, high]``.

    Parameters
    ----------
    low, high : float, optional
        Bounds (None: unbounded on that side; the value must still be finite).
    low_open, high_open : bool
        Exclude the bound itself (``low_open``: "positive" for ``low=0``).
    integer : bool
        Parse an integer (``3``; ``3.0`` and ``1e9`` are refused as integers).
    """
    def parse(text):
        try:
            value = int(text) if integer else float(text)
        except (TypeError, ValueError):
            raise argparse.ArgumentTypeError(
                f"{text!r} is not {'an integer' if integer else 'a number'}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
        too_low = low is not None and (value <= low if low_open else value < low)
        too_high = high is not None and (value >= high if high_open else value > high)
        if too_low or too_high:
            raise argparse.ArgumentTypeError(f"must be {_allowed(low, high, low_open, high_open, integer)}, "
                                             f"got {text}")
        return value

    parse.__name__ = "integer" if integer else "number"  # argparse names the type in its messages
    return parse


def _allowed(low, high, low_open, high_open, integer=False):
    """``positive``, ``>= 0 and <= 1``, ``positive and <= 1000``: the range in words a user reads."""
    def text(v):
        return str(v) if integer else f"{v:g}"
    parts = []
    if low is not None:
        parts.append("positive" if (low == 0 and low_open) else f"{'>' if low_open else '>='} {text(low)}")
    if high is not None:
        parts.append(f"{'<' if high_open else '<='} {text(high)}")
    return " and ".join(parts)


#: ``--domain-id``: a ROS domain id.
domain_id = number(0, MAX_DOMAIN_ID, integer=True)
