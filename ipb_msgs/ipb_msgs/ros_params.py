"""Node parameters with descriptors (what ``ros2 param describe`` shows and enforces).

Every ipb node declares its parameters through :func:`declare`: a
description with the unit, ``read_only`` for what is only read at start
(``ros2 param set`` then answers "read-only" instead of accepting a value
that would do nothing), and a floating-point or integer range where the
value has one.
"""
import math

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor


def descriptor(description, read_only=True, value_range=None, dynamic_typing=False):
    """A ParameterDescriptor; ``value_range`` (lo, hi) becomes a float or integer range."""
    d = ParameterDescriptor(description=description, read_only=read_only, dynamic_typing=dynamic_typing)
    if value_range is not None:
        lo, hi = value_range
        if isinstance(lo, int) and isinstance(hi, int) and not isinstance(lo, bool):
            d.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=0)]
        else:
            d.floating_point_range = [FloatingPointRange(
                from_value=float(lo) if math.isfinite(lo) else -1.7976931348623157e308,
                to_value=float(hi) if math.isfinite(hi) else 1.7976931348623157e308, step=0.0)]
    return d


def declare(node, name, default, description, read_only=True, value_range=None):
    """Declare ``name`` on ``node`` with a descriptor; returns its value (the override if given)."""
    return node.declare_parameter(name, default, descriptor(description, read_only, value_range)).value


def declarer(node, descriptions, read_only=True):
    """``param(name, default)`` declaring on ``node`` with ``descriptions[name]``; returns the value.

    ``descriptions`` is the node module's ``{name: "what it is [unit]"}`` table, so every
    parameter of the node has one (a missing entry is a KeyError at start, caught by the tests).
    """
    def param(name, default):
        return node.declare_parameter(name, default, descriptor(descriptions[name], read_only)).value
    return param
