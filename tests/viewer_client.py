"""A minimal Foxglove WebSocket client for the viewer tests (websockets + protobuf, no ROS)."""
import base64
import json
import struct
import time

from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"


class FoxgloveClient:
    """Connect, collect the advertised channels, subscribe by topic, decode JSON and protobuf messages."""

    def __init__(self, url):
        self._connection = connect(url, subprotocols=[SUBPROTOCOL], open_timeout=10)
        self.ws = self._connection.__enter__()
        self.channels = {}  # topic -> advertised channel dict
        self.subs = {}  # subscription id -> topic
        self.messages = {}  # topic -> [(log_time_ns, decoded)]
        self._classes = {}

    def pump(self, seconds, until=None):
        """Read for up to ``seconds`` (or until ``until()`` is true)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end and not (until and until()):
            try:
                m = self.ws.recv(timeout=0.1)
            except TimeoutError:
                continue
            if isinstance(m, str):
                data = json.loads(m)
                if data.get("op") == "advertise":
                    self.channels.update({c["topic"]: c for c in data["channels"]})
            elif m[0] == 1:
                sub, log_time = struct.unpack_from("<IQ", m, 1)
                topic = self.subs.get(sub)
                if topic is not None:
                    self.messages.setdefault(topic, []).append((log_time, self.decode(topic, m[13:])))
        return until() if until else None

    def subscribe(self, topics):
        subs = []
        for topic in topics:
            sid = len(self.subs) + 1
            self.subs[sid] = topic
            subs.append({"id": sid, "channelId": self.channels[topic]["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def decode(self, topic, payload):
        ch = self.channels[topic]
        if ch["encoding"] == "json":
            return json.loads(payload)
        if ch["encoding"] == "protobuf":
            return self._protobuf_class(ch)().FromString(payload)
        raise ValueError(f"encoding {ch['encoding']}")

    def _protobuf_class(self, ch):
        """The message class from the advertised FileDescriptorSet (how Foxglove itself decodes)."""
        name = ch["schemaName"]
        if name not in self._classes:
            from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

            fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(ch["schema"]))
            pool = descriptor_pool.DescriptorPool()
            for f in fds.file:
                pool.Add(f)
            self._classes[name] = lambda: message_factory.GetMessageClass(pool.FindMessageTypeByName(name))
        return self._classes[name]()

    def close(self):
        self.ws.close()
