"""Replay a bag into the running graph with its original timing (``ros2 bag play``).

``ipb bag play REC.mcap [--rate R] [--topics T ...]`` publishes every message
(raw CDR, contents untouched: stamps stay the recorded ones) at its recorded
log time scaled by ``1/R``, streaming from the file so image bags need not fit
in memory.  Waits ``--delay`` seconds first so subscribers can match.
"""
import time

from ipb_msgs import bag
from ipb_msgs.arguments import domain_id, number
from ipb_msgs.dds import apply_loopback_env
from ipb_msgs.errors import UsageError


def add_arguments(parser):
    parser.add_argument("bag", help="MCAP bag (file or rosbag2 directory) to play")
    parser.add_argument("--rate", type=number(0, 1000, low_open=True), default=1.0,
                        help="speed factor (default %(default)s)")
    parser.add_argument("--topics", nargs="*", default=None, help="only these topics (default all)")
    parser.add_argument("--delay", type=number(0, 3600), default=1.0,
                        help="seconds to wait before the first message, for discovery (default %(default)s)")
    parser.add_argument("--wait-for-subscribers", type=number(0, 1000, integer=True), default=0, metavar="N",
                        help="before playing, wait (up to 30 s) until every topic has N subscribers")
    parser.add_argument("--domain-id", type=domain_id, default=None, help="ROS_DOMAIN_ID (default: inherited)")


def main(args):
    if not args.rate > 0:
        raise UsageError("--rate must be positive")
    counts = bag.topics(args.bag)
    wanted = set(counts) if args.topics is None else set(args.topics)
    total = sum(n for t, n in counts.items() if t in wanted)
    if total == 0:
        raise UsageError(f"no messages on {sorted(wanted)} in {args.bag}")
    apply_loopback_env(args.domain_id)
    import rclpy

    from ipb_msgs import qos
    from ipb_msgs.msgdef import message_class

    offered = bag.topic_qos(args.bag)
    rclpy.init()
    node = rclpy.create_node("ipb_bag_play")
    # Each topic with the QoS its publishers offered when recorded: a latched topic replays latched.
    pubs = {topic: node.create_publisher(message_class(mtype), topic, qos.for_replay(offered.get(topic)))
            for topic, mtype in bag.topic_types(args.bag).items() if topic in wanted}
    deadline = time.monotonic() + 30.0
    while args.wait_for_subscribers and time.monotonic() < deadline and any(
            p.get_subscription_count() < args.wait_for_subscribers for p in pubs.values()):
        time.sleep(0.05)
    played, first, start, last_report = 0, None, None, 0.0
    try:
        for topic, mtype, log_ns, data in bag.iter_raw(args.bag):
            if topic not in wanted:
                continue
            if first is None:
                first, start = log_ns, time.monotonic() + args.delay
            wait = start + (log_ns - first) * 1e-9 / args.rate - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            pubs[topic].publish(bytes(data))
            played += 1
            if time.monotonic() - last_report > 1.0:
                last_report = time.monotonic()
                print(f"played {played}/{total} messages, bag time {(log_ns - first) * 1e-9:.1f} s",
                      flush=True)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    print(f"played {played}/{total} messages from {args.bag}")
    return 0
