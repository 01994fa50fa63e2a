"""QoS profiles of the ipb topics.

Sensor streams are best-effort with a short queue (a late sample is worse than
a lost one); commands are reliable with depth 1 (only the newest voltage
matters, but it must arrive); latched facts (calibration results, limit
switches) are transient-local so late joiners get the last value.
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

SENSOR = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                    reliability=ReliabilityPolicy.BEST_EFFORT,
                    durability=DurabilityPolicy.VOLATILE)
COMMAND = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: What the recorder subscribes best-effort streams with (reliable would refuse a
#: best-effort publisher); a deep queue, so a recorder stall of a few seconds loses nothing.
RECORD = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000,
                    reliability=ReliabilityPolicy.BEST_EFFORT,
                    durability=DurabilityPolicy.VOLATILE)
#: ... and topics whose publishers are all reliable (the motor command): nothing dropped.
RECORD_RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)


def describe(profile):
    """A QoSProfile as the QoS dict :mod:`ipb_msgs.bag` writes (rosbag2's field names)."""
    return {"history": profile.history.name.lower(), "depth": int(profile.depth),
            "reliability": profile.reliability.name.lower(),
            "durability": profile.durability.name.lower()}


def for_replay(offered):
    """The QoS to republish a recorded topic with, from the QoS dicts its publishers offered.

    As ``ros2 bag play`` adapts: latched (reliable + transient-local) only if
    every recorded publisher was, best-effort if any was, else reliable
    volatile; the depth is the largest offered (at least 1).  ``offered``
    empty (a bag without QoS metadata) gives :data:`COMMAND`.
    """
    if not offered:
        return COMMAND
    depth = max(1, max(int(q.get("depth", 1)) for q in offered))
    reliable = all(q["reliability"] == "reliable" for q in offered)
    latched = reliable and all(q["durability"] == "transient_local" for q in offered)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
