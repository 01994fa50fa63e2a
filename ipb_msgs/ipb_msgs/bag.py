"""MCAP bags as rosbag2 writes them (profile ``ros2``, ``ros2msg`` schemas, ``cdr``).

Pure Python (mcap + mcap-ros2-support to read; the ROS message packages'
classes and rclpy's serialiser to write, :mod:`ipb_msgs.msgdef`): no ROS
installation beyond the pip wheels is needed to read, write or repair a bag.  Schemas carry the full message definition (the type's
``.msg`` text then each dependency after a ``MSG: pkg/Type`` separator), so
any MCAP/rosbag2 tool can decode them.

* :class:`BagWriter` — write raw CDR (the recorder) or message dicts
  (generators, importers), with small chunks flushed straight to the OS so a
  killed writer loses at most its last chunk.
* :func:`read_bag`, :func:`read_joint_states`, :func:`read_float64`,
  :func:`read_bool` — decode topics into numpy arrays.
* :func:`topics`, :func:`topic_types`, :func:`topic_qos` — counts, types and
  offered QoS from the MCAP summary (no message is read).
* A bag is an ``.mcap`` file or a rosbag2 directory (``metadata.yaml`` plus
  its storage files, read in order: :func:`storage_files`).
* :func:`recover` — rewrite the readable part of a truncated bag as a
  complete one (what ``mcap recover`` / ``ros2 bag reindex`` do).
"""
import os
import time
from pathlib import Path

import warnings

import numpy as np

from . import contract
from .bag_qos import LATCHED_TOPICS, contract_qos, parse_qos_yaml, qos_yaml  # noqa: F401  (public re-exports)
from .msgdef import full_definition, serializer  # noqa: F401  (full_definition: public re-export)
from .finite import DataWarning, finite_rows
from .errors import IpbError
from .paths import PathError, require_regular_file, same_file


class BagError(IpbError, ValueError):
    """A bag is unreadable, truncated beyond repair or lacks a needed topic."""


#: Message types of the contract's topics.
TOPIC_TYPES = {topic: mtype for topic, mtype, _ in contract.TOPICS}

#: Largest magnitude read as a recorded position [m, rad] or contract Float64 value [V, s]: no bench
#: quantity comes near it, while 1e200 (a corrupt or hand-made file) overflows every square taken of it.
MAX_MAGNITUDE = 1e6

#: Most uniform steps (at the median sample step) a JointState topic may span per sample it holds,
#: beyond a constant: readers that resample onto a uniform grid (the simulator, the diagnoser) would
#: otherwise turn one 1e6 s jump in the stamps into 5e8 steps (20 GB, minutes).
MAX_STEPS_PER_SAMPLE = 20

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

    def _channel(self, topic, msg_type, schema_text=None, qos=None):
        if topic not in self._channels:
            if msg_type not in self._schemas:
                text = schema_text if schema_text is not None else full_definition(msg_type)
                self._schemas[msg_type] = (self._writer.register_schema(
                    name=msg_type, encoding="ros2msg", data=text.encode()), text)
            if qos is None:
                qos = [contract_qos(topic, msg_type)]
            metadata = qos if isinstance(qos, str) else qos_yaml(qos)
            self._channels[topic] = (self._writer.register_channel(
                topic=topic, message_encoding="cdr", schema_id=self._schemas[msg_type][0],
                metadata={"offered_qos_profiles": metadata}), msg_type)
        return self._channels[topic][0]

    def write_raw(self, topic, msg_type, data, log_time_ns, publish_time_ns=None,
                  schema_text=None, qos=None):
        """Append serialised CDR ``data`` (as a ROS subscription with raw=True gives it).

        ``qos`` is what the topic's publishers offer: a list of QoS dicts
        (:func:`contract_qos` layout, one per publisher) or rosbag2's YAML
        text; it is written once, with the topic's first message (default:
        :func:`contract_qos`).
        """
        cid = self._channel(topic, msg_type, schema_text, qos)
        self._writer.add_message(channel_id=cid, log_time=int(log_time_ns),
                                 publish_time=int(publish_time_ns or log_time_ns),
                                 sequence=self.count, data=bytes(data))
        self.count += 1

    def write(self, topic, msg_type, message, log_time_ns):
        """Append a message given as a dict of its fields (no ROS needed)."""
        if msg_type not in self._encoders:
            self._encoders[msg_type] = serializer(msg_type)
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


