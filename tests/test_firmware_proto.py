"""Firmware protocol C code against the Python codec: CRC, COBS, telemetry, commands."""
import random
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings, strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "firmware" / "host"))
import fwlib  # noqa: E402

from ipb_daq import protocol as P  # noqa: E402

def lib():
    """The compiled firmware C, built once per process (hypothesis tests cannot take fixtures)."""
    try:
        return fwlib.shared_build()
    except fwlib.BuildError as exc:
        pytest.skip(f"host C compiler unavailable: {exc}")


def test_crc_check_value():
    # CRC-16/CCITT-FALSE catalogue check value
    assert lib().crc16(b"123456789") == 0x29B1 == P.crc16(b"123456789")


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=600))
def test_crc_and_cobs_c_equal_python(data):
    L = lib()
    assert L.crc16(data) == P.crc16(data)
    enc = L.cobs_encode(data)
    assert enc == P.cobs_encode(data)
    assert 0 not in enc
    assert L.cobs_decode(enc) == data == P.cobs_decode(enc)


@pytest.mark.parametrize("data,encoded", [
    (b"", b"\x01"),
    (b"\x00", b"\x01\x01"),
    (b"\x00\x00", b"\x01\x01\x01"),
    (b"\x11\x22\x00\x33", b"\x03\x11\x22\x02\x33"),
    (bytes(range(1, 255)), b"\xff" + bytes(range(1, 255))),
    (bytes(range(1, 256)), b"\xff" + bytes(range(1, 255)) + b"\x02\xff"),
])
def test_cobs_reference_vectors(data, encoded):
    assert lib().cobs_encode(data) == encoded == P.cobs_encode(data)


@pytest.mark.parametrize("bad", [b"\x05\x11\x22", b"\x00", b"\x02\x00"])
def test_cobs_decode_rejects_overrun_and_inner_zero(bad):
    assert lib().cobs_decode(bad) is None and P.cobs_decode(bad) is None


telemetry = st.builds(
    P.Telemetry, seq=st.integers(0, 0xFFFF), t_us=st.integers(0, 2**32 - 1),
    count_cart=st.integers(-2**31, 2**31 - 1), count_pend=st.integers(-2**31, 2**31 - 1),
    limit_count=st.integers(-2**31, 2**31 - 1), duty=st.integers(-400, 400),
    flags=st.integers(0, 0x1FF), err_cart=st.integers(0, 0xFFFF), err_pend=st.integers(0, 0xFFFF),
    rx_bad=st.integers(0, 0xFFFF))


@settings(max_examples=200, deadline=None)
@given(telemetry)
def test_c_telemetry_frame_equals_python_and_decodes(t):
    wire = lib().pack_telemetry(**t.__dict__)
    assert len(wire) == P.TELEMETRY_WIRE_LEN == 33
    assert wire == P.pack_telemetry(t)
    parser = P.FrameParser()
    payloads = parser.feed(b"\x00" + wire)
    assert [P.unpack_telemetry(p) for p in payloads] == [t]


commands = st.one_of(
    st.builds(P.Command, type=st.just(P.CMD_SET_VOLTAGE), voltage_mv=st.integers(-32768, 32767),
              supply_mv=st.integers(0, 0xFFFF)),
    st.builds(P.Command, type=st.just(P.CMD_BRAKE), brake=st.integers(0, 0xFFFF)),
    st.just(P.clear_latch()),
    st.builds(P.Command, type=st.just(P.CMD_START_HOMING), duty=st.integers(-32768, 32767)))


@settings(max_examples=200, deadline=None)
@given(commands)
def test_python_command_parsed_by_c_receiver(c):
    L = lib()
    wire = P.pack_command(c)
    assert wire == L.pack_command(**c.__dict__)
    rx = fwlib.Rx()
    L.lib.ipb_rx_init(rx)
    got = fwlib.CommandC()
    results = [L.lib.ipb_rx_feed(rx, b, got) for b in wire]
    assert results == [0] * (len(wire) - 1) + [1]
    assert P.Command(got.type, got.voltage_mv, got.supply_mv, got.brake, got.duty) == c
    assert rx.bad == 0


@pytest.mark.parametrize("seed", range(5))
def test_c_receiver_counts_corrupt_commands_exactly(seed):
    """Valid, CRC-corrupted, truncated and overlong frames in a row: only valid ones pass."""
    L = lib()
    rng = random.Random(seed)
    rx = fwlib.Rx()
    L.lib.ipb_rx_init(rx)
    got = fwlib.CommandC()
    stream, n_ok, n_bad = bytearray(), 0, 0
    for _ in range(200):
        c = P.set_voltage(rng.uniform(-12, 12), 12.0)
        kind = rng.choice(["ok", "crc", "cut", "long"])
        if kind == "ok":
            stream += P.pack_command(c)
            n_ok += 1
        elif kind == "crc":
            payload = bytearray(P.pack_command(c))
            # flip one bit of an argument byte in the decoded payload, re-frame with the old CRC
            raw = bytearray(P.cobs_decode(bytes(payload[:-1])))
            raw[rng.randrange(1, 5)] ^= 1 << rng.randrange(8)
            stream += P.cobs_encode(bytes(raw)) + b"\x00"
            n_bad += 1
        elif kind == "cut":
            wire = P.pack_command(c)
            stream += wire[:rng.randrange(1, len(wire) - 1)] + b"\x00"
            n_bad += 1
        else:
            stream += bytes(rng.randrange(1, 256) for _ in range(40)) + b"\x00"
            n_bad += 1
    accepted = sum(L.lib.ipb_rx_feed(rx, b, got) for b in bytes(stream))
    assert (accepted, rx.bad) == (n_ok, n_bad)
