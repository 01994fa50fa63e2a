"""The viewer's servers: the Foxglove SDK WebSocket server and the page's HTTP server.

:class:`ViewerServer` owns one ``foxglove.Context`` (so several servers can live
in one process, as in the tests), one typed channel per viewer topic (JSON
with a JSON schema for the plot data, the SDK's protobuf ``SceneUpdate``,
``FrameTransforms`` and ``CompressedImage`` for the 3-D and image panels), and
a small HTTP server for the self-contained page (``static/viewer.html``) and,
with ``ipb view``, the playback controls.  Both bind to ``host``
(127.0.0.1 unless told otherwise).
"""
import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources

import foxglove
from foxglove import channels as fxc
from foxglove import messages as fxm

from ipb_msgs import contract

from . import feed
from .lab_requests import MAX_BODY as MAX_LAB_BODY
from .ws_gate import OriginGate

#: Browser origins besides the page's own that may open the WebSocket: Foxglove's web app.
FOXGLOVE_APP_ORIGINS = ("https://app.foxglove.dev",)

_TIME = {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}}
_NUM = {"type": "number"}
JOINT_SCHEMA = {"title": "ipb.JointState", "type": "object", "properties": {
    "timestamp": _TIME, "x": _NUM, "theta": _NUM, "theta_deg": _NUM, "x_dot": _NUM, "theta_dot": _NUM,
    "source": {"type": "string"}}}
SCHEMAS = {
    contract.JOINT_STATES: JOINT_SCHEMA, contract.SIM_TRUE_JOINT_STATES: JOINT_SCHEMA,
    contract.VISION_JOINT_STATES: JOINT_SCHEMA,
    contract.MOTOR_VOLTAGE: {"title": "ipb.Voltage", "type": "object",
                             "properties": {"timestamp": _TIME, "voltage": _NUM}},
    contract.LIMIT_LEFT: {"title": "ipb.LimitSwitch", "type": "object", "properties": {"pressed": {"type": "boolean"}}},
    contract.LIMIT_RIGHT: {"title": "ipb.LimitSwitch", "type": "object", "properties": {"pressed": {"type": "boolean"}}},
    feed.CONTROL_STATUS: {"title": "ipb.ControlStatus", "type": "object", "properties": {
        "controller": {"type": "string"}, "reason": {"type": "string"}, "latched": {"type": "boolean"},
        "words": {"type": "string"}}},
    feed.CALIBRATION_RESULT: {"title": "ipb.CalibrationResult", "type": "object"},
    feed.CALIBRATION_STATUS: {"title": "ipb.CalibrationStatus", "type": "object"},
    contract.VISION_LATENCY: {"title": "ipb.Latency", "type": "object", "properties": {"latency_s": _NUM}},
    feed.VISION_ERROR: {"title": "ipb.VisionError", "type": "object", "properties": {
        "timestamp": _TIME, "x_error": _NUM, "theta_error_deg": _NUM, "encoder_age_s": _NUM}},
}
if feed.CONTROL_LAW_DEMAND:
    SCHEMAS[feed.CONTROL_LAW_DEMAND] = {"title": "ipb.LawDemand", "type": "object",
                                        "properties": {"timestamp": _TIME, "law_demand": _NUM}}
if feed.CONTROL_ENVELOPE_REASON:
    SCHEMAS[feed.CONTROL_ENVELOPE_REASON] = {"title": "ipb.EnvelopeReason", "type": "object", "properties": {
        "timestamp": _TIME, "code": {"type": "integer"}, "reason": {"type": "string"}}}
if feed.CONTROL_STATE_ESTIMATE:
    SCHEMAS[feed.CONTROL_STATE_ESTIMATE] = JOINT_SCHEMA
SCHEMAS[feed.PAGE] = {"title": "ipb.PageFrame", "type": "object", "properties": {
    "timestamp": _TIME, "x": _NUM, "theta": _NUM, "theta_deg": _NUM, "voltage": {"type": ["number", "null"]}}}
SCHEMAS[feed.DIAGNOSTICS] = {"title": "ipb.Diagnostics", "type": "object", "properties": {"status": {"type": "array"}}}


#: Channels whose last message a client subscribing later still needs (QoS LATCHED in the graph).
LATCHED = (contract.LIMIT_LEFT, contract.LIMIT_RIGHT, feed.CONTROL_STATUS, feed.CALIBRATION_RESULT,
           feed.CALIBRATION_STATUS)


def page_html():
    """The self-contained page (no external resources)."""
    return resources.files("ipb_bringup.viewer").joinpath("static/viewer.html").read_text()


def _vec(d):
    return fxm.Vector3(x=d["x"], y=d["y"], z=d["z"])


