"""``ros2 run ipb_bringup viewer``: the bench live in Foxglove and in a self-contained page.

Subscribes to the contract topics (best effort for streams, so a slow viewer
never holds up a publisher; latched QoS for switches and status, so a viewer
started after the graph still gets them), turns each message into channel
payloads with :class:`ipb_bringup.viewer.feed.Feed` and serves them with the
Foxglove SDK's WebSocket server (``host``:``port``, 127.0.0.1:8765) and the page
on ``host``:``http_port`` (8766).  The scene is decimated to ``scene_rate``
(60 Hz); camera frames (the tracker's overlay, or the raw image with
``raw_camera:=true``) to ``image_rate`` (10 Hz), JPEG only while a client
subscribes.

With ``lab`` (default true) the page is also the students' lab panel (``viewer/lab_*.py``,
docs/viewer.md): acting needs the token this node prints at start (``IPB_LAB_TOKEN`` sets it),
recordings and reports go to ``lab_dir``.

The 500 Hz streams (joint states, voltage, the controller's internals) are taken raw by a
:class:`~ipb_msgs.fast_loop.FastLoop` (one thread, one wait set, every queued message per
wake-up, :mod:`ipb_msgs.cdr` decoding) instead of the executor, and a payload is built and
JSON-encoded only for a channel a client subscribes to; the page takes one frame per
``page_rate``.  ``nice`` (default 0) lowers every thread of the viewer when set; it stays 0
because a niced reader of a shared-memory topic delays that topic's real-time writer.
"""
import importlib
import os

from rclpy.node import Node
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import Bool, Float64, String

from ipb_msgs import contract, qos
from ipb_msgs.cdr import JointStateDecoder, decode_float64
from ipb_msgs.fast_loop import FastLoop
from ipb_msgs.node_main import run
from ipb_msgs.realtime import make_nice
from ipb_msgs.rig import load_rig

from ..viewer import feed
from ..viewer.lab_access import LabAccess, new_token
from ..viewer.lab_http import LabRoutes
from ..viewer.lab_jobs import LabJobs
from ..viewer.lab_ros import LabBackend
from ..viewer.scene import BenchGeometry
from ..viewer.server import FOXGLOVE_APP_ORIGINS, ViewerServer



def contract_type(topic, default):
    """The message class the contract names for ``topic`` (``default`` if it names none)."""
    name = next((mtype for t, mtype, _ in contract.TOPICS if t == topic), None)
    if name is None:
        return default
    pkg, _, cls = name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), cls)


def _internals():
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import UInt8

    out = [(feed.DIAGNOSTICS, DiagnosticArray)]
    if feed.CONTROL_LAW_DEMAND:
        out.append((feed.CONTROL_LAW_DEMAND, Float64))
    if feed.CONTROL_ENVELOPE_REASON:
        out.append((feed.CONTROL_ENVELOPE_REASON, UInt8))
    return out


#: Streams taken raw by the fast loop: JointStates and Float64s (decoded with ipb_msgs.cdr).
RAW_JOINTS = tuple(feed.JOINT_TOPICS)
RAW_FLOATS = (contract.MOTOR_VOLTAGE, contract.VISION_LATENCY) + ((feed.CONTROL_LAW_DEMAND,)
                                                                  if feed.CONTROL_LAW_DEMAND else ())
STREAMS = [(t, JointState) for t in RAW_JOINTS] + [(t, Float64) for t in RAW_FLOATS] + \
    [(contract.VISION_OVERLAY, Image)] + [(t, m) for t, m in _internals() if t != feed.CONTROL_LAW_DEMAND]
FACTS = [(contract.LIMIT_LEFT, Bool), (contract.LIMIT_RIGHT, Bool),
         (feed.CONTROL_STATUS, contract_type(feed.CONTROL_STATUS, String)),
         (feed.CALIBRATION_RESULT, String), (feed.CALIBRATION_STATUS, String)]


