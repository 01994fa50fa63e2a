"""The firmware's command receiver and COBS decoder under ASan/UBSan on random streams."""
import random
import shutil
import subprocess
from pathlib import Path

import pytest

from ipb_daq import protocol as P

FW = Path(__file__).resolve().parents[1] / "firmware"


@pytest.fixture(scope="module")
def fuzzer(tmp_path_factory):
    if shutil.which("gcc") is None:
        pytest.skip("needs gcc")
    exe = tmp_path_factory.mktemp("fuzz") / "fuzz_rx"
    src = [str(FW / "host" / "fuzz_rx.c")] + sorted(str(p) for p in (FW / "ipb_daq_fw" / "src").glob("*.c"))
    res = subprocess.run(["gcc", "-std=c99", "-O1", "-g", "-fsanitize=address,undefined",
                          "-fno-sanitize-recover=all", "-o", str(exe)] + src,
                         capture_output=True, text=True)
    if res.returncode != 0:
        pytest.skip(f"gcc cannot build with sanitizers here: {res.stderr[-300:]}")
    return exe


def stream(rng, n_segments):
    """Random segments: valid commands, corrupted/cut commands, long garbage; returns (bytes, valid)."""
    out, valid = bytearray(b"\x00"), 0
    for _ in range(n_segments):
        kind = rng.choice(["ok", "flip", "cut", "garbage", "zeros", "long"])
        wire = P.pack_command(rng.choice([P.set_voltage(rng.uniform(-12, 12), 12.0), P.brake(),
                                          P.clear_latch(), P.start_homing(rng.randint(1, 400))]))
        if kind == "ok":
            out += wire
            valid += 1
        elif kind == "flip":
            b = bytearray(wire)
            b[rng.randrange(len(b) - 1)] ^= 1 << rng.randrange(8)
            out += b
        elif kind == "cut":
            out += wire[:rng.randrange(1, len(wire) - 1)]
        elif kind == "garbage":
            out += bytes(rng.randrange(256) for _ in range(rng.randrange(1, 40)))
        elif kind == "zeros":
            out += b"\x00" * rng.randrange(1, 5)
        else:
            out += bytes(rng.randrange(1, 256) for _ in range(rng.randrange(100, 2000)))
        if kind != "ok":
            out += b"\x00"                       # resynchronise: the next frame must count
    return bytes(out), valid


@pytest.mark.parametrize("seed", range(6))
def test_random_streams_are_memory_safe_and_valid_frames_survive(fuzzer, seed):
    data, valid = stream(random.Random(seed), 2000)
    res = subprocess.run([str(fuzzer)], input=data, capture_output=True, timeout=120)
    assert res.returncode == 0, res.stderr.decode()[-2000:]
    accepted = int(res.stdout.split()[1])
    # every intact frame after a delimiter is accepted and nothing else (a 1-bit flip in a
    # data byte is always caught by the CRC; these seeds hit no 2^-16 coincidence)
    assert accepted == valid
