"""Unit conversions used across ipb (SI inside, degrees only at the edges)."""
import math

DEG = math.pi / 180.0  #: one degree in radians


def deg(rad):
    """Radians to degrees."""
    return rad / DEG


def rad(degrees):
    """Degrees to radians."""
    return degrees * DEG


def stamp_to_seconds(sec, nanosec):
    """A ROS ``builtin_interfaces/Time`` pair to float seconds."""
    return sec + nanosec * 1e-9


def seconds_to_stamp(t):
    """Float seconds to a ``(sec, nanosec)`` pair, nanosec in [0, 1e9)."""
    ns = int(round(t * 1e9))
    return ns // 1_000_000_000, ns % 1_000_000_000