def _pose(p):
    q = p["orientation"]
    return fxm.Pose(position=_vec(p["position"]), orientation=fxm.Quaternion(x=q["x"], y=q["y"], z=q["z"], w=q["w"]))


def _shape(cls, s):
    c = s["color"]
    return cls(pose=_pose(s["pose"]), size=_vec(s["size"]), color=fxm.Color(r=c["r"], g=c["g"], b=c["b"], a=c["a"]))


def _stamp(t):
    return fxm.Timestamp(sec=int(t), nsec=int(round((t - int(t)) * 1e9)) % 1_000_000_000)


def scene_messages(t, entities, transform):
    """SDK ``SceneUpdate`` and ``FrameTransforms`` of :func:`ipb_bringup.viewer.scene.scene`'s output."""
    ts = _stamp(t)
    update = fxm.SceneUpdate(entities=[fxm.SceneEntity(
        timestamp=ts, frame_id=e["frame_id"], id=e["id"], frame_locked=True,
        cubes=[_shape(fxm.CubePrimitive, c) for c in e.get("cubes", [])],
        spheres=[_shape(fxm.SpherePrimitive, s) for s in e.get("spheres", [])]) for e in entities])
    r = transform["rotation"]
    tf = fxm.FrameTransforms(transforms=[fxm.FrameTransform(
        timestamp=ts, parent_frame_id=transform["parent_frame_id"], child_frame_id=transform["child_frame_id"],
        translation=_vec(transform["translation"]), rotation=fxm.Quaternion(x=r["x"], y=r["y"], z=r["z"], w=r["w"]))])
    return update, tf


class _PageHandler(BaseHTTPRequestHandler):
    server_version = "ipb-viewer"

    def log_message(self, *args):  # quiet: the node logs, not stderr per request
        pass

    def _send(self, code, body, ctype):
        data = body.encode() if isinstance(body, str) else body
        self.send_response(code)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(data)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(data)

    def do_GET(self):
        owner = self.server.owner
        path = self.path.split("?")[0]
        if path in ("/", "/index.html"):
            return self._send(200, owner.html, "text/html; charset=utf-8")
        if path == "/config.json":
            return self._send(200, json.dumps(owner.page_config()), "application/json")
        if path == "/playback" and owner.control is not None:
            return self._send(200, json.dumps(owner.control.state()), "application/json")
        answer = owner.lab.get(path) if owner.lab is not None and path.startswith("/lab/") else None
        if answer is not None:
            return self._send(*answer)
        return self._send(404, "not found", "text/plain")

    def do_POST(self):
        owner = self.server.owner
        if self.path == "/lab/act" and owner.lab is not None:
            try:
                length = int(self.headers.get("Content-Length", 0))
            except ValueError:
                length = -1
            if not 0 <= length <= MAX_LAB_BODY:
                self.close_connection = True
                return self._send(413, json.dumps({"ok": False, "error": f"request larger than {MAX_LAB_BODY} "
                                                   "bytes or without a length"}), "application/json")
            headers = {k.lower(): v for k, v in self.headers.items()}
            return self._send(*owner.lab.post(self.path, headers, self.rfile.read(length)))
        if self.path != "/playback" or owner.control is None:
            return self._send(404, "not found", "text/plain")
        try:
            length = min(int(self.headers.get("Content-Length", 0)), 4096)
            request = json.loads(self.rfile.read(length) or b"{}")
            owner.control.command(request["cmd"], request.get("value"))
        except (ValueError, KeyError, TypeError) as exc:
            return self._send(400, json.dumps({"error": str(exc)}), "application/json")
        return self._send(200, json.dumps(owner.control.state()), "application/json")


class _HTTPServer(ThreadingHTTPServer):
    request_queue_size = 128  # a burst of panel requests queues instead of being reset (listen backlog)
    daemon_threads = True


class _Listener(foxglove.ServerListener):
    """Notes new subscriptions, so latched facts (switches, status) are sent again to a late client."""

    def __init__(self):
        self.new_subscriber = threading.Event()

    def on_subscribe(self, client, channel):
        self.new_subscriber.set()


