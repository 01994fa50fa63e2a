"""One commander per bench: detect a second publisher on /ipb/motor/voltage.

Two controllers (a student starts a second one, a forgotten ``ipb bag play``)
would interleave their voltages on the one command topic and fight over the
cart.  The plant simulator and the DAQ bridge ask the ROS graph who
publishes the topic (``Node.get_publishers_info_by_topic``) a few times a
second and hand the endpoints to :class:`CommanderGuard`: while more than
one publisher exists they brake (0 V across the motor; the bridge sends
BRAKE and lets the firmware watchdog hold it) and say which nodes; with one
publisher again they obey it.  Pure logic, no rclpy.
"""
from collections import Counter

from . import contract


def endpoint_names(endpoints):
    """``["/ns/node", ...]`` of rclpy ``TopicEndpointInfo``-like objects (sorted, repeats kept)."""
    out = []
    for e in endpoints:
        ns = (e.node_namespace or "/").rstrip("/")
        out.append(f"{ns}/{e.node_name}")
    return sorted(out)


class CommanderGuard:
    """Tracks the publishers of the command topic; :attr:`conflict` while there are two or more.

    Parameters
    ----------
    topic : str
        The command topic (for messages).
    """

    def __init__(self, topic=contract.MOTOR_VOLTAGE):
        self.topic = topic
        self.conflict = False
        self.nodes = ()
        self.conflicts = 0  #: how many times a conflict began

    def update(self, names):
        """New publisher list ``names`` (one entry per publisher, e.g. from :func:`endpoint_names`).

        Returns
        -------
        str or None
            A one-line message when the state changed (conflict began, its
            set of nodes changed, or it ended), else None.
        """
        names = tuple(sorted(names))
        conflict = len(names) > 1
        changed = conflict != self.conflict or (conflict and names != self.nodes)
        if conflict and not self.conflict:
            self.conflicts += 1
        self.conflict, self.nodes = conflict, names
        if not changed:
            return None
        if conflict:
            return (f"{len(names)} publishers on {self.topic} ({describe(names)}): braking "
                    f"until only one commander is left")
        return f"one commander again on {self.topic} ({describe(names) or 'none'}): obeying it"

    def check(self, node):
        """:meth:`update` from ``node``'s view of the graph (an rclpy ``Node``; the topic is
        resolved in its namespace) and log a change, as an error while in conflict.

        Returns the message :meth:`update` gave (None: nothing changed).
        """
        topic = node.resolve_topic_name(contract.relative(self.topic))
        text = self.update(endpoint_names(node.get_publishers_info_by_topic(topic)))
        # two call sites: rclpy's logger refuses one call site with two severities
        if text and self.conflict:
            node.get_logger().error(text)
        elif text:
            node.get_logger().info(text)
        return text

    def message(self):
        """Status text for diagnostics: ``""`` when at most one commander publishes."""
        return f"{len(self.nodes)} commanders on {self.topic}: {describe(self.nodes)}" if self.conflict else ""


def describe(names):
    """``"/controller x2, /student"`` for a publisher name list."""
    return ", ".join(f"{n} x{c}" if c > 1 else n for n, c in sorted(Counter(names).items()))
