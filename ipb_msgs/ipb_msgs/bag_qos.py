"""The offered QoS a bag records per topic, in rosbag2's ``offered_qos_profiles`` form (no ROS).

A QoS is a dict ``{"history", "depth", "reliability", "durability"}`` with rosbag2's names
(``keep_last``, ``reliable`` / ``best_effort``, ``volatile`` / ``transient_local``);
:func:`ipb_msgs.qos.describe` makes one from an rclpy profile and
:func:`ipb_msgs.qos.for_replay` turns the recorded ones back into a profile to publish with.
"""
from . import contract

#: Topics whose publishers are latched (reliable, transient-local) in the contract.
LATCHED_TOPICS = frozenset({contract.LIMIT_LEFT, contract.LIMIT_RIGHT, contract.CONTROL_STATUS, contract.CONTROL_SAFETY,
                            "/ipb/calibration/result", "/ipb/calibration/status"})
_SENSOR_TYPES = ("sensor_msgs/msg/JointState", "sensor_msgs/msg/Image")


def contract_qos(topic, msg_type):
    """The QoS the contract's publisher of ``topic`` offers, as a rosbag2 QoS dict.

    What a writer that has no live publisher to ask uses (generators,
    importers, ``ipb simulate``): latched facts reliable + transient-local
    depth 1, sensor streams best-effort depth 10, commands reliable depth 1
    (see :mod:`ipb_msgs.qos`).
    """
    if topic in LATCHED_TOPICS:
        return {"history": "keep_last", "depth": 1, "reliability": "reliable",
                "durability": "transient_local"}
    if msg_type in _SENSOR_TYPES:
        return {"history": "keep_last", "depth": 10, "reliability": "best_effort",
                "durability": "volatile"}
    return {"history": "keep_last", "depth": 1, "reliability": "reliable", "durability": "volatile"}


def qos_yaml(profiles):
    """rosbag2's ``offered_qos_profiles`` channel metadata (Jazzy field set) for QoS dicts."""
    infinite = "    sec: 2147483647\n    nsec: 4294967295\n"
    return "".join(
        f"- history: {q.get('history', 'keep_last')}\n  depth: {int(q.get('depth', 1))}\n"
        f"  reliability: {q['reliability']}\n  durability: {q['durability']}\n"
        f"  deadline:\n{infinite}  lifespan:\n{infinite}"
        f"  liveliness: automatic\n  liveliness_lease_duration:\n{infinite}"
        "  avoid_ros_namespace_conventions: false\n" for q in profiles)


def parse_qos_yaml(text):
    """QoS dicts from ``offered_qos_profiles`` metadata ([] when absent or unreadable)."""
    import yaml

    try:
        profiles = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        return []
    out = []
    for q in profiles if isinstance(profiles, list) else []:
        if isinstance(q, dict) and "reliability" in q and "durability" in q:
            out.append({"history": str(q.get("history", "keep_last")), "depth": int(q.get("depth", 1)),
                        "reliability": str(q["reliability"]), "durability": str(q["durability"])})
    return out
