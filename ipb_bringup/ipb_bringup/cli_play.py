"""Replay a bag into the running graph with its original timing (``ros2 bag play``).

``ipb bag play REC.mcap [--rate R] [--topics T ...]`` publishes every message
(raw CDR, contents untouched: stamps stay the recorded ones) at its recorded
log time scaled by ``1/R``, streaming from the file so image bags need not fit
in memory.  Waits ``--delay`` seconds first so subscribers can match.
"""
import time

from ipb_msgs import bag, contract
from ipb_msgs.dds import apply_loopback_env
from ipb_msgs.errors import UsageError


def add_arguments(parser):
    parser.add_argument("bag", help="MCAP bag to play")
    parser.add_argument("--rate", type=float, default=1.0, help="speed factor (default %(default)s)")
    parser.add_argument("--topics", nargs="*", default=None, help="only these topics (default all)")
    parser.add_argument("--delay", type=float, default=1.0,
                        help="seconds to wait before the first message, for discovery (default %(default)s)")
    parser.add_argument("--wait-for-subscribers", type=int, default=0, metavar="N",
                        help="before playing, wait (up to 30 s) until every topic has N subscribers")
    parser.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: inherited)")


def qos_for(topic, msg_type):
    from ipb_msgs import qos

    if topic in (contract.LIMIT_LEFT, contract.LIMIT_RIGHT):
        return qos.LATCHED
    if msg_type in ("sensor_msgs/msg/JointState", "sensor_msgs/msg/Image"):
        return qos.SENSOR
    return qos.COMMAND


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

    from .nodes.recorder_node import message_class

    rclpy.init()
    node = rclpy.create_node("ipb_bag_play")
    pubs = {topic: node.create_publisher(message_class(mtype), topic, qos_for(topic, mtype))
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
