"""``ros2 run ipb_bringup recorder``: record the /ipb/** topics to MCAP.

Writes what rosbag2 writes (profile ros2, full ros2msg schemas, raw CDR),
discovering new topics once per ``discovery_period``.  Parameters: ``output``
(default ``ipb_<date>_<time>.mcap``), ``prefixes`` (default: the node's namespace and
/diagnostics, ``["/ipb/", "/diagnostics"]``), ``exclude`` (topics not to record),
``stats_file`` (per-topic counts as JSON at exit, for ``ipb bringup``'s delivery
summary; with ``stats_period`` > 0 also rewritten every that many seconds while it records,
for the lab panel's live counts).  Topics whose publishers are all reliable are recorded reliably
(nothing dropped between them and the bag); best-effort sensor streams get a
10 000-message queue, and what they still lose is counted by comparing with
their publishers' counts.  On a stop request the queues are emptied into the bag
before the node shuts down.  Each topic's offered QoS goes into the bag.
"""
import collections
import json
import os
import time

from rclpy.node import Node

from ipb_msgs.bag import BagWriter
from ipb_msgs import contract, qos
from ipb_msgs.fast_loop import FastLoop
from ipb_msgs.node_main import run
from ipb_msgs.ros_params import declarer


from ipb_msgs.msgdef import message_class


#: Every parameter of the node and what it is (``ros2 param describe``; read-only: read at start).
PARAMETERS = {
    "output": "bag file to write (MCAP, overwritten)",
    "prefixes": "record topics starting with these (default: the node's namespace/ and /diagnostics)",
    "exclude": "topics not to record",
    "discovery_period": "how often new topics are looked for [s]",
    "stats_file": "write per-topic message counts here as JSON at exit ('' = none)",
    "stats_period": "also rewrite stats_file every this many seconds while recording [s] (0 = only at exit)",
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
        self.stats_file = param("stats_file", "")
        stats_period = param("stats_period", 0.0)
        folder = os.path.dirname(os.path.abspath(self.output))
        os.makedirs(folder, exist_ok=True)  # ros2 launch's default out/ need not exist yet
        self.bag = BagWriter(self.output)
        self.subs = {}
        self.counts = collections.Counter()
        self.reliable = set()
        # the subscriptions are served by a wait-set thread on raw bytes (ipb_msgs.fast_loop);
        # discovery stays on the executor
        self.fast = FastLoop(self, "ipb-recorder-loop").start()
        self.create_timer(period, self.discover)
        if self.stats_file and stats_period > 0:
            self.create_timer(stats_period, self.write_stats)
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
            # What the publishers offer goes into the bag (a latched topic replays latched).
            offered = [qos.describe(i.qos_profile) for i in self.get_publishers_info_by_topic(topic)]
            self.subs[topic] = self.fast.subscribe(
                message_class(mtype), topic,
                lambda data, topic=topic, mtype=mtype, offered=offered or None: self.write(
                    topic, mtype, data, offered),
                self.qos_for(topic))
            self.get_logger().info(f"recording {topic} [{mtype}]")

    def write(self, topic, mtype, data, offered=None):
        self.counts[topic] += 1
        self.bag.write_raw(topic, mtype, data, time.time_ns(), qos=offered)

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

    def on_stop(self):
        """Before the context goes down: what is still queued goes into the bag."""
        taken = self.fast.drain()
        if taken:
            self.get_logger().info(f"took {taken} queued messages before stopping")

    def close(self):
        """Finish the bag (summary and index); called on shutdown."""
        self.fast.stop()
        self.bag.close()
        print(f"recorder: wrote {self.bag.count} messages to {self.output}", flush=True)
        if self.stats_file:
            self.write_stats()

    def write_stats(self):
        """The per-topic counts so far to ``stats_file`` (replaced whole: a reader never sees half)."""
        with self.fast.lock:
            counts = dict(self.counts)
        partial = f"{self.stats_file}.partial"
        with open(partial, "w") as f:
            json.dump({"topics": counts, "reliable": sorted(self.reliable)}, f)
        os.replace(partial, self.stats_file)


def main():
    run(RecorderNode)


if __name__ == "__main__":
    main()
