"""The DAQ serial protocol: COBS framing, CRC-16/CCITT-FALSE, messages.

Python twin of ``firmware/ipb_daq_fw/src/ipb_proto.[ch]`` (the tests check
both against each other byte for byte); ``firmware/PROTOCOL.md`` is the prose
specification.  Every message on the wire is::

    COBS(payload || crc16(payload) big-endian) || 0x00

``payload[0]`` is the message type, multi-byte fields are little-endian.
The CRC is CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no
final xor), which is :func:`binascii.crc_hqx` started at 0xFFFF.
"""
import binascii
import struct
from dataclasses import dataclass, field
from ipb_msgs.errors import IpbError

CRC_INIT = 0xFFFF
CRC_LEN = 2

MSG_TELEMETRY = 0xA1
CMD_SET_VOLTAGE = 0x01
CMD_BRAKE = 0x02
CMD_CLEAR_LATCH = 0x03
CMD_START_HOMING = 0x04

FLAG_LIMIT_LEFT = 1 << 0
FLAG_LIMIT_RIGHT = 1 << 1
FLAG_LATCH_LEFT = 1 << 2
FLAG_LATCH_RIGHT = 1 << 3
FLAG_DRIVER_FAULT = 1 << 4
FLAG_WATCHDOG = 1 << 5
FLAG_BRAKING = 1 << 6
FLAG_HOMING = 1 << 7
FLAG_HOMING_DONE = 1 << 8

#: seq, t_us, count_cart, count_pend, limit_count, duty, flags, err_cart, err_pend, rx_bad
_TELEMETRY = struct.Struct("<BHIiiihHHHH")
TELEMETRY_PAYLOAD_LEN = _TELEMETRY.size  # 29 bytes

#: Payload length (type byte included, CRC excluded) of each command type.
COMMAND_PAYLOAD_LEN = {CMD_SET_VOLTAGE: 5, CMD_BRAKE: 3, CMD_CLEAR_LATCH: 1, CMD_START_HOMING: 3}
TELEMETRY_LENGTHS = {MSG_TELEMETRY: TELEMETRY_PAYLOAD_LEN}

DUTY_MAX = 400  #: VNH5019 full scale in the Pololu library's units


class ProtocolError(IpbError, ValueError):
    """A message cannot be encoded (field out of range) or decoded."""


def wire_length(payload_len):
    """Bytes on the wire for a payload of ``payload_len`` bytes (CRC, COBS, delimiter)."""
    body = payload_len + CRC_LEN
    return body + 1 + body // 254 + 1


TELEMETRY_WIRE_LEN = wire_length(TELEMETRY_PAYLOAD_LEN)  # 33 bytes


def crc16(data, crc=CRC_INIT):
    """CRC-16/CCITT-FALSE of ``data`` (``crc16(b"123456789") == 0x29B1``)."""
    return binascii.crc_hqx(bytes(data), crc)


def cobs_encode(data):
    """COBS-encode ``data`` (no delimiter appended); same bytes as the C encoder."""
    data = bytes(data)
    if len(data) < 254:
        # no block can reach 254 bytes: every zero-free run is one block (fast path)
        return b"".join(bytes((len(run) + 1,)) + run for run in data.split(b"\x00"))
    return bytes(_cobs_encode_exact(data))


def _cobs_encode_exact(data):
    # One pass; a 254-byte run without zeros closes its block with code 0xFF.
    out = bytearray([0])
    code_at = 0
    code = 1
    n = len(data)
    for i, b in enumerate(data):
        if b == 0:
            out[code_at] = code
            code_at = len(out)
            out.append(0)
            code = 1
        else:
            out.append(b)
            code += 1
            if code == 0xFF and i + 1 < n:
                out[code_at] = code
                code_at = len(out)
                out.append(0)
                code = 1
    out[code_at] = code
    return out


def cobs_decode(data):
    """Decode one COBS frame (no delimiter); None if a code byte runs past the end or a zero is inside."""
    out = bytearray()
    i = 0
    n = len(data)
    while i < n:
        code = data[i]
        if code == 0 or i + code > n:
            return None
        block = data[i + 1:i + code]
        if 0 in block:
            return None
        out += block
        i += code
        if code != 0xFF and i < n:
            out.append(0)
    return bytes(out)


def frame(payload):
    """Wire bytes of ``payload``: COBS(payload || CRC) || 0x00."""
    payload = bytes(payload)
    return cobs_encode(payload + crc16(payload).to_bytes(2, "big")) + b"\x00"


