"""``ros2 run ipb_vision tracker``: camera frames -> /ipb/vision/joint_states.

Source ``topic`` subscribes a sensor_msgs/Image topic; any other ``source`` is
an OpenCV VideoCapture device or file (ZED side-by-side -> left image), read
in a capture thread of this process that grabs, tracks and publishes each
frame itself: no image crosses DDS and the executor is not in the path, so
capture -> publish is grab + track + publish.  A file plays at its own frame
rate (``loop`` true: over and over).  ``raw_yuyv`` true reads a device's YUYV
buffers unconverted (the ZED 2's UVC format): the tracker converts only its
windows to colour.
Estimates are stamped with the frame's capture time; /ipb/vision/latency is
publish time minus capture time [s]; a lost marker or bad frame publishes no
estimate and a diagnostic on /diagnostics; so does a re-acquisition (the tracked
coupler left the track line: a swap or a wrong blob), with the running count
``reacquisitions`` among the status values.  ``overlay_every`` N > 0 publishes
every Nth frame annotated (windows, centroids, estimate) on /ipb/vision/overlay.
"""
import threading

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import Float64

from ipb_msgs import contract, qos
from ipb_msgs.convert import make_joint_state
from ipb_msgs.node_main import run
from ipb_vision.config import load_config
from ipb_vision.frames import VideoSource, frame_to_image, parse_image_cdr
from ipb_vision.overlay import as_bgr, draw_overlay
from ipb_vision.tracker import BadFrameError, MarkerTracker

LATENCY_TOPIC = "/ipb/vision/latency"
OVERLAY_TOPIC = "/ipb/vision/overlay"


class TrackerNode(Node):
    def __init__(self):
        super().__init__("tracker")
        config = self.declare_parameter("config", "").value
        source = self.declare_parameter("source", "topic").value
        topic = self.declare_parameter("image_topic", "/ipb/camera/image_raw").value
        fps = self.declare_parameter("fps", 60.0).value
        loop = self.declare_parameter("loop", False).value  # a video file starts over at its end
        raw_yuyv = self.declare_parameter("raw_yuyv", False).value  # device: YUYV, converted per window
        self.overlay_every = self.declare_parameter("overlay_every", 0).value  # 0: no /ipb/vision/overlay
        self.tracker = MarkerTracker(load_config(config or None))
        self.pub = self.create_publisher(JointState, contract.VISION_JOINT_STATES, qos.SENSOR)
        self.pub_latency = self.create_publisher(Float64, LATENCY_TOPIC, qos.SENSOR)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.pub_overlay = self.create_publisher(Image, OVERLAY_TOPIC, qos.SENSOR) if self.overlay_every else None
        if source == "topic":
            # raw: the pixels are used in place in the serialised message (no Python Image built).
            self.create_subscription(Image, topic, self.on_image, qos.SENSOR, raw=True)
        else:
            self.video = VideoSource(source, self.tracker.cfg.width, self.tracker.cfg.height, fps,
                                     realtime=True, loop=loop, raw_yuyv=raw_yuyv)
            self.stopping = threading.Event()
            self.capture = threading.Thread(target=self.capture_loop, name="capture", daemon=True)
            self.capture.start()
        self.counts = {"frames": 0, "estimates": 0}
        self.create_timer(10.0, lambda: self.get_logger().info(f"tracker: {self.counts}"))
        self.get_logger().info(f"tracker: source {topic if source == 'topic' else source}")

    def on_image(self, data):
        try:
            frame, encoding, stamp = parse_image_cdr(data)
        except BadFrameError as exc:
            return self.diagnose(f"bad frame: {exc}", DiagnosticStatus.ERROR)
        self.track(frame, encoding, stamp)

    def capture_loop(self):
        try:
            while not self.stopping.is_set():
                frame, stamp = self.video.read()
                if frame is None:
                    return self.get_logger().info(f"tracker: end of video; {self.counts}")
                self.track(frame, self.video.encoding, stamp)
        except Exception:
            if self.context.ok():  # else: shutdown raced a publish, a clean stop
                raise

    def close(self):
        """Stop the capture thread (called by ipb_msgs.node_main before the node is destroyed)."""
        if hasattr(self, "capture"):
            self.stopping.set()
            self.capture.join(timeout=2.0)
            self.video.close()

    def track(self, frame, encoding, stamp):
        res = self.tracker.process(frame, encoding, stamp)
        self.counts["frames"] += 1
        if res.reacquired:  # a swap or a wrong blob: the markers were searched for again (issue 15)
            self.diagnose(f"re-acquired: {res.reacquired}", DiagnosticStatus.WARN)
        if self.pub_overlay is not None and self.counts["frames"] % self.overlay_every == 0 \
                and not res.reason.startswith("bad frame"):
            overlay = draw_overlay(as_bgr(frame, encoding), res, self.tracker.cfg.roi_size)
            self.pub_overlay.publish(frame_to_image(overlay, stamp))
        if not res.ok:
            level = DiagnosticStatus.ERROR if res.reason.startswith("bad frame") else DiagnosticStatus.WARN
            return self.diagnose(res.reason, level)
        self.pub.publish(make_joint_state(stamp, [res.x, res.theta]))
        self.counts["estimates"] += 1
        self.pub_latency.publish(Float64(data=self.get_clock().now().nanoseconds * 1e-9 - stamp))

    def diagnose(self, reason, level):
        key = reason.split(":")[0]
        self.counts[key] = self.counts.get(key, 0) + 1
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        values = [KeyValue(key=k, value=str(v)) for k, v in self.counts.items()]
        values.append(KeyValue(key="reacquisitions", value=str(self.tracker.reacquisitions)))
        array.status = [DiagnosticStatus(level=level, name="ipb_vision/tracker", message=reason, values=values)]
        self.pub_diag.publish(array)


def main():
    run(TrackerNode)


if __name__ == "__main__":
    main()
