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

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import Float64

from ipb_msgs import contract, qos
from ipb_msgs.contract import relative
from ipb_msgs.convert import make_joint_state
from ipb_msgs.diagnostics import OK, STALE, WARN, status
from ipb_msgs.node_main import run
from ipb_msgs.ros_params import declarer
from ipb_vision.config import load_config
from ipb_vision.frames import VideoSource, frame_to_image, parse_image_cdr
from ipb_vision.overlay import as_bgr, draw_overlay
from ipb_vision.tracker import BadFrameError, MarkerTracker

LATENCY_TOPIC = contract.VISION_LATENCY
OVERLAY_TOPIC = contract.VISION_OVERLAY


#: Every parameter of the node and what it is (``ros2 param describe``; read-only: read at start).
PARAMETERS = {
    "config": "tracker YAML configuration (empty: the default)",
    "source": "topic (subscribe image_topic) or an OpenCV device or file",
    "image_topic": "sensor_msgs/Image topic with source:=topic",
    "fps": "device/file frame rate [fps]",
    "loop": "a video file starts over at its end",
    "raw_yuyv": "device: read YUYV buffers unconverted",
    "overlay_every": "publish every Nth frame annotated on vision/overlay (0 = none)",
}


class TrackerNode(Node):
    def __init__(self):
        super().__init__("tracker", namespace=contract.NAMESPACE)
        param = declarer(self, PARAMETERS)
        config = param("config", "")
        source = param("source", "topic")
        topic = param("image_topic", relative(contract.CAMERA_IMAGE))
        fps = param("fps", 60.0)
        loop = param("loop", False)  # a video file starts over at its end
        raw_yuyv = param("raw_yuyv", False)  # device: YUYV, converted per window
        self.overlay_every = param("overlay_every", 0)  # 0: no /ipb/vision/overlay
        self.tracker = MarkerTracker(load_config(config or None))
        self.pub = self.create_publisher(JointState, relative(contract.VISION_JOINT_STATES), qos.SENSOR)
        self.pub_latency = self.create_publisher(Float64, relative(LATENCY_TOPIC), qos.SENSOR)
        self.pub_diag = self.create_publisher(DiagnosticArray, contract.DIAGNOSTICS, 10)
        self.pub_overlay = (self.create_publisher(Image, relative(OVERLAY_TOPIC), qos.SENSOR)
                            if self.overlay_every else None)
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
        self.reported = dict(self.counts)
        self.create_timer(10.0, lambda: self.get_logger().info(f"tracker: {self.counts}"))
        self.create_timer(1.0, self.on_diagnostics)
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
        values = dict(self.counts, reacquisitions=self.tracker.reacquisitions)
        array.status = [status(self.get_fully_qualified_name() + ": tracking", level, reason, values)]
        self.pub_diag.publish(array)

    def on_diagnostics(self):
        """Once a second: frames and estimates since the last report (STALE: no frame came)."""
        frames = self.counts["frames"] - self.reported["frames"]
        estimates = self.counts["estimates"] - self.reported["estimates"]
        self.reported = {"frames": self.counts["frames"], "estimates": self.counts["estimates"]}
        level = STALE if frames == 0 else (WARN if estimates < frames else OK)
        message = ("no frame in the last second" if frames == 0
                   else f"{estimates} estimates from {frames} frames")
        array = DiagnosticArray(status=[status(self.get_fully_qualified_name() + ": frames", level, message,
                                               dict(self.counts))])
        array.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(array)


def main():
    run(TrackerNode)


if __name__ == "__main__":
    main()
