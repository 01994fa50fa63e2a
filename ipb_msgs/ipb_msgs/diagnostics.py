"""``/diagnostics`` (diagnostic_msgs/DiagnosticArray) as every ipb node publishes it.

One status per node, about once a second, named ``<node full name>: <what>``
(e.g. ``/ipb/plant: simulation``) so ``rqt_robot_monitor`` and Foxglove's
diagnostics panel group a bench's nodes; the level is one of the standard
:data:`OK`, :data:`WARN`, :data:`ERROR`, :data:`STALE`, values are strings.
"""
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from . import contract

OK, WARN, ERROR, STALE = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR,
                          DiagnosticStatus.STALE)
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR", STALE: "STALE"}


def status(name, level, message, values=None, hardware_id=""):
    """One DiagnosticStatus; ``values`` a dict, each value shown with ``str`` (floats ``%.6g``)."""
    kv = [KeyValue(key=str(k), value=f"{v:.6g}" if isinstance(v, float) else str(v))
          for k, v in (values or {}).items()]
    return DiagnosticStatus(level=bytes([level]) if isinstance(level, int) else level, name=name, message=message, hardware_id=hardware_id, values=kv)


class DiagnosticsPublisher:
    """A node's ``/diagnostics`` publisher: :meth:`publish` one or more statuses, stamped now."""

    def __init__(self, node):
        self.node = node
        self.pub = node.create_publisher(DiagnosticArray, contract.DIAGNOSTICS, 10)
        self.prefix = node.get_fully_qualified_name() + ": "

    def publish(self, what, level, message, values=None, hardware_id=""):
        msg = DiagnosticArray(status=[status(self.prefix + what, level, message, values, hardware_id)])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(msg)
