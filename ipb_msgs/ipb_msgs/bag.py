"""MCAP bags as rosbag2 writes them (profile ``ros2``, ``ros2msg`` schemas, ``cdr``).

Pure Python (mcap + mcap-ros2-support): no ROS installation needed to read,
write or repair a bag.  Schemas carry the full message definition (the type's
``.msg`` text then each dependency after a ``MSG: pkg/Type`` separator), so
any MCAP/rosbag2 tool can decode them.

* :class:`BagWriter` — write raw CDR (the recorder) or message dicts
  (generators, importers), with small chunks flushed straight to the OS so a
  killed writer loses at most its last chunk.
* :func:`read_bag`, :func:`read_joint_states`, :func:`read_float64`,
  :func:`read_bool` — decode topics into numpy arrays.
* :func:`recover` — rewrite the readable part of a truncated bag as a
  complete one (what ``mcap recover`` / ``ros2 bag reindex`` do).
"""
import os
import sys
import time
from pathlib import Path

import numpy as np

from . import contract
from .finite import finite_rows
from .errors import IpbError


class BagError(IpbError, ValueError):
    """A bag is unreadable, truncated beyond repair or lacks a needed topic."""


_PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
               "int32", "uint32", "int64", "uint64", "string", "wstring"}
_SEPARATOR = "=" * 80 + "\n"

#: Message types of the contract's topics.
TOPIC_TYPES = {topic: mtype for topic, mtype, _ in contract.TOPICS}


def _share_dirs():
    dirs = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    dirs.append(sys.prefix)
    return [Path(d) / "share" for d in dirs]


def _msg_text(pkg, name):
    for share in _share_dirs():
        path = share / pkg / "msg" / f"{name}.msg"
        if path.is_file():
            return path.read_text()
    raise BagError(f"no definition of {pkg}/msg/{name} under AMENT_PREFIX_PATH or {sys.prefix}/share")


def _field_types(text, pkg):
    """Non-primitive field types ``(pkg, Name)`` of a .msg text (constants are primitive)."""
    for line in text.splitlines():
        parts = line.split("#", 1)[0].split()
        if len(parts) < 2:
            continue
        base = parts[0].split("[", 1)[0].split("<=", 1)[0]
        if base in _PRIMITIVES:
            continue
        if base == "Header":
            yield "std_msgs", "Header"
        elif "/" in base:
            yield base.split("/")[0], base.split("/")[-1]
        else:
            yield pkg, base


def full_definition(msg_type):
    """rosbag2-style full text of ``pkg/msg/Name`` with every nested type appended."""
    pkg, _, name = msg_type.split("/")
    text = _msg_text(pkg, name)
    out, seen, queue = [text], {(pkg, name)}, list(_field_types(text, pkg))
    while queue:
        dep = queue.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        dep_text = _msg_text(*dep)
        out.append(f"{_SEPARATOR}MSG: {dep[0]}/{dep[1]}\n{dep_text}")
        queue.extend(_field_types(dep_text, dep[0]))
    return "\n".join(t.rstrip("\n") for t in out) + "\n"


class _UnbufferedStream:
    """File wrapper that hands every write to the OS at once (crash safety)."""

    def __init__(self, path):
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._pos = 0

    def write(self, data):
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
        self._pos += len(data)
        return len(data)

    def tell(self):
        return self._pos

    def flush(self):
        pass

    def close(self):
        os.close(self._fd)


def _qos_yaml(reliability, depth):
    # rosbag2's "offered_qos_profiles" channel metadata (Jazzy field set).
    infinite = "    sec: 2147483647\n    nsec: 4294967295\n"
    return (f"- history: keep_last\n  depth: {depth}\n  reliability: {reliability}\n"
            f"  durability: volatile\n  deadline:\n{infinite}  lifespan:\n{infinite}"
            f"  liveliness: automatic\n  liveliness_lease_duration:\n{infinite}"
            "  avoid_ros_namespace_conventions: false\n")


_QOS_METADATA = {"sensor": _qos_yaml("best_effort", 10), "reliable": _qos_yaml("reliable", 1)}