def storage_files(path):
    """The MCAP files of a bag, in order: ``[path]`` for a file; for a rosbag2 directory
    (what ``ros2 bag record`` writes: ``metadata.yaml`` plus one file per split) the
    ``relative_file_paths`` of its ``metadata.yaml``."""
    import yaml

    path = Path(path)
    if not path.is_dir():
        try:  # a FIFO would block open() for ever: refused from its stat alone
            return [require_regular_file(path, "bag")]
        except PathError as exc:
            raise BagError(str(exc)) from None
        except OSError as exc:
            raise BagError(f"{path}: cannot read ({exc.strerror})") from None
    meta_path = path / "metadata.yaml"
    try:
        meta = yaml.safe_load(meta_path.read_text())
        info = meta["rosbag2_bagfile_information"]
        storage, files = info.get("storage_identifier", "mcap"), list(info["relative_file_paths"])
    except OSError as exc:
        raise BagError(f"{path}: a directory without a readable metadata.yaml ({exc.strerror})") from None
    except (yaml.YAMLError, KeyError, TypeError) as exc:
        raise BagError(f"{meta_path}: not rosbag2 metadata ({type(exc).__name__}: {exc})") from None
    if storage != "mcap":
        raise BagError(f"{path}: storage {storage!r} is not supported (only mcap; "
                       "convert with `ros2 bag convert`)")
    if not files:
        raise BagError(f"{meta_path}: lists no storage files")
    return [path / f for f in files]


def _file_messages(path, lenient, stopped=None):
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


def _require_ros2(path, ch, schema):
    """Refuse a channel that is not rosbag2's (CDR messages, ``ros2msg`` schema, UTF-8 text)."""
    if ch.message_encoding != "cdr" or schema is None or schema.encoding != "ros2msg":
        what = "no schema" if schema is None else f"a {schema.encoding or 'nameless'} schema"
        raise BagError(f"{path}: topic {ch.topic} holds {ch.message_encoding or 'unnamed'} messages with {what}; "
                       "ipb reads ROS 2 bags (cdr messages, ros2msg schemas)")
    try:
        schema.data.decode("utf-8")
    except UnicodeDecodeError:
        raise BagError(f"{path}: the schema of {ch.topic} is not UTF-8 text") from None


def _messages(path, lenient=False, stopped=None, topics=None):
    """Yield ``(channel, schema, message)`` records of a bag (file or directory) in file order.

    Only ``topics`` (default all); each of their channels must be rosbag2's
    (:func:`_require_ros2`), other channels are skipped unread.  Unreadable
    input raises :class:`BagError`; with ``lenient`` a damaged tail (a killed
    writer's last chunk) just ends that file's iteration, and the reason is
    appended to the list ``stopped`` if one is given.
    """
    for file in storage_files(path):
        checked = set()
        for ch, schema, record in _file_messages(file, lenient, stopped):
            if topics is not None and ch.topic not in topics:
                continue
            if ch.id not in checked:
                _require_ros2(file, ch, schema)
                checked.add(ch.id)
            yield ch, schema, record