class ViewerServer:
    """Foxglove WebSocket server + page HTTP server, and the channels they serve.

    Parameters
    ----------
    host : str
        Address both servers bind to.
    port : int
        Foxglove WebSocket port (0: any free one; see :attr:`port`).
    http_port : int
        Page port (0: any free one; see :attr:`http_port`).
    geometry : ipb_bringup.viewer.scene.BenchGeometry, optional
        Dimensions the page draws with.
    control : object, optional
        Playback controller with ``state()`` and ``command(cmd, value)`` (``ipb view``).
    lab : ipb_bringup.viewer.lab_http.LabRoutes, optional
        The lab panel's routes (``/lab/...``); None: the page only watches.
    ws_origins : iterable of str
        Browser origins besides the page's own allowed to open the WebSocket (Foxglove's web
        app by default); a WebSocket from any other Origin gets 403 (:mod:`.ws_gate`).
    """

    def __init__(self, host="127.0.0.1", port=8765, http_port=8766, control=None, geometry=None, name="ipb bench",
                 lab=None, ws_origins=FOXGLOVE_APP_ORIGINS):
        self.context = foxglove.Context()
        self.listener = _Listener()
        self.http = _HTTPServer((host, http_port), _PageHandler)
        self.http.owner = self
        self.host, self.http_port = host, self.http.server_address[1]
        # The SDK server on an internal loopback port, behind the gate that checks each Origin.
        self.ws = foxglove.start_server(name=name, host="127.0.0.1", port=0, context=self.context,
                                        server_listener=self.listener)
        try:
            self.gate = OriginGate(host, port, ("127.0.0.1", self.ws.port), {*self.page_origins, *ws_origins})
        except OSError as exc:
            self.ws.stop()
            self.http.server_close()
            raise RuntimeError(f"cannot listen on {host}:{port}: {exc}") from None
        self.port = self.gate.port
        self.json_channels = {topic: foxglove.Channel(topic, schema=schema, context=self.context)
                              for topic, schema in SCHEMAS.items()}
        self.scene_channel = fxc.SceneUpdateChannel(feed.SCENE, context=self.context)
        self.tf_channel = fxc.FrameTransformsChannel(feed.TF, context=self.context)
        self.image_channel = fxc.CompressedImageChannel(feed.IMAGE, context=self.context)
        self.control = control
        self.lab = lab
        self._latched = {}  # channel -> last payload of the topics that are facts, not streams
        self.geometry = geometry
        self.html = page_html()
        self._http_thread = threading.Thread(target=self.http.serve_forever, name="viewer-http", daemon=True)
        self._http_thread.start()

    @property
    def page_origins(self):
        """The origins the page is served from (what its requests and WebSocket carry)."""
        return {f"http://{h}:{self.http_port}" for h in {self.host, "127.0.0.1", "localhost"}}

    @property
    def page_url(self):
        return f"http://{self.host}:{self.http_port}/"

    def page_config(self):
        out = {"ws_url": f"ws://{self.host}:{self.port}", "playback": self.control is not None,
               "lab": self.lab is not None}
        if self.geometry is not None:
            out["geometry"] = {"track": self.geometry.track_length, "rod": self.geometry.pendulum_length}
        return out

    def publish(self, items, log_time_ns=None):
        """Log ``(channel, payload)`` pairs from :class:`ipb_bringup.viewer.feed.Feed`."""
        if self.listener.new_subscriber.is_set():
            self.tick()
        for channel, payload in items:
            if channel in LATCHED:
                self._latched[channel] = payload
            if channel == feed.SCENE:
                t, (entities, transform) = payload
                update, tf = scene_messages(t, entities, transform)
                self.scene_channel.log(update, log_time=log_time_ns)
                self.tf_channel.log(tf, log_time=log_time_ns)
            elif channel == feed.IMAGE:
                self._image(*payload, log_time_ns)
            else:
                self.json_channels[channel].log(payload, log_time=log_time_ns)

    def wants(self, channel):
        """True if a client subscribes to ``channel`` (otherwise its payload need not be built)."""
        if channel == feed.SCENE:
            return self.scene_channel.has_sinks() or self.tf_channel.has_sinks()
        found = self.json_channels.get(channel)
        return found is not None and found.has_sinks()

    def tick(self):
        """Send the latched facts again if a client subscribed since the last call (call it now and then)."""
        if self.listener.new_subscriber.is_set():
            self.listener.new_subscriber.clear()
            for channel, payload in list(self._latched.items()):
                self.json_channels[channel].log(payload)

    def _image(self, bgr, t, log_time_ns):
        if not self.image_channel.has_sinks():  # JPEG only for a connected client that asked
            return
        import cv2

        small = cv2.resize(bgr, (bgr.shape[1] // 2, bgr.shape[0] // 2), interpolation=cv2.INTER_AREA)
        ok, jpeg = cv2.imencode(".jpg", small, [cv2.IMWRITE_JPEG_QUALITY, 80])
        if ok:
            self.image_channel.log(fxm.CompressedImage(timestamp=_stamp(t), frame_id="camera", data=jpeg.tobytes(),
                                                       format="jpeg"), log_time=log_time_ns)

    def close(self):
        self.http.shutdown()
        self.http.server_close()
        self.gate.close()
        self.ws.stop()
