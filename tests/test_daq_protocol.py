"""The Python codec and streaming parser: round trips, exact counters, fuzzing."""
import random

import pytest
from hypothesis import given, settings, strategies as st

from ipb_daq import protocol as P


def tele(seq, **kw):
    return P.Telemetry(seq=seq & 0xFFFF, t_us=(1000 * seq) & 0xFFFFFFFF, count_cart=(seq * 7) % 2**31 - 300,
                       count_pend=-(seq % 2**31), **kw)


def test_round_trip_and_sizes():
    t = P.Telemetry(65535, 2**32 - 1, -2**31, 2**31 - 1, 5, -400, 0x1FF, 1, 2, 3)
    parser = P.FrameParser()
    assert [P.unpack_telemetry(p) for p in parser.feed(b"\x00" + P.pack_telemetry(t))] == [t]
    assert len(P.pack_telemetry(t)) == P.TELEMETRY_WIRE_LEN == 33


@pytest.mark.parametrize("cmd", [P.set_voltage(-11.9994, 12.0), P.brake(), P.brake(0),
                                 P.clear_latch(), P.start_homing(-120)])
def test_command_round_trip(cmd):
    parser = P.FrameParser(lengths=dict(P.COMMAND_PAYLOAD_LEN), sequenced=False)
    (payload,) = parser.feed(b"\x00" + P.pack_command(cmd))
    assert P.unpack_command(payload) == cmd


@pytest.mark.parametrize("volts,supply,mv", [(30.0, 12.0, 12000), (-99.0, 40.0, -32767),
                                            (1.23449, 12.0, 1234)])
def test_set_voltage_clamps_to_supply_and_int16(volts, supply, mv):
    assert P.set_voltage(volts, supply).voltage_mv == mv


@pytest.mark.parametrize("bad", [lambda: P.set_voltage(1.0, 0.0), lambda: P.pack_command(P.brake(-1)),
                                 lambda: P.pack_command(P.Command(0x55)),
                                 lambda: P.pack_telemetry(P.Telemetry(70000, 0, 0, 0))])
def test_encoding_out_of_range_raises(bad):
    with pytest.raises(P.ProtocolError):
        bad()


def test_joining_mid_frame_skips_to_first_delimiter():
    wire = P.pack_telemetry(tele(1)) + P.pack_telemetry(tele(2))
    parser = P.FrameParser()
    out = parser.feed(wire[10:])
    assert [P.unpack_telemetry(p).seq for p in out] == [2]
    assert parser.stats.sync_bytes == P.TELEMETRY_WIRE_LEN - 10 - 1
    assert parser.stats.rejected() == 0


# ---- exact counters on streams whose every chunk has a known fate -----------------------

def corrupt_crc(rng, t):
    raw = bytearray(P.cobs_decode(P.pack_telemetry(t)[:-1]))
    raw[rng.randrange(1, len(raw))] ^= 1 << rng.randrange(8)   # 1 bit, never the type byte
    return P.cobs_encode(bytes(raw)) + b"\x00"


def build_stream(rng, n):
    """Returns (stream, expected stats dict, accepted sequence numbers)."""
    stream, want, accepted = bytearray(b"\x00"), dict.fromkeys(
        ["frames_ok", "truncated", "bad_crc", "bad_type", "bad_length", "oversize"], 0), []
    seq = 0
    for _ in range(n):
        kind = rng.choice(["ok", "ok", "ok", "crc", "cut", "skip", "long", "type", "pad"])
        if kind == "skip":
            seq += rng.randrange(1, 5)                              # firmware-side gap
            continue
        if kind == "pad":
            stream += b"\x00" * rng.randrange(1, 3)                 # empty chunks: ignored
            continue
        t = tele(seq)
        seq += 1
        if kind == "ok":
            stream += P.pack_telemetry(t)
            want["frames_ok"] += 1
            accepted.append(t.seq)
        elif kind == "crc":
            stream += corrupt_crc(rng, t)
            want["bad_crc"] += 1
        elif kind == "cut":
            wire = P.pack_telemetry(t)
            stream += wire[:rng.randrange(1, len(wire) - 1)] + b"\x00"
            want["truncated"] += 1
        elif kind == "long":
            stream += bytes(rng.randrange(1, 256) for _ in range(rng.randrange(33, 100))) + b"\x00"
            want["oversize"] += 1
        else:
            payload = bytes([0x5A]) + bytes(rng.randrange(256) for _ in range(28))
            stream += P.frame(payload)
            want["bad_type"] += 1
    gaps = [(b - a - 1) & 0xFFFF for a, b in zip(accepted, accepted[1:])]
    want["seq_gaps"] = sum(1 for g in gaps if g)
    want["frames_lost"] = sum(gaps)
    return bytes(stream), want, accepted


@pytest.mark.parametrize("seed", range(8))
def test_counters_exact_on_constructed_streams(seed):
    rng = random.Random(seed)
    stream, want, accepted = build_stream(rng, 400)
    parser = P.FrameParser()
    got, i = [], 0
    while i < len(stream):                                          # random read sizes
        n = rng.randrange(1, 80)
        got += parser.feed(stream[i:i + n])
        i += n
    assert [P.unpack_telemetry(p).seq for p in got] == accepted
    stats = parser.stats.as_dict()
    assert {k: stats[k] for k in want} == want
    assert stats["bytes_in"] == len(stream)


# ---- fuzzing: random, truncated and bit-flipped streams ---------------------------------

def expected_chunks(stream):
    parts = stream.split(b"\x00")[1:-1]                             # after sync, complete ones
    return sum(1 for p in parts if p)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.binary(max_size=2000), st.lists(st.integers(1, 200), max_size=20))
def test_random_bytes_never_raise_and_every_chunk_is_accounted(data, cuts):
    parser = P.FrameParser()
    i, out = 0, []
    for c in cuts:
        out += parser.feed(data[i:i + c])
        i += c
    out += parser.feed(data[i:])
    s = parser.stats
    assert s.frames_ok + s.rejected() == expected_chunks(data)
    for payload in out:                                             # anything accepted is sound
        assert P.frame(payload) in data
        P.unpack_telemetry(payload)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.integers(0, 2**32 - 1), st.integers(1, 40),
       st.lists(st.tuples(st.integers(0, 10**6), st.integers(0, 7)), max_size=12),
       st.integers(0, 40))
def test_bit_flips_and_truncation_never_accept_a_frame_not_sent(seed, n, flips, cut):
    sent = [P.pack_telemetry(tele(seed + k)) for k in range(n)]
    stream = bytearray(b"\x00" + b"".join(sent))
    for pos, bit in flips:
        stream[pos % len(stream)] ^= 1 << bit
    stream = bytes(stream[:len(stream) - cut])
    parser = P.FrameParser()
    out = parser.feed(stream)
    sent_payloads = {P.cobs_decode(w[:-1])[:-2] for w in sent}
    assert set(out) <= sent_payloads
    s = parser.stats
    assert s.frames_ok + s.rejected() == expected_chunks(stream)
    assert s.frames_ok == len(out)
    if not flips:
        assert s.rejected() == 0 and s.frames_lost == 0
