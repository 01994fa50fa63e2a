"""``ros2 run ipb_sim camera``: the synthetic camera, /ipb/sim/true_joint_states -> Image at 60 fps.

Frames are taken on the grid k/fps of the plant's stamps (so the camera keeps
up with a sped-up simulation), stamped with the capture time (middle of the
exposure) and show the state at capture time minus ``lag`` [s] (injected
latency, default 0).  Frames it cannot render in time are dropped, not queued;
frames whose instant falls in a gap of the true-state stream longer than
``max_state_gap`` [s] are skipped rather than showing an interpolated state.
``encoding`` ``yuv422_yuy2`` publishes YUYV 4:2:2 as a UVC camera (the ZED 2)
delivers it: 1.8 MB per 1280x720 frame instead of 2.7 MB in ``bgr8``.
"""
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import Image, JointState

from ipb_msgs import contract, qos
from ipb_msgs.convert import joint_state_to_arrays
from ipb_msgs.node_main import run
from ipb_msgs.ros_params import declarer
from ipb_sim.camera.image_msg import YUYV, bgr_to_yuyv, frame_to_image
from ipb_sim.camera.model import load_setup
from ipb_sim.camera.render import BenchRenderer
from ipb_sim.camera.timing import FrameClock, StateHistory

IMAGE_TOPIC = contract.relative(contract.CAMERA_IMAGE)


#: Every parameter of the node and what it is (``ros2 param describe``; read-only: read at start).
PARAMETERS = {
    "config": "camera setup YAML (empty: the default)",
    "fps": "frame rate [fps]",
    "lag": "injected latency: a frame shows the state this much earlier [s]",
    "exposure": "exposure time (motion blur) [s]",
    "noise_sigma": "pixel noise standard deviation [grey levels]",
    "lighting_drift": "slow lighting change amplitude",
    "readout_time": "rolling-shutter readout time [s]",
    "seed": "noise RNG seed",
    "image_topic": "topic the frames are published on",
    "max_state_gap": "skip a frame whose instant falls in a true-state gap longer than this [s]",
    "encoding": "bgr8 or yuv422_yuy2",
}


class CameraNode(Node):
    """Wiring of :class:`BenchRenderer` to the simulator's ground truth."""

    def __init__(self):
        super().__init__("camera", namespace=contract.NAMESPACE)
        param = declarer(self, PARAMETERS)
        config = param("config", "")
        fps = param("fps", 60.0)
        lag = param("lag", 0.0)
        exposure = param("exposure", 0.008)
        noise = param("noise_sigma", 2.0)
        drift = param("lighting_drift", 0.0)
        readout = param("readout_time", 0.0)
        seed = param("seed", 0)
        topic = param("image_topic", IMAGE_TOPIC)
        self.max_gap = param("max_state_gap", 0.02)
        self.encoding = param("encoding", "bgr8")
        if self.encoding not in ("bgr8", YUYV):
            raise ValueError(f"camera: encoding must be bgr8 or {YUYV}, got {self.encoding!r}")
        self.renderer = BenchRenderer(load_setup(config or None), exposure=exposure, noise_sigma=noise,
                                      lighting_drift=drift, seed=seed, readout_time=readout)
        self.frame = np.empty(self.renderer.shape, np.uint8)
        self.yuyv = np.empty(self.renderer.shape[:2] + (2,), np.uint8) if self.encoding == YUYV else None
        self.clock = FrameClock(fps, lag)
        self.history = StateHistory(horizon=max(1.0, 2.0 * lag + 0.5))
        self.pub = self.create_publisher(Image, topic, qos.SENSOR)
        self.create_subscription(JointState, contract.relative(contract.SIM_TRUE_JOINT_STATES), self.on_state, qos.SENSOR)
        self.published = 0
        self.skipped = 0
        self.create_timer(10.0, self.report)
        self.get_logger().info(f"camera: {fps:g} fps on {topic}, injected lag {lag * 1e3:g} ms")

    def report(self):
        self.get_logger().info(f"camera: {self.published} frames published, {self.clock.dropped} dropped "
                               f"(rendering could not keep up), {self.skipped} skipped (no true state)")

    def on_state(self, msg):
        t, pos, vel = joint_state_to_arrays(msg)
        self.history.append(t, [pos[0], pos[1], vel[0], vel[1]])
        t_capture = self.clock.due(t)
        if t_capture is None:
            return
        state = self.history.at(self.clock.shown_time(t_capture), max_gap=self.max_gap)
        if state is None:  # not yet `lag` seconds of history, or true states were lost there
            self.skipped += 1
            return
        state[2:] = [0.0 if v != v else v for v in state[2:]]  # no velocity -> no blur
        frame, _ = self.renderer.render(state, t=t_capture, out=self.frame)
        if self.yuyv is not None:
            frame = bgr_to_yuyv(frame, out=self.yuyv)
        self.pub.publish(frame_to_image(frame, t_capture, encoding=self.encoding))
        self.published += 1


def main():
    run(CameraNode)


if __name__ == "__main__":
    main()