@dataclass(frozen=True)
class Telemetry:
    """One firmware sample (see ``ipb_telemetry_t``)."""

    seq: int            #: sample number, wraps at 2**16
    t_us: int           #: firmware micros() [us], wraps at 2**32
    count_cart: int     #: cart encoder, x4 [counts]
    count_pend: int     #: pendulum encoder, x4 [counts]
    limit_count: int = 0  #: cart count captured at the last latch [counts]
    duty: int = 0       #: applied duty -400..400
    flags: int = 0      #: FLAG_* bits
    err_cart: int = 0   #: illegal cart transitions, wraps at 2**16
    err_pend: int = 0   #: illegal pendulum transitions, wraps at 2**16
    rx_bad: int = 0     #: commands the firmware rejected, wraps at 2**16

    def has(self, flag):
        """True if FLAG_* bit ``flag`` is set."""
        return bool(self.flags & flag)


def pack_telemetry(t):
    """Wire frame of a :class:`Telemetry` (raises ProtocolError if a field is out of range)."""
    try:
        payload = _TELEMETRY.pack(MSG_TELEMETRY, t.seq, t.t_us, t.count_cart, t.count_pend,
                                  t.limit_count, t.duty, t.flags, t.err_cart, t.err_pend, t.rx_bad)
    except struct.error as exc:
        raise ProtocolError(f"telemetry field out of range: {exc}") from None
    return frame(payload)


def unpack_telemetry(payload):
    """:class:`Telemetry` from a CRC-checked payload of TELEMETRY_PAYLOAD_LEN bytes."""
    if len(payload) != TELEMETRY_PAYLOAD_LEN or payload[0] != MSG_TELEMETRY:
        raise ProtocolError("not a telemetry payload")
    return Telemetry(*_TELEMETRY.unpack(payload)[1:])


@dataclass(frozen=True)
class Command:
    """A host -> firmware command (see ``ipb_command_t``); use the constructors below."""

    type: int
    voltage_mv: int = 0  #: SET_VOLTAGE armature voltage [mV]
    supply_mv: int = 0   #: SET_VOLTAGE driver supply [mV]
    brake: int = 0       #: BRAKE duty 0..400
    duty: int = 0        #: START_HOMING duty -400..400


def set_voltage(volts, supply_volts):
    """SET_VOLTAGE for ``volts`` [V] on a ``supply_volts`` [V] supply (voltage clamped to +-supply)."""
    if not 0.0 < supply_volts <= 65.535:
        raise ProtocolError(f"supply voltage {supply_volts!r} V outside (0, 65.535]")
    limit = min(supply_volts, 32.767)
    v = max(-limit, min(limit, float(volts)))
    return Command(CMD_SET_VOLTAGE, voltage_mv=int(round(v * 1000.0)),
                   supply_mv=int(round(supply_volts * 1000.0)))


def brake(duty=DUTY_MAX):
    """BRAKE with brake duty ``duty`` (0..400; 400 = full brake)."""
    return Command(CMD_BRAKE, brake=int(duty))


def clear_latch():
    """CLEAR_LATCH: release both limit latches."""
    return Command(CMD_CLEAR_LATCH)


def start_homing(duty):
    """START_HOMING at ``duty`` (sign = direction, +x towards the right switch)."""
    return Command(CMD_START_HOMING, duty=int(duty))


def pack_command(c):
    """Wire frame of a :class:`Command`."""
    try:
        if c.type == CMD_SET_VOLTAGE:
            payload = struct.pack("<BhH", c.type, c.voltage_mv, c.supply_mv)
        elif c.type == CMD_BRAKE:
            payload = struct.pack("<BH", c.type, c.brake)
        elif c.type == CMD_START_HOMING:
            payload = struct.pack("<Bh", c.type, c.duty)
        elif c.type == CMD_CLEAR_LATCH:
            payload = bytes([c.type])
        else:
            raise ProtocolError(f"unknown command type {c.type!r}")
    except struct.error as exc:
        raise ProtocolError(f"command field out of range: {exc}") from None
    return frame(payload)


def unpack_command(payload):
    """:class:`Command` from a CRC-checked command payload."""
    kind = payload[0]
    if COMMAND_PAYLOAD_LEN.get(kind) != len(payload):
        raise ProtocolError("not a command payload")
    if kind == CMD_SET_VOLTAGE:
        _, v, s = struct.unpack("<BhH", payload)
        return Command(kind, voltage_mv=v, supply_mv=s)
    if kind == CMD_BRAKE:
        return Command(kind, brake=struct.unpack("<BH", payload)[1])
    if kind == CMD_START_HOMING:
        return Command(kind, duty=struct.unpack("<Bh", payload)[1])
    return Command(kind)


