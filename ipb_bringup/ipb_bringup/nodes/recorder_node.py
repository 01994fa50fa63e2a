"""``ros2 run ipb_bringup recorder``: record the /ipb/** topics to MCAP.

Writes what rosbag2 writes (profile ros2, full ros2msg schemas, raw CDR),
discovering new topics once per ``discovery_period``.  Parameters: ``output``
(default ``ipb_<date>_<time>.mcap``), ``prefixes`` (default: the node's namespace and /diagnostics, ``["/ipb/", "/diagnostics"]``),
``exclude`` (topics not to record).
"""
import time

from rclpy.node import Node

from ipb_msgs.bag import BagWriter
from ipb_msgs import contract, qos
from ipb_msgs.node_main import run
from ipb_msgs.ros_params import declarer


from ipb_msgs.msgdef import message_class


#: Every parameter of the node and what it is (``ros2 param describe``; read-only: read at start).
PARAMETERS = {
    "output": "bag file to write (MCAP, overwritten)",
    "prefixes": "record topics starting with these (default: the node's namespace/ and /diagnostics)",
    "exclude": "topics not to record",
    "discovery_period": "how often new topics are looked for [s]",
}


class RecorderNode(Node):
    """Subscribes (raw) to every matching topic and appends to one bag."""

    def __init__(self):
        super().__init__("recorder", namespace=contract.NAMESPACE)
        param = declarer(self, PARAMETERS)
        default = time.strftime("ipb_%Y%m%d_%H%M%S.mcap")
        self.output = param("output", default)
        self.prefixes = list(param("prefixes", [self.get_namespace().rstrip("/") + "/", contract.DIAGNOSTICS]))
        # e.g. camera images (~165 MB/s at 60 fps, 1280x720 RGB) unless they are wanted
        self.exclude = set(param("exclude", [""])) - {""}
        period = param("discovery_period", 0.2)
        self.bag = BagWriter(self.output)
        self.subs = {}
        self.create_timer(period, self.discover)
        self.discover()
        self.get_logger().info(f"recording {self.prefixes} to {self.output}")

    def discover(self):
        for topic, types in self.get_topic_names_and_types():
            if (topic in self.subs or topic in self.exclude
                    or not any(topic.startswith(p) for p in self.prefixes)):
                continue
            mtype = types[0]
            # What the publishers offer goes into the bag (a latched topic replays latched).
            offered = [qos.describe(i.qos_profile) for i in self.get_publishers_info_by_topic(topic)]
            self.subs[topic] = self.create_subscription(
                message_class(mtype), topic,
                lambda data, topic=topic, mtype=mtype, offered=offered or None: self.bag.write_raw(
                    topic, mtype, data, time.time_ns(), qos=offered),
                self.qos_for(topic), raw=True)
            self.get_logger().info(f"recording {topic} [{mtype}]")

    def qos_for(self, topic):
        """Latched (reliable, transient-local) publishers get a latched subscription, as in
        rosbag2, so their last value is recorded; everything else best-effort."""
        from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

        infos = self.get_publishers_info_by_topic(topic)
        if infos and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                         and i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos):
            return qos.LATCHED
        return qos.RECORD

    def close(self):
        """Finish the bag (summary and index); called on shutdown."""
        self.bag.close()
        print(f"recorder: wrote {self.bag.count} messages to {self.output}", flush=True)


def main():
    run(RecorderNode)


if __name__ == "__main__":
    main()