def _iter_decoded(path, topics=None):
    from mcap_ros2.decoder import DecoderFactory

    factory, decoders, counts = DecoderFactory(), {}, {}
    for ch, schema, record in _messages(path, topics=topics):
        key = (ch.topic, schema.name, schema.data)
        if key not in decoders:
            expected = TOPIC_TYPES.get(ch.topic)
            if expected is not None and schema.name != expected:
                raise BagError(f"{path}: {ch.topic} holds {schema.name} messages; the contract says {expected}")
            try:
                decoders[key] = factory.decoder_for(ch.message_encoding, schema)
            except Exception as exc:  # noqa: BLE001 - mcap_ros2 raises many types for a bad schema
                raise BagError(f"{path}: the {schema.name} schema of {ch.topic} cannot be parsed "
                               f"({_reason(exc)})") from None
        k = counts[ch.topic] = counts.get(ch.topic, -1) + 1
        try:
            msg = decoders[key](record.data)
        except Exception as exc:  # noqa: BLE001 - a CDR decoder fails in many ways on garbage
            raise BagError(f"{path}: message {k} on {ch.topic} is not a valid {schema.name} "
                           f"({_reason(exc)})") from None
        _check_contract(path, ch.topic, schema.name, msg, k)
        yield ch.topic, record.log_time, msg


def _reason(exc):
    return (f"{type(exc).__name__}: {exc}".splitlines() or [""])[0].rstrip(": ")


def _check_contract(path, topic, msg_type, msg, k):
    """Refuse a contract Float64 (voltage [V], latency [s]) beyond :data:`MAX_MAGNITUDE`."""
    if TOPIC_TYPES.get(topic) != "std_msgs/msg/Float64" or msg_type != "std_msgs/msg/Float64":
        return
    if abs(msg.data) > MAX_MAGNITUDE and np.isfinite(msg.data):
        raise BagError(f"{path}: message {k} on {topic} is {msg.data:.6g}, beyond the plausible "
                       f"+-{MAX_MAGNITUDE:g} (a corrupt recording?)")


def iter_raw(path):
    """Yield ``(topic, msg_type, log_time_ns, cdr_bytes)`` in file order (no decoding, streaming)."""
    for ch, schema, record in _messages(path):
        yield ch.topic, schema.name if schema else "", record.log_time, record.data


def _summary(file):
    """The MCAP summary of one file, or None when it has none usable (e.g. a torn bag)."""
    from mcap.reader import make_reader

    try:
        with open(file, "rb") as f:
            return make_reader(f).get_summary()
    except OSError as exc:
        raise BagError(f"{file}: cannot read ({exc.strerror})") from None
    except Exception:  # no usable summary: the caller scans
        return None


def _channel_info(path):
    """``[(topic, msg_type, count or None, offered QoS yaml)]`` per channel of every file.

    From each file's summary (channels, schemas, statistics) without reading a
    message; a file with no summary or no statistics is scanned record by
    record (still without decoding).
    """
    rows = []
    for file in storage_files(path):
        summary = _summary(file)
        if summary is not None and summary.statistics is not None:
            counts = summary.statistics.channel_message_counts
            for cid, ch in summary.channels.items():
                schema = summary.schemas.get(ch.schema_id)
                rows.append((ch.topic, schema.name if schema else "", counts.get(cid, 0),
                             ch.metadata.get("offered_qos_profiles", "")))
            continue
        seen = {}
        for ch, schema, _ in _file_messages(file, lenient=False):
            if ch.id not in seen:
                seen[ch.id] = [ch.topic, schema.name if schema else "", 0,
                               ch.metadata.get("offered_qos_profiles", "")]
            seen[ch.id][2] += 1
        rows.extend(tuple(r) for r in seen.values())
    return rows


def topic_types(path):
    """``{topic: message type}`` from the bag's summary (a scan of a file that has none)."""
    return {topic: mtype for topic, mtype, _, _ in _channel_info(path)}


def topics(path):
    """``{topic: message count}`` of a bag, from the MCAP summary statistics."""
    counts = {}
    for topic, _, n, _ in _channel_info(path):
        counts[topic] = counts.get(topic, 0) + n
    return counts


def topic_qos(path):
    """``{topic: [QoS dict, ...]}``: what each topic's publishers offered when recorded."""
    out = {}
    for topic, _, _, text in _channel_info(path):
        out.setdefault(topic, [])
        out[topic].extend(q for q in parse_qos_yaml(text) if q not in out[topic])
    return out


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