class BagWriter:
    """Write an MCAP bag the way rosbag2 does.

    Parameters
    ----------
    path : str or Path
        Output file (overwritten).
    chunk_size : int
        Bytes per chunk [B]; a writer killed mid-run loses at most one chunk.
    """

    def __init__(self, path, chunk_size=64 * 1024):
        from mcap.writer import CompressionType, Writer

        self.path = str(path)
        try:
            self._stream = _UnbufferedStream(self.path)
        except OSError as exc:
            raise BagError(f"{self.path}: cannot write ({exc.strerror})") from None
        self._writer = Writer(self._stream, chunk_size=chunk_size, compression=CompressionType.NONE)
        self._writer.start(profile="ros2", library="ipb")
        self._schemas = {}
        self._channels = {}
        self._encoders = {}
        self.count = 0
        self._closed = False

    def _channel(self, topic, msg_type, schema_text=None):
        if topic not in self._channels:
            if msg_type not in self._schemas:
                text = schema_text if schema_text is not None else full_definition(msg_type)
                self._schemas[msg_type] = (self._writer.register_schema(
                    name=msg_type, encoding="ros2msg", data=text.encode()), text)
            qos = "sensor" if msg_type == "sensor_msgs/msg/JointState" else "reliable"
            self._channels[topic] = (self._writer.register_channel(
                topic=topic, message_encoding="cdr", schema_id=self._schemas[msg_type][0],
                metadata={"offered_qos_profiles": _QOS_METADATA[qos]}), msg_type)
        return self._channels[topic][0]

    def write_raw(self, topic, msg_type, data, log_time_ns, publish_time_ns=None,
                  schema_text=None):
        """Append serialised CDR ``data`` (as a ROS subscription with raw=True gives it)."""
        cid = self._channel(topic, msg_type, schema_text)
        self._writer.add_message(channel_id=cid, log_time=int(log_time_ns),
                                 publish_time=int(publish_time_ns or log_time_ns),
                                 sequence=self.count, data=bytes(data))
        self.count += 1

    def write(self, topic, msg_type, message, log_time_ns):
        """Append a message given as a dict of its fields (no ROS needed)."""
        from mcap_ros2._dynamic import serialize_dynamic

        self._channel(topic, msg_type)
        if msg_type not in self._encoders:
            self._encoders[msg_type] = serialize_dynamic(msg_type, self._schemas[msg_type][1])[msg_type]
        self.write_raw(topic, msg_type, self._encoders[msg_type](message), log_time_ns)

    def write_joint_state(self, topic, t, position, velocity=None, log_time_ns=None):
        """Append a contract JointState stamped ``t`` [s]."""
        sec, nsec = divmod(int(round(t * 1e9)), 1_000_000_000)
        msg = {"header": {"stamp": {"sec": sec, "nanosec": nsec}, "frame_id": ""},
               "name": list(contract.JOINT_NAMES), "position": [float(v) for v in position],
               "velocity": [] if velocity is None else [float(v) for v in velocity], "effort": []}
        self.write(topic, "sensor_msgs/msg/JointState", msg,
                   int(round(t * 1e9)) if log_time_ns is None else log_time_ns)

    def write_float64(self, topic, t, value):
        """Append a std_msgs/Float64 logged at ``t`` [s]."""
        self.write(topic, "std_msgs/msg/Float64", {"data": float(value)}, int(round(t * 1e9)))

    def write_bool(self, topic, t, value):
        """Append a std_msgs/Bool logged at ``t`` [s]."""
        self.write(topic, "std_msgs/msg/Bool", {"data": bool(value)}, int(round(t * 1e9)))

    def close(self):
        """Write the summary and index; the bag is complete after this."""
        if not self._closed:
            self._closed = True
            self._writer.finish()
            self._stream.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _messages(path, lenient=False, stopped=None):
    """Yield ``(channel, schema, message)`` records of a bag in file order.

    Unreadable input raises :class:`BagError`; with ``lenient`` a damaged tail
    (a killed writer's last chunk) just ends the iteration, and the reason is
    appended to the list ``stopped`` if one is given.
    """
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    schemas, channels = {}, {}
    try:
        with open(path, "rb") as f:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message) and record.channel_id in channels:
                    ch = channels[record.channel_id]
                    yield ch, schemas.get(ch.schema_id), record
    except OSError as exc:
        raise BagError(f"{path}: cannot read ({exc.strerror})") from None
    except Exception as exc:  # mcap raises many types for corrupt input
        reason = f"{type(exc).__name__}: {exc}".rstrip(": ")
        if not lenient:
            raise BagError(f"{path}: not a readable MCAP bag ({reason})") from None
        if stopped is not None:
            stopped.append(reason)


def _iter_decoded(path, topics=None):
    from mcap_ros2.decoder import DecoderFactory

    factory, decoders = DecoderFactory(), {}
    for ch, schema, record in _messages(path):
        if topics is not None and ch.topic not in topics:
            continue
        if ch.id not in decoders:
            decoders[ch.id] = factory.decoder_for(ch.message_encoding, schema)
        yield ch.topic, record.log_time, decoders[ch.id](record.data)


def iter_raw(path):
    """Yield ``(topic, msg_type, log_time_ns, cdr_bytes)`` in file order (no decoding, streaming)."""
    for ch, schema, record in _messages(path):
        yield ch.topic, schema.name if schema else "", record.log_time, record.data


