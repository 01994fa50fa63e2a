"""sensor_msgs/JointState <-> numpy, following :mod:`ipb_msgs.contract`.

Message classes are imported lazily so the pure analysis code can use the
array helpers without a ROS installation.
"""
import math

import numpy as np

from .contract import JOINT_NAMES
from .units import seconds_to_stamp, stamp_to_seconds
from .errors import IpbError


class ContractError(IpbError, ValueError):
    """A message does not follow the ipb interface contract."""


def make_joint_state(t, position, velocity=None, names=JOINT_NAMES):
    """Build a JointState stamped ``t`` [s] with ``position`` [x m, theta rad]."""
    from sensor_msgs.msg import JointState

    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = seconds_to_stamp(t)
    msg.name = list(names)
    msg.position = [float(v) for v in position]
    msg.velocity = [] if velocity is None else [float(v) for v in velocity]
    return msg


def joint_state_to_arrays(msg, names=JOINT_NAMES):
    """Return ``(t, position, velocity)`` of a JointState in contract order.

    ``velocity`` is an array of NaN when the message carries none.  Joints are
    looked up by name, so a message with the joints in another order is fine;
    a missing joint raises :class:`ContractError`.
    """
    t = stamp_to_seconds(msg.header.stamp.sec, msg.header.stamp.nanosec)
    index = {n: i for i, n in enumerate(msg.name)}
    try:
        idx = [index[n] for n in names]
    except KeyError as exc:
        raise ContractError(f"JointState lacks joint {exc.args[0]!r} (has {list(msg.name)})") from None
    if len(msg.position) != len(msg.name):
        raise ContractError("JointState position length differs from name length")
    pos = np.array([msg.position[i] for i in idx], dtype=float)
    if len(msg.velocity) == len(msg.name):
        vel = np.array([msg.velocity[i] for i in idx], dtype=float)
    else:
        vel = np.full(len(names), math.nan)
    return t, pos, vel
