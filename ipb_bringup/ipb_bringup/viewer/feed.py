"""Contract messages -> viewer payloads (pure: no rclpy, no SDK).

:class:`Feed` takes a message of any viewer topic, as rclpy delivers it or as
``ipb_msgs.bag`` decodes it from a bag (both have the same fields), and
returns ``(channel, payload)`` pairs: JSON-ready dicts for the plot channels,
``("scene", (entities, transform))`` at most ``scene_rate`` times a second of
stamp time, ``("image", (bgr ndarray, stamp))`` at most ``image_rate``.
Nothing here blocks or allocates per message beyond the payload dicts.

The live viewer decodes its 500 Hz streams from raw CDR itself and calls
:meth:`Feed.joint` / :meth:`Feed.voltage` with ``wants`` (has a client
subscribed to this channel?), so a channel nobody watches costs no payload and
no JSON encoding.  The page does not take the 500 Hz channels: it takes
``/ipb/viewer/page``, one message per frame (``page_rate``, 60 Hz of stamp time,
plus :meth:`Feed.page_flush` for the last sample of a burst).
"""
import json
import math

import numpy as np

from ipb_control import envelope as env
from ipb_msgs import contract

from .decimate import Decimator
from .scene import scene

#: Topics the controller and calibration nodes publish (ipb_control).  The status is JSON in a
#: std_msgs/String or a diagnostic_msgs/DiagnosticStatus with key/values (issue 12's typed form).
CONTROL_STATUS = getattr(contract, "CONTROL_STATUS", "/ipb/control/status")
#: Typed controller internals, served when the contract has them (issue 12).
CONTROL_LAW_DEMAND = getattr(contract, "CONTROL_LAW_DEMAND", None)
CONTROL_ENVELOPE_REASON = getattr(contract, "CONTROL_ENVELOPE_REASON", None)
CONTROL_STATE_ESTIMATE = getattr(contract, "CONTROL_STATE_ESTIMATE", None)
ENVELOPE_REASONS = getattr(contract, "ENVELOPE_REASONS", ())
DIAGNOSTICS = getattr(contract, "DIAGNOSTICS", "/diagnostics")
CALIBRATION_RESULT = "/ipb/calibration/result"
CALIBRATION_STATUS = "/ipb/calibration/status"
#: Channels the viewer adds (computed here).
VISION_ERROR = "/ipb/viewer/vision_error"
SCENE = "/ipb/viewer/scene"
#: What the page draws, once per frame: the latest measured x, theta and voltage (``page_rate``).
PAGE = "/ipb/viewer/page"
TF = "/tf"
IMAGE = "/ipb/viewer/camera/compressed"

JOINT_TOPICS = {contract.JOINT_STATES: "measured", contract.SIM_TRUE_JOINT_STATES: "sim truth",
                contract.VISION_JOINT_STATES: "vision"}
if CONTROL_STATE_ESTIMATE:
    JOINT_TOPICS[CONTROL_STATE_ESTIMATE] = "controller estimate"

#: What the safety reasons of ipb_control's envelope mean, for people.
REASON_WORDS = {
    env.OK: "running, inside the safety envelope",
    env.SATURATED: "running, voltage at its limit",
    env.NONFINITE: "the law gave a non-finite voltage: 0 V",
    env.STALE: "no fresh measurement: holding 0 V",
    env.DEVIATION: "pendulum too far from the setpoint: cut off",
    env.LIMIT_LEFT: "left limit switch hit: stopped",
    env.LIMIT_RIGHT: "right limit switch hit: stopped",
    env.SOFT_LIMIT: "cart past the soft track limit: stopped",
    "disarmed": "disarmed by the operator: 0 V until armed again",
}


def stamp_seconds(msg):
    """``header.stamp`` of a message [s]."""
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _ts(t):
    sec = math.floor(t)
    return {"sec": int(sec), "nsec": int(round((t - sec) * 1e9)) % 1_000_000_000}