def joint_state_arrays(messages, names=contract.JOINT_NAMES, what="JointState"):
    """Arrays ``t (n,), position (n, 2), velocity (n, 2)`` from decoded JointStates.

    Stamps are ``header.stamp``; velocity is NaN where a message has none.
    Messages of another type, a missing joint, and stamps or positions no
    recording has (:func:`check_joint_samples`) raise :class:`BagError`;
    ``what`` names the data in the message (e.g. ``"run.mcap /ipb/joint_states"``).
    """
    t, pos, vel = [], [], []
    for k, (_, msg) in enumerate(messages):
        if not all(hasattr(msg, field) for field in ("header", "name", "position", "velocity")):
            raise BagError(f"{what}: message {k} is a {type(msg).__name__}, not a sensor_msgs/JointState")
        index = {n: i for i, n in enumerate(msg.name)}
        if not all(n in index for n in names):
            raise BagError(f"{what}: JointState lacks joints {list(names)} (has {list(msg.name)})")
        if len(msg.position) != len(msg.name):
            raise BagError(f"{what}: JointState {k} names {len(msg.name)} joints but has "
                           f"{len(msg.position)} positions")
        t.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
        pos.append([msg.position[index[n]] for n in names])
        vel.append([msg.velocity[index[n]] for n in names] if len(msg.velocity) == len(msg.name)
                   else [np.nan] * len(names))
    t, pos = np.array(t, dtype=float), np.array(pos, dtype=float).reshape(len(t), len(names))
    check_joint_samples(t, pos, what)
    return t, pos, np.array(vel, dtype=float).reshape(len(t), len(names))


def check_joint_samples(t, pos, what="JointState"):
    """Refuse stamps and positions no recording has; NaN/inf are left to :func:`finite_rows`.

    Raises :class:`BagError` for a negative stamp, a position beyond
    :data:`MAX_MAGNITUDE`, stamps that are all equal, and stamps spanning
    more than :data:`MAX_STEPS_PER_SAMPLE` median steps per sample (a jump
    of days in a recording of seconds).
    """
    t, pos = np.asarray(t, dtype=float), np.asarray(pos, dtype=float)
    finite = np.isfinite(t)
    if np.any(t[finite] < 0):
        k = int(np.flatnonzero(finite & (t < 0))[0])
        raise BagError(f"{what}: stamp {t[k]:.6g} s of sample {k} is negative")
    huge = np.isfinite(pos) & (np.abs(pos) > MAX_MAGNITUDE)
    if huge.any():
        k, j = (int(v[0]) for v in np.nonzero(huge))
        raise BagError(f"{what}: position {j} of sample {k} is {pos[k, j]:.6g}, beyond the plausible "
                       f"+-{MAX_MAGNITUDE:g} m/rad (a corrupt recording?)")
    stamps = np.sort(t[finite])
    if stamps.size < 2:
        return
    if stamps[-1] == stamps[0]:
        raise BagError(f"{what}: all {stamps.size} stamps are equal ({stamps[0]:.6f} s): no time axis")
    steps = np.diff(stamps)
    median = float(np.median(steps[steps > 0]))
    span_steps = (stamps[-1] - stamps[0]) / median
    if span_steps > MAX_STEPS_PER_SAMPLE * stamps.size + 1000:
        k = int(np.argmax(steps))
        raise BagError(f"{what}: the stamps jump by {steps[k]:.6g} s after sample {k} of {stamps.size} "
                       f"(median step {median * 1e3:.3g} ms); split the recording at the gap")


def read_joint_states(path, topic=contract.JOINT_STATES):
    """``(t, position, velocity)`` of one JointState topic, in stamp order.

    Samples whose stamp or position is NaN/inf are skipped with a
    :class:`~ipb_msgs.finite.DataWarning` (fewer than 2 finite ones:
    :class:`~ipb_msgs.finite.NonFiniteError`); velocity may be NaN (absent).
    """
    t, pos, vel = joint_state_arrays(_require(read_bag(path, [topic]), topic, path), what=f"{path} {topic}")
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


#: Largest |log time - stamp| [s] for which a bag's stamps count as being on the recorder's clock.
SAME_CLOCK_S = 1.0


