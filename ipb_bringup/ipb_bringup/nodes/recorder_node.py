"""``ros2 run ipb_bringup recorder``: record the /ipb/** topics to MCAP.

Writes what rosbag2 writes (profile ros2, full ros2msg schemas, raw CDR),
discovering new topics once per ``discovery_period``.  Parameters: ``output``
(default ``ipb_<date>_<time>.mcap``), ``prefixes`` (default ``["/ipb/"]``),
``exclude`` (topics not to record), ``stats_file`` (per-topic counts as JSON
at exit, for ``ipb bringup``'s delivery summary).  Topics whose publishers
are all reliable are recorded reliably (nothing dropped between them and
the bag); best-effort sensor streams get a 10 000-message queue, and what
they still lose is counted by comparing with their publishers' counts.
"""
import collections
import importlib
import json
import time

from rclpy.node import Node

from ipb_msgs.bag import BagWriter
from ipb_msgs import qos
from ipb_msgs.fast_loop import FastLoop
from ipb_msgs.node_main import run


def message_class(type_name):
    """``pkg/msg/Name`` -> the generated Python message class."""
    pkg, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


class RecorderNode(Node):
    """Subscribes (raw) to every matching topic and appends to one bag."""

    def __init__(self):
        super().__init__("recorder")
        default = time.strftime("ipb_%Y%m%d_%H%M%S.mcap")
        self.output = self.declare_parameter("output", default).value
        self.prefixes = list(self.declare_parameter("prefixes", ["/ipb/"]).value)
        # e.g. camera images (~165 MB/s at 60 fps, 1280x720 RGB) unless they are wanted
        self.exclude = set(self.declare_parameter("exclude", [""]).value) - {""}
        period = self.declare_parameter("discovery_period", 0.2).value
        self.stats_file = self.declare_parameter("stats_file", "").value
        self.bag = BagWriter(self.output)
        self.subs = {}
        self.counts = collections.Counter()
        self.reliable = set()
        # the subscriptions are served by a wait-set thread on raw bytes (ipb_msgs.fast_loop);
        # discovery stays on the executor
        self.fast = FastLoop(self, "ipb-recorder-loop").start()
        self.create_timer(period, self.discover)
        self.discover()
        self.get_logger().info(f"recording {self.prefixes} to {self.output}")

    def discover(self):
        for topic, types in self.get_topic_names_and_types():
            if (topic in self.subs or topic in self.exclude
                    or not any(topic.startswith(p) for p in self.prefixes)):
                continue
            if not self.get_publishers_info_by_topic(topic):
                continue  # only subscribers so far: their QoS says nothing of the publishers'
            mtype = types[0]
            self.subs[topic] = self.fast.subscribe(
                message_class(mtype), topic,
                lambda data, topic=topic, mtype=mtype: self.write(topic, mtype, data),
                self.qos_for(topic))
            self.get_logger().info(f"recording {topic} [{mtype}]")

    def write(self, topic, mtype, data):
        self.counts[topic] += 1
        self.bag.write_raw(topic, mtype, data, time.time_ns())

    def qos_for(self, topic):
        """Latched (reliable, transient-local) publishers get a latched subscription, as in
        rosbag2, so their last value is recorded; reliable ones a reliable subscription;
        anything with a best-effort publisher best-effort (reliable would not match it)."""
        from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

        infos = self.get_publishers_info_by_topic(topic)
        reliable = bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
        if reliable:
            self.reliable.add(topic)
        if reliable and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos):
            return qos.LATCHED
        return qos.RECORD_RELIABLE if reliable else qos.RECORD

    def close(self):
        """Finish the bag (summary and index); called on shutdown."""
        self.fast.stop()
        self.bag.close()
        print(f"recorder: wrote {self.bag.count} messages to {self.output}", flush=True)
        if self.stats_file:
            with open(self.stats_file, "w") as f:
                json.dump({"topics": dict(self.counts), "reliable": sorted(self.reliable)}, f)


def main():
    run(RecorderNode)


if __name__ == "__main__":
    main()
