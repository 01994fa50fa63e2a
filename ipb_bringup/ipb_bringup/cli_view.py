"""Play a recorded bag into the viewer (Foxglove WebSocket + the page) with play/pause/rate/seek.

    ipb view REC.mcap [--rate 1] [--port 8765] [--http-port 8766] [--host 127.0.0.1] [--rig thesis]

Open the printed page URL in a browser (its slider, play/pause and rate drive
the playback), or connect Foxglove to the WebSocket.  Topics the bag lacks are
simply not shown.  Ctrl-C stops.
"""
import threading
import time

from ipb_msgs.arguments import number
from ipb_msgs.bag import read_bag
from ipb_msgs.errors import UsageError
from ipb_msgs.rig import load_rig

from .nodes.viewer_node import FACTS, STREAMS
from .viewer.feed import Feed
from .viewer.playback import Playback
from .viewer.scene import BenchGeometry
from .viewer.server import ViewerServer

#: How often the playback loop sends what is due [s] (100 Hz: finer than the 60 Hz scene).
TICK = 0.01


def add_arguments(parser):
    parser.add_argument("bag", help="MCAP bag (ipb bringup --record, ipb simulate, ipb bag import)")
    parser.add_argument("--rate", type=number(0, 1000, low_open=True), default=1.0,
                        help="playback rate (default %(default)s)")
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default %(default)s)")
    parser.add_argument("--port", type=number(0, 65535, integer=True), default=8765,
                        help="Foxglove WebSocket port (default %(default)s)")
    parser.add_argument("--http-port", type=number(0, 65535, integer=True), default=8766,
                        help="page port (default %(default)s)")
    parser.add_argument("--rig", default="thesis", help="rig preset or YAML for the drawn bench (default %(default)s)")
    parser.add_argument("--paused", action="store_true", help="start paused")
    parser.add_argument("--stop-after", type=number(0), default=None, metavar="S",
                        help="exit after S wall seconds (default: run until Ctrl-C)")


class BagPlayer:
    """A bag's viewer messages behind a :class:`Playback`, driven by the page (thread-safe)."""

    def __init__(self, messages, rate=1.0):
        self.messages = messages
        self.playback = Playback([m[0] for m in messages], rate)
        self.lock = threading.Lock()

    def state(self):
        with self.lock:
            p, now = self.playback, time.monotonic()
            return {"start": p.start, "end": p.end, "position": p.position(now), "playing": p.playing,
                    "rate": p.rate}

    def command(self, cmd, value=None):
        with self.lock:
            now = time.monotonic()
            if cmd == "play":
                self.playback.play(now)
            elif cmd == "pause":
                self.playback.pause(now)
            elif cmd == "rate":
                self.playback.set_rate(float(value), now)
            elif cmd == "seek":
                self.playback.seek(float(value), now)
            else:
                raise ValueError(f"unknown playback command {cmd!r}")

    def due(self):
        with self.lock:
            first, stop = self.playback.advance(time.monotonic())
        return self.messages[first:stop]


def load_messages(path):
    """``[(log_time s, topic, message), ...]`` of the viewer's topics in a bag, by log time."""
    topics = [t for t, _ in STREAMS + FACTS]
    data = read_bag(path, topics)
    out = [(t, topic, msg) for topic, msgs in data.items() for t, msg in msgs]
    out.sort(key=lambda m: m[0])
    return out


def main(args):
    """Bad input (bag, rig, rate, a busy port) raises an IpbError/OSError: ipb's one error line."""
    if not args.rate > 0:
        raise UsageError(f"--rate must be positive, got {args.rate}")
    geom = BenchGeometry.from_rig(load_rig(args.rig))
    player = BagPlayer(load_messages(args.bag), args.rate)
    feed = Feed(geom)
    try:
        server = ViewerServer(args.host, args.port, args.http_port, control=player, geometry=geom)
    except RuntimeError as exc:  # the SDK's bind failure (FoxgloveError)
        raise UsageError(f"cannot serve on {args.host}:{args.port}: {exc}") from None
    print(f"ipb view: {len(player.messages)} messages, {player.playback.end - player.playback.start:.2f} s; "
          f"page {server.page_url}  Foxglove ws://{args.host}:{server.port}", flush=True)
    if not args.paused:
        player.command("play")
    deadline = None if args.stop_after is None else time.monotonic() + args.stop_after
    try:
        while deadline is None or time.monotonic() < deadline:
            for t, topic, msg in player.due():
                server.publish(feed.handle(topic, msg, t), log_time_ns=int(t * 1e9))
            server.tick()
            time.sleep(TICK)
    except KeyboardInterrupt:
        pass
    finally:
        server.close()
    return 0