def commands_on_stamp_clock(state_stamps, state_logs, command_logs):
    """Command times [s] on the clock of the samples' ``header.stamp``.

    A ``std_msgs/Float64`` command has no stamp: a bag only knows when the
    recorder received it (its log time, the recorder's wall clock).  When the
    samples are stamped on that clock too (the real bench, a free-running
    simulator) the log times are returned as they are.  When they are not -
    a lockstep simulation stamps samples with its own sim time, which starts
    at 0 and runs slower or faster than the wall - each command is given the
    stamp of the sample it answers, applied from that stamp on.  In lockstep
    samples and commands alternate (the plant publishes the next sample only
    once it has the command), so with every sample and command in the bag the
    j-th command answers the j-th sample.  The recorder's log order cannot
    say more: after a stall it drains one topic's queue, then the other's
    (runs of a dozen samples, then a dozen commands, were seen).  When the
    counts differ by more than one (something is missing), a command gets the
    stamp of the last sample logged before it, which is as exact as the
    recorder's stalls allow (a ``DataWarning`` says so).

    Parameters
    ----------
    state_stamps, state_logs : array_like (n,)
        The samples' stamps and log times [s], in log-time order.
    command_logs : array_like (m,)
        The commands' log times [s].
    """
    stamps = np.asarray(state_stamps, dtype=float)
    logs = np.asarray(state_logs, dtype=float)
    cmd = np.asarray(command_logs, dtype=float)
    if stamps.size == 0 or cmd.size == 0:
        return cmd
    lag = logs - stamps
    if np.median(np.abs(lag)) < SAME_CLOCK_S and np.ptp(lag) < SAME_CLOCK_S:
        return cmd
    order = np.argsort(logs, kind="stable")
    stamps, logs = stamps[order], logs[order]
    if abs(cmd.size - stamps.size) <= 1:  # nothing lost: the j-th command answers the j-th sample
        step = np.median(np.diff(stamps)) if stamps.size > 1 else 0.0
        return np.concatenate([stamps, [stamps[-1] + step]])[:cmd.size]
    warnings.warn(DataWarning(
        f"{cmd.size} commands for {stamps.size} samples stamped on another clock (sim time): "
        "each command is timed by the last sample the recorder logged before it"), stacklevel=2)
    latest = np.searchsorted(logs, cmd, side="right") - 1
    return stamps[np.clip(latest, 0, stamps.size - 1)]


def read_commands(path, states=contract.JOINT_STATES, topic=contract.MOTOR_VOLTAGE):
    """``(t s, value)`` of the commands, on the stamp clock of ``states`` (see
    :func:`commands_on_stamp_clock`); NaN/inf values skipped with a warning."""
    data = read_bag(path, [states, topic])
    msgs = _require(data, topic, path)
    t, value = np.array([m[0] for m in msgs]), np.array([m[1].data for m in msgs], dtype=float)
    keep = finite_rows(t, value, what=f"{path} {topic}", minimum=1)
    t, value = t[keep], value[keep]
    if data.get(states):
        stamps, _, _ = joint_state_arrays(data[states], what=f"{path} {states}")
        t = commands_on_stamp_clock(stamps, [m[0] for m in data[states]], t)
    return t, value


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
    if same_file(broken, fixed):
        raise BagError(f"{fixed}: the output is the input bag; write the recovered bag elsewhere")
    storage_files(broken)  # a FIFO or device is refused before open() could block on it
    with open(broken, "rb") as f:
        if f.read(8) != b"\x89MCAP0\r\n":
            raise BagError(f"{broken}: nothing recoverable (no MCAP magic: not an MCAP bag)")
    n, stopped = 0, []
    out = BagWriter(fixed)  # a BagError naming the path and the OS's reason when it cannot be opened
    try:
        with out:
            for ch, schema, record in _messages(broken, lenient=True, stopped=stopped):
                out.write_raw(ch.topic, schema.name, record.data, record.log_time,
                              record.publish_time, schema_text=schema.data.decode(),
                              qos=ch.metadata.get("offered_qos_profiles") or None)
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
