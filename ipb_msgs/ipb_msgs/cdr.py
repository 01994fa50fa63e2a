"""The hot-path messages as raw CDR bytes, without building rclpy message objects (pure).

At 500-1000 Hz most of a Python node's cycle went into rclpy's message
conversion (a ``JointState`` object with four Python lists and a header, its
setters checking every element) rather than into the control law (12 us).
A subscription taken with ``raw=True`` hands over the serialized bytes and
:meth:`rclpy.publisher.Publisher.publish` sends ``bytes`` as they are, so the
two messages that cross the loop every cycle are (de)serialized here with
:mod:`struct`: ``sensor_msgs/JointState`` and ``std_msgs/Float64``.

The format is the one ``rmw_fastrtps_cpp`` uses: a 4-byte encapsulation
header (``00 01 00 00``, CDR little endian) followed by the fields, each
aligned to its own size counted from the end of that header (XCDR1; OMG DDS-XTypes 1.3
section 7.4.3.5 and the CDR rules of CORBA 3.0 chapter 15.3).  Strings are
a uint32 length including the terminating NUL, the bytes, then the NUL.
``tests/test_msgs_cdr.py`` checks every byte against
``rclpy.serialization.serialize_message``.
"""
import math
import struct

from .contract import JOINT_NAMES
from .errors import IpbError

#: CDR little-endian encapsulation (representation identifier 0x0001, options 0).
ENCAPSULATION_LE = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_F64 = struct.Struct("<d")
_NS = 1_000_000_000


class CdrError(IpbError, ValueError):
    """Bytes that are not a CDR message of the expected type."""


def encode_float64(value):
    """``std_msgs/Float64`` with ``data = value`` as CDR bytes (12 bytes)."""
    return ENCAPSULATION_LE + _F64.pack(value)


def encode_uint8(value):
    """``std_msgs/UInt8`` with ``data = value`` (0..255) as CDR bytes.

    Padded to 8 bytes with zeros, the length ``rmw_fastrtps_cpp`` sends.
    """
    return ENCAPSULATION_LE + bytes((value, 0, 0, 0))


def decode_float64(data):
    """The ``data`` field [float] of a serialized ``std_msgs/Float64``."""
    if len(data) < 12 or data[:2] != b"\x00\x01":
        raise CdrError(f"not a little-endian CDR Float64 ({len(data)} bytes)")
    return _F64.unpack_from(data, 4)[0]


def _pad(n, align):
    return (-n) % align


def _string(text):
    """One CDR string (length + bytes + NUL) as it follows a 4-aligned offset."""
    raw = text.encode()
    return _U32.pack(len(raw) + 1) + raw + b"\x00"


class JointStateEncoder:
    """Serializes ``sensor_msgs/JointState`` for a fixed list of joint names.

    The bytes before ``position`` (header with an empty ``frame_id``, the
    names) only depend on the names except for the stamp, so they are built
    once; each message costs one :meth:`struct.Struct.pack`.

    Parameters
    ----------
    names : sequence of str
        Joint names (the contract's ``["cart", "pendulum"]`` by default).
    """

    def __init__(self, names=JOINT_NAMES):
        self.names = tuple(names)
        out = bytearray()  # after the 8-byte stamp; offsets count from the stamp's start

        def u32(value):
            out.extend(b"\x00" * _pad(8 + len(out), 4))
            out.extend(_U32.pack(value))

        def string(text):
            raw = text.encode()
            u32(len(raw) + 1)
            out.extend(raw + b"\x00")

        string("")  # header.frame_id
        u32(len(self.names))
        for name in self.names:
            string(name)
        self._names = bytes(out)
        self._offset = 8 + len(out)
        self._layouts = {}

    def _layout(self, with_velocity):
        """``struct.Struct`` of everything after the names for one shape."""
        key = with_velocity
        if key not in self._layouts:
            n, off, fmt = len(self.names), self._offset, "<"
            for count in (n, n if with_velocity else 0, 0):  # position, velocity, effort
                pad = _pad(off, 4)
                fmt += f"{pad}xI"
                off += pad + 4
                if count:
                    pad = _pad(off, 8)
                    fmt += f"{pad}x{count}d"
                    off += pad + 8 * count
            self._layouts[key] = struct.Struct(fmt)
        return self._layouts[key]

    def encode(self, t, position, velocity=None):
        """CDR bytes of a JointState stamped ``t`` [s] (``velocity`` None: empty)."""
        sec = math.floor(t)
        nsec = int(round((t - sec) * _NS))
        if nsec >= _NS:
            sec, nsec = sec + 1, nsec - _NS
        n = len(self.names)
        if velocity is None:
            tail = self._layout(False).pack(n, *position, 0, 0)
        else:
            tail = self._layout(True).pack(n, *position, n, *velocity, 0)
        return ENCAPSULATION_LE + _STAMP.pack(int(sec), nsec) + self._names + tail