def topic_types(path):
    """``{topic: message type}`` from the bag's summary (a full scan if it has none)."""
    try:
        from mcap.reader import make_reader
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
        if summary is not None:
            return {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
    except Exception:  # no usable summary (e.g. a torn bag): scan
        pass
    return {topic: mtype for topic, mtype, _, _ in iter_raw(path)}


def topics(path):
    """``{topic: message count}`` of a bag."""
    counts = {}
    for topic, _, _ in _iter_decoded(path):
        counts[topic] = counts.get(topic, 0) + 1
    return counts


def read_bag(path, topic_names=None):
    """Decode a bag: ``{topic: [(log_time_s, message), ...]}`` (messages as objects)."""
    out = {}
    for topic, log_ns, msg in _iter_decoded(path, topic_names):
        out.setdefault(topic, []).append((log_ns * 1e-9, msg))
    return out


def _require(data, topic, path):
    if topic not in data or not data[topic]:
        raise BagError(f"{path}: no messages on {topic}")
    return data[topic]


def joint_state_arrays(messages, names=contract.JOINT_NAMES):
    """Arrays ``t (n,), position (n, 2), velocity (n, 2)`` from decoded JointStates.

    Stamps are ``header.stamp``; velocity is NaN where a message has none.
    """
    t, pos, vel = [], [], []
    for _, msg in messages:
        index = {n: i for i, n in enumerate(msg.name)}
        if not all(n in index for n in names):
            raise BagError(f"JointState lacks joints {list(names)} (has {list(msg.name)})")
        t.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
        pos.append([msg.position[index[n]] for n in names])
        vel.append([msg.velocity[index[n]] for n in names] if len(msg.velocity) == len(msg.name)
                   else [np.nan] * len(names))
    return np.array(t), np.array(pos, dtype=float), np.array(vel, dtype=float)


def read_joint_states(path, topic=contract.JOINT_STATES):
    """``(t, position, velocity)`` of one JointState topic, in stamp order.

    Samples whose stamp or position is NaN/inf are skipped with a
    :class:`~ipb_msgs.finite.DataWarning` (fewer than 2 finite ones:
    :class:`~ipb_msgs.finite.NonFiniteError`); velocity may be NaN (absent).
    """
    t, pos, vel = joint_state_arrays(_require(read_bag(path, [topic]), topic, path))
    keep = finite_rows(t, pos, what=f"{path} {topic}")
    t, pos, vel = t[keep], pos[keep], vel[keep]
    order = np.argsort(t, kind="stable")
    return t[order], pos[order], vel[order]


def read_float64(path, topic=contract.MOTOR_VOLTAGE):
    """``(log_time s, value)`` arrays of a Float64 topic (NaN/inf values skipped with a warning)."""
    msgs = _require(read_bag(path, [topic]), topic, path)
    t, value = np.array([m[0] for m in msgs]), np.array([m[1].data for m in msgs], dtype=float)
    keep = finite_rows(t, value, what=f"{path} {topic}", minimum=1)
    return t[keep], value[keep]


def read_bool(path, topic):
    """``(log_time s, value)`` arrays of a Bool topic."""
    msgs = _require(read_bag(path, [topic]), topic, path)
    return np.array([m[0] for m in msgs]), np.array([bool(m[1].data) for m in msgs])


def recover(broken, fixed):
    """Rewrite every readable message of ``broken`` into a complete bag ``fixed``.

    Returns the number of messages recovered.  Reading stops at the first
    damaged record (a killed writer leaves its last chunk incomplete).
    ``fixed`` must not be ``broken`` (it is written while ``broken`` is read);
    a file that holds no complete message (not an MCAP, or the MCAP magic
    followed by garbage) raises :class:`BagError` and leaves no ``fixed``.
    """
    try:
        if os.path.samefile(broken, fixed):
            raise BagError(f"{fixed}: the output is the input bag; write the recovered bag elsewhere")
    except FileNotFoundError:
        pass  # fixed does not exist yet (or broken does not: opening it reports that below)
    with open(broken, "rb") as f:
        if f.read(8) != b"\x89MCAP0\r\n":
            raise BagError(f"{broken}: nothing recoverable (no MCAP magic: not an MCAP bag)")
    n, stopped = 0, []
    try:
        with BagWriter(fixed) as out:
            for ch, schema, record in _messages(broken, lenient=True, stopped=stopped):
                out.write_raw(ch.topic, schema.name, record.data, record.log_time,
                              record.publish_time, schema_text=schema.data.decode())
                n += 1
            if n == 0 and stopped:
                raise BagError(f"{broken}: nothing recoverable (no complete message after the "
                               f"MCAP magic; reading stopped at {stopped[0]})")
    except BagError:
        os.remove(fixed)
        raise
    return n


def now_ns():
    """Wall-clock time [ns] (what rosbag2 logs messages with)."""
    return time.time_ns()