def status_words(status):
    """One sentence for a controller status dict (law, safety state, latched trip)."""
    reason = str(status.get("reason", "?"))
    head = reason.split(":")[0].strip()
    words = REASON_WORDS.get(head, reason)
    text = f"law {status.get('controller', '?')}: {words}"
    if status.get("latched") not in (None, False, "", "None", "none", "False", "false"):
        text += f" - TRIP LATCHED ({reason}); reset the controller to run again"
    if status.get("error"):
        text += f" - law error: {status['error']}"
    return text


def image_to_bgr(msg):
    """A sensor_msgs/Image (bgr8, rgb8, yuv422_yuy2, mono8) as an (H, W, 3) BGR array, or None."""
    import cv2

    data = np.frombuffer(bytes(msg.data), np.uint8)
    h, w = int(msg.height), int(msg.width)
    try:
        if msg.encoding in ("bgr8", "rgb8"):
            img = data.reshape(h, int(msg.step) // 3 if msg.step else w, 3)[:, :w]
            return img if msg.encoding == "bgr8" else np.ascontiguousarray(img[:, :, ::-1])
        if msg.encoding == "yuv422_yuy2":
            return cv2.cvtColor(data.reshape(h, w, 2), cv2.COLOR_YUV2BGR_YUYV)
        if msg.encoding == "mono8":
            return cv2.cvtColor(data.reshape(h, w), cv2.COLOR_GRAY2BGR)
    except ValueError:  # size does not match the header
        return None
    return None


def _level(level):
    return level[0] if isinstance(level, (bytes, bytearray)) else int(level)


def _status_dict(msg):
    """A status as a dict: a DiagnosticStatus's key/values, or the JSON object in a String."""
    if hasattr(msg, "values"):
        data = {kv.key: kv.value for kv in msg.values}
        data.setdefault("reason", msg.message)
        data["level"] = _level(msg.level)
        return data
    data = json.loads(msg.data)
    return data if isinstance(data, dict) else {"value": data}


class Feed:
    """Turn contract messages into viewer payloads.

    Parameters
    ----------
    geom : ipb_bringup.viewer.scene.BenchGeometry
    scene_rate : float
        Highest scene rate [Hz of stamp time].
    image_rate : float
        Highest camera image rate [Hz].
    """

    def __init__(self, geom, scene_rate=60.0, image_rate=10.0, page_rate=60.0):
        self.geom = geom
        self._scene = Decimator(scene_rate)
        self._page = Decimator(page_rate)
        self._page_pending = False  # a measured sample came that no page frame carried yet
        self._voltage = None
        self._image = Decimator(image_rate)
        self._limits = {contract.LIMIT_LEFT: False, contract.LIMIT_RIGHT: False}
        self._encoder = None  # last measured (t, x, theta), for the vision error
        self._overlay_seen = False
        self.counts = {}

    def handle(self, topic, msg, log_time=None):
        """``[(channel, payload), ...]`` for one message; unknown topics and malformed messages give []."""
        self.counts[topic] = self.counts.get(topic, 0) + 1
        try:
            return self._handle(topic, msg, log_time)
        except (AttributeError, IndexError, KeyError, TypeError, ValueError):
            self.counts["malformed"] = self.counts.get("malformed", 0) + 1
            return []

    def _handle(self, topic, msg, log_time):
        if topic in JOINT_TOPICS:
            return self._joint_state(topic, msg)
        if topic == contract.MOTOR_VOLTAGE:
            return self.voltage(float(msg.data), log_time if log_time is not None else 0.0)
        if topic in self._limits:
            self._limits[topic] = bool(msg.data)
            return [(topic, {"pressed": bool(msg.data)})]
        if topic in (CONTROL_STATUS, CALIBRATION_RESULT, CALIBRATION_STATUS):
            data = _status_dict(msg)
            if topic == CONTROL_STATUS:
                data["words"] = status_words(data)
            return [(topic, data)]
        if topic == CONTROL_LAW_DEMAND:
            return [(topic, {"timestamp": _ts(log_time or 0.0), "law_demand": float(msg.data)})]
        if topic == CONTROL_ENVELOPE_REASON:
            code = int(msg.data)
            name = ENVELOPE_REASONS[code] if code < len(ENVELOPE_REASONS) else str(code)
            return [(topic, {"timestamp": _ts(log_time or 0.0), "code": code, "reason": name})]
        if topic == DIAGNOSTICS:
            return [(topic, {"status": [{"name": st.name, "level": _level(st.level), "message": st.message,
                                         "values": {kv.key: kv.value for kv in st.values}} for st in msg.status]})]
        if topic == contract.VISION_LATENCY:
            return [(topic, {"latency_s": float(msg.data)})]
        if topic in (contract.VISION_OVERLAY, contract.CAMERA_IMAGE):
            return self._image_msg(topic, msg)
        return []

    def _joint_state(self, topic, msg):
        index = {n: i for i, n in enumerate(msg.name)}
        i, j = index[contract.CART], index[contract.PENDULUM]
        vel = list(msg.velocity)
        velocity = (float(vel[i]), float(vel[j])) if len(vel) == len(msg.name) else None
        return self.joint(topic, stamp_seconds(msg), (float(msg.position[i]), float(msg.position[j])), velocity)

    def voltage(self, volts, log_time, wants=None):
        """Payloads of one motor command ``volts`` [V] received at ``log_time`` [s]."""
        self._voltage = volts
        if wants is not None and not wants(contract.MOTOR_VOLTAGE):
            return []
        return [(contract.MOTOR_VOLTAGE, {"timestamp": _ts(log_time), "voltage": volts})]

    def joint(self, topic, t, position, velocity=None, wants=None):
        """Payloads of one joint sample stamped ``t`` [s]: ``position`` (x [m], theta [rad]) and
        ``velocity`` (x_dot [m/s], theta_dot [rad/s]; None or NaNs: the message had none).

        ``wants(channel)``: False skips that channel's payload (nobody subscribed); None: all.
        """
        want = (lambda _channel: True) if wants is None else wants
        x, theta = float(position[0]), float(position[1])
        out = []
        if want(topic):
            rates = [None, None] if velocity is None else [None if v != v else float(v) for v in velocity]
            out.append((topic, {"timestamp": _ts(t), "x": x, "theta": theta, "theta_deg": math.degrees(theta),
                                "x_dot": rates[0], "theta_dot": rates[1], "source": JOINT_TOPICS[topic]}))
        if topic == contract.JOINT_STATES:
            self._encoder = (t, x, theta)
            self._page_pending = True
            if want(PAGE) and self._page.due(t):
                out += self.page_flush()
            if self._scene.due(t) and (want(SCENE) or want(TF)):
                out.append((SCENE, (t, scene(self.geom, x, theta, self._limits[contract.LIMIT_LEFT],
                                              self._limits[contract.LIMIT_RIGHT]))))
        elif topic == contract.VISION_JOINT_STATES and self._encoder is not None and want(VISION_ERROR):
            te, xe, the = self._encoder
            out.append((VISION_ERROR, {"timestamp": _ts(t), "x_error": x - xe,
                                       "theta_error_deg": math.degrees(math.remainder(theta - the, 2 * math.pi)),
                                       "encoder_age_s": t - te}))
        return out

    def page_flush(self):
        """The page's frame of the latest measured sample and voltage, if no frame carried it yet."""
        if not self._page_pending:
            return []
        self._page_pending = False
        t, x, theta = self._encoder
        return [(PAGE, {"timestamp": _ts(t), "x": x, "theta": theta, "theta_deg": math.degrees(theta),
                        "voltage": self._voltage})]

    def _image_msg(self, topic, msg):
        if topic == contract.VISION_OVERLAY:
            self._overlay_seen = True
        elif self._overlay_seen:  # the tracker's overlay replaces the raw frames once it comes
            return []
        t = stamp_seconds(msg)
        if not self._image.due(t):
            return []
        bgr = image_to_bgr(msg)
        return [] if bgr is None else [(IMAGE, (bgr, t))]