@dataclass
class ParserStats:
    """What a :class:`FrameParser` saw.  Every delimiter-terminated non-empty
    chunk after synchronisation lands in exactly one of ``frames_ok``,
    ``truncated``, ``bad_crc``, ``bad_type``, ``bad_length``, ``oversize``."""

    bytes_in: int = 0
    sync_bytes: int = 0   #: bytes before the first delimiter (joined mid-frame)
    frames_ok: int = 0
    truncated: int = 0    #: COBS runs past the end, or shorter than its type needs
    bad_crc: int = 0      #: right type and length, CRC mismatch
    bad_type: int = 0     #: unknown message type
    bad_length: int = 0   #: longer than its type needs
    oversize: int = 0     #: chunk longer than any valid frame (delimiter lost)
    seq_gaps: int = 0     #: number of jumps in the sequence number
    frames_lost: int = 0  #: sequence numbers missing (modulo 2**16)

    def rejected(self):
        """Chunks not accepted."""
        return self.truncated + self.bad_crc + self.bad_type + self.bad_length + self.oversize

    def as_dict(self):
        return dict(self.__dict__)


@dataclass
class FrameParser:
    """Streaming parser: feed it any bytes, get CRC-checked payloads back.

    It never raises on input; memory is bounded by the longest valid frame.
    Bytes before the first 0x00 are skipped (the port was opened mid-frame).

    Parameters
    ----------
    lengths : dict
        Message type -> payload length (type byte included, CRC excluded).
    sequenced : bool
        Track the u16 sequence number at payload[1:3] for gap counting.
    start_synced : bool
        Treat the first bytes as a frame start (the firmware's command
        receiver does: the host's first frame must not be lost).
    """

    lengths: dict = field(default_factory=lambda: dict(TELEMETRY_LENGTHS))
    sequenced: bool = True
    start_synced: bool = False
    stats: ParserStats = field(default_factory=ParserStats)

    def __post_init__(self):
        self._max_chunk = wire_length(max(self.lengths.values())) - 1
        self._pending = bytearray()
        self._overflow = False
        self._synced = self.start_synced
        self._last_seq = None

    def resync(self):
        """Forget partial data and the sequence (new connection)."""
        self._pending.clear()
        self._overflow = False
        self._synced = self.start_synced
        self._last_seq = None

    def feed(self, data):
        """Consume ``data``; returns the list of accepted payloads (bytes, CRC stripped)."""
        self.stats.bytes_in += len(data)
        out = []
        parts = bytes(data).split(b"\x00")
        for i, part in enumerate(parts):
            last = i == len(parts) - 1
            if len(self._pending) + len(part) > self._max_chunk:
                if not self._synced:
                    self.stats.sync_bytes += len(self._pending) + len(part)
                self._pending.clear()
                self._overflow = True
            else:
                self._pending += part
            if last:
                break
            self._end_chunk(out)
        return out

    def _end_chunk(self, out):
        chunk = bytes(self._pending)
        overflow = self._overflow
        self._pending.clear()
        self._overflow = False
        if not self._synced:
            self._synced = True
            self.stats.sync_bytes += len(chunk)  # an overflowed head was counted when dropped
            return
        if overflow:
            self.stats.oversize += 1
            return
        if not chunk:
            return
        payload = self._classify(chunk)
        if payload is None:
            return
        self.stats.frames_ok += 1
        if self.sequenced:
            seq = payload[1] | (payload[2] << 8)
            if self._last_seq is not None:
                missing = (seq - self._last_seq - 1) & 0xFFFF
                if missing:
                    self.stats.seq_gaps += 1
                    self.stats.frames_lost += missing
            self._last_seq = seq
        out.append(payload)

    def _classify(self, chunk):
        decoded = cobs_decode(chunk)
        if decoded is None or len(decoded) < 1 + CRC_LEN:
            self.stats.truncated += 1
            return None
        want = self.lengths.get(decoded[0])
        if want is None:
            self.stats.bad_type += 1
            return None
        have = len(decoded) - CRC_LEN
        if have < want:
            self.stats.truncated += 1
            return None
        if have > want:
            self.stats.bad_length += 1
            return None
        payload = decoded[:want]
        if crc16(payload) != int.from_bytes(decoded[want:], "big"):
            self.stats.bad_crc += 1
            return None
        return payload