class ViewerNode(Node):
    def __init__(self):
        super().__init__("viewer")
        host = self.declare_parameter("host", "127.0.0.1").value
        port = self.declare_parameter("port", 8765).value
        http_port = self.declare_parameter("http_port", 8766).value
        rig = self.declare_parameter("rig", "thesis").value
        scene_rate = self.declare_parameter("scene_rate", 60.0).value
        image_rate = self.declare_parameter("image_rate", 10.0).value
        raw_camera = self.declare_parameter("raw_camera", False).value
        lab = self.declare_parameter("lab", True).value
        lab_dir = self.declare_parameter("lab_dir", "ipb_lab").value
        page_rate = self.declare_parameter("page_rate", 60.0).value
        make_nice(self.declare_parameter("nice", 0).value)  # first: the threads started below inherit it
        rig_model = load_rig(rig)
        geom = BenchGeometry.from_rig(rig_model)
        self.feed = feed.Feed(geom, scene_rate, image_rate, page_rate)
        self.loop = FastLoop(self, "viewer-streams")
        ws_origins = self.declare_parameter("ws_origins", list(FOXGLOVE_APP_ORIGINS)).value
        self.server = ViewerServer(host, port, http_port, geometry=geom, ws_origins=[o for o in ws_origins if o])
        self.lab = self.jobs = None
        if lab:
            self.jobs = LabJobs(lab_dir, rig)
            self.lab = LabBackend(self, self.jobs, (rig_model.actuator or {}).get("resistance", 1.0))
            token = os.environ.get("IPB_LAB_TOKEN") or new_token()
            self.server.lab = LabRoutes(LabAccess(token, self.server.page_origins), self.lab, self.jobs)
            print(f"viewer: the lab panel acts with this token: {self.server.page_url}?token={token}", flush=True)
        streams = STREAMS + ([(contract.CAMERA_IMAGE, Image)] if raw_camera else [])
        slow = [(t, m) for t, m in streams if t not in RAW_JOINTS + RAW_FLOATS]  # the executor's
        for topics, profile in ((slow, qos.SENSOR), (FACTS, qos.LATCHED)):
            for topic, mtype in topics:
                self.create_subscription(mtype, topic, self.loop.locked(lambda m, t=topic: self.on_message(t, m)),
                                         profile)
        for topic in RAW_JOINTS:
            decode = JointStateDecoder().decode
            self.loop.subscribe(JointState, topic, lambda data, t=topic, d=decode: self.on_joint(t, *d(data)),
                                qos.SENSOR)
        for topic in RAW_FLOATS:
            self.loop.subscribe(Float64, topic, lambda data, t=topic: self.on_float(t, decode_float64(data)),
                                qos.SENSOR)
        self.loop.timer(1.0 / page_rate, self.flush_page)
        self.create_timer(0.25, self.loop.locked(self.server.tick))
        self.loop.start()
        self.get_logger().info(f"viewer: Foxglove ws://{host}:{self.server.port}, page {self.server.page_url}")

    def flush_page(self):
        if self.server.wants(feed.PAGE):  # the last sample of a burst, for an open page
            self.server.publish(self.feed.page_flush())

    def on_joint(self, topic, t, position, velocity):
        if self.lab is not None and topic == contract.JOINT_STATES:
            self.lab.on_state(t, position[0], position[1])
        items = self.feed.joint(topic, t, position, velocity, self.server.wants)
        if items:
            self.server.publish(items, log_time_ns=self.get_clock().now().nanoseconds)

    def on_float(self, topic, value):
        if topic == contract.MOTOR_VOLTAGE:
            if self.lab is not None:
                self.lab.on_voltage(value)
            now = self.get_clock().now().nanoseconds
            return self.server.publish(self.feed.voltage(value, now * 1e-9, self.server.wants), log_time_ns=now)
        if self.server.wants(topic):
            self.on_message(topic, Float64(data=value))

    def on_message(self, topic, msg):
        now = self.get_clock().now().nanoseconds
        self.server.publish(self.feed.handle(topic, msg, now * 1e-9), log_time_ns=now)

    def close(self):
        """Stop both servers and the lab's children (called by ipb_msgs.node_main before the node goes)."""
        self.loop.stop()
        self.server.close()
        if self.jobs is not None:
            self.jobs.close()
            self.lab.close()


def main():
    run(ViewerNode)


if __name__ == "__main__":
    main()