class JointStateDecoder:
    """Reads ``(t, position, velocity)`` in contract order from serialized JointStates.

    Joints are looked up by name like :func:`ipb_msgs.convert.joint_state_to_arrays`;
    the name-to-index map of the last message is reused while the names stay
    the same bytes (the usual case), so a message costs two
    :meth:`struct.Struct.unpack_from` calls.  Returns plain tuples of floats;
    ``velocity`` is NaNs when the message carries none.
    """

    def __init__(self, names=JOINT_NAMES):
        self.names = tuple(names)
        self._key = None
        self._plan = None

    def _parse_names(self, data):
        """Offset after the names and the names, from a message's bytes."""
        off = 12  # encapsulation + stamp
        (length,) = _U32.unpack_from(data, off)  # frame_id
        off += 4 + length
        off += _pad(off - 4, 4)
        (count,) = _U32.unpack_from(data, off)
        off += 4
        if count > 4096:
            raise CdrError(f"JointState with {count} names")
        names = []
        for _ in range(count):
            off += _pad(off - 4, 4)
            (length,) = _U32.unpack_from(data, off)
            names.append(bytes(data[off + 4:off + 3 + length]).decode())
            off += 4 + length
        return off, names

    def _make_plan(self, data):
        """Offsets of the position/velocity fields and the joint order, from the names."""
        off, names = self._parse_names(data)
        index = {n: i for i, n in enumerate(names)}
        missing = [n for n in self.names if n not in index]
        if missing:
            raise CdrError(f"JointState lacks joint {missing[0]!r} (has {names})")
        n = len(names)
        pos_count = off + _pad(off - 4, 4)
        pos_data = pos_count + 4 + (_pad(pos_count, 8) if n else 0)  # pos_count + 4 - 4 == pos_count
        vel_count = pos_data + 8 * n
        vel_count += _pad(vel_count - 4, 4)
        vel_data = vel_count + 4 + (_pad(vel_count, 8) if n else 0)
        return (off, n, tuple(index[name] for name in self.names), pos_count, pos_data, vel_count,
                vel_data, struct.Struct(f"<{n}d"))

    def decode(self, data):
        """``(t [s], position tuple, velocity tuple)`` of one serialized JointState."""
        if len(data) < 16 or data[0] != 0 or data[1] != 1:
            raise CdrError(f"not a little-endian CDR JointState ({len(data)} bytes)")
        try:
            sec, nsec = _STAMP.unpack_from(data, 4)
            plan = self._plan
            if plan is None or data[12:plan[0]] != self._key:  # names changed (or first message)
                plan = self._plan = self._make_plan(data)
                self._key = bytes(data[12:plan[0]])
            _, n, idx, pos_count, pos_data, vel_count, vel_data, doubles = plan
            if _U32.unpack_from(data, pos_count)[0] != n:
                raise CdrError("JointState position length differs from name length")
            position = doubles.unpack_from(data, pos_data)
            if _U32.unpack_from(data, vel_count)[0] == n and n:
                velocity = doubles.unpack_from(data, vel_data)
                vel = tuple(velocity[i] for i in idx)
            else:
                vel = (math.nan,) * len(idx)
        except struct.error as exc:
            raise CdrError(f"truncated JointState: {exc}") from None
        return sec + nsec * 1e-9, tuple(position[i] for i in idx), vel
