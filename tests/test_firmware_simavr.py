"""The built firmware in simavr (cycle-accurate ATmega2560): injected encoder edges,
limit switches and commands, telemetry decoded with the Python codec."""
import shutil
import subprocess
from pathlib import Path

import pytest

from ipb_daq import protocol as P

ROOT = Path(__file__).resolve().parents[1]
HARNESS = ROOT / "firmware" / "sim" / "fw_sim.c"
SIMAVR_H = Path("/usr/include/simavr/sim_avr.h")
CORE = Path("/usr/share/arduino/hardware/arduino/avr/cores/arduino/Arduino.h")
OCR1AL, OCR1AH, PORTH = 0x88, 0x89, 0x102
INA, INB = 1 << 4, 1 << 5

pytestmark = pytest.mark.skipif(
    shutil.which("avr-gcc") is None or not CORE.exists() or not SIMAVR_H.exists()
    or shutil.which("gcc") is None,
    reason="needs gcc-avr, avr-libc, arduino-core-avr and libsimavr-dev (apt)")

# Inputs after the firmware's setup(): switches released (NC contact closed = LOW),
# driver OK (EN/DIAG high), encoder channels low, one pin at a time.
INIT = ["run 3000", "pin D 0 0", "pin D 1 0", "pin B 6 1", "pin D 3 0", "run 50", "pin D 2 0",
        "run 50", "pin E 5 0", "run 50", "pin E 4 0", "run 3000"]


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    out = tmp_path_factory.mktemp("simavr")
    build = subprocess.run(["bash", str(ROOT / "firmware" / "build.sh"), str(out / "fw")],
                           capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stderr
    exe = out / "fw_sim"
    # libsimavr needs libelf; Debian ships its runtime (libelf1) but the -dev symlink only
    # with libelf-dev, so link the versioned name
    cc = subprocess.run(["gcc", "-O2", "-I/usr/include/simavr", "-o", str(exe), str(HARNESS),
                         "-lsimavr", "-l:libelf.so.1"], capture_output=True, text=True)
    if cc.returncode != 0:
        pytest.skip(f"cannot build the simavr harness: {cc.stderr[-300:]}")

    def run(lines):
        tele = out / "tele.bin"
        res = subprocess.run([str(exe), str(out / "fw" / "ipb_daq_fw.elf"), str(tele)],
                             input="\n".join(INIT + lines) + "\n", capture_output=True, text=True,
                             timeout=300)
        assert res.returncode == 0, res.stderr
        parser = P.FrameParser()
        frames = [P.unpack_telemetry(p) for p in parser.feed(tele.read_bytes())]
        peeks = [int(line.split()[2]) for line in res.stdout.splitlines() if line.startswith("peek")]
        return frames, parser.stats, peeks
    return run


def cmd_hex(c):
    return "send " + P.pack_command(c).hex()


def test_stream_is_1khz_with_consecutive_sequence_and_valid_crc(sim):
    frames, stats, _ = sim(["run 30000"])
    assert stats.rejected() == 0 and stats.frames_lost == 0
    assert [f.seq for f in frames] == list(range(len(frames))) and len(frames) >= 35
    dt = [b.t_us - a.t_us for a, b in zip(frames, frames[1:])]
    # slots are exactly 1 ms apart; the sample is taken when the loop gets there (< 16 us late)
    assert max(abs(d - 1000) for d in dt) <= 16
    assert abs(frames[-1].t_us - frames[0].t_us - 1000 * (len(frames) - 1)) <= 16
    assert all(f.has(P.FLAG_WATCHDOG) for f in frames)  # no command yet: braked


@pytest.mark.parametrize("period_us", [20, 12])
def test_edges_counted_exactly_and_illegal_jump_reported(sim, period_us):
    # 20 us between edges (50 000 edges/s): counts exact, 1 kHz stream intact;
    # 12 us (83 000 edges/s): counts still exact, the stream may skip a slot (a counted gap)
    frames, stats, _ = sim(["run 2000", f"quad D 3 2 2000 {period_us}",
                            f"quad E 5 4 -1500 {period_us}", "run 2000", "jump D 3 2", "run 2000"])
    before, after = frames[5], frames[-1]
    assert after.count_pend - before.count_pend == 2000
    assert after.count_cart - before.count_cart == -1500
    assert after.err_pend - before.err_pend == 1 and after.err_cart == before.err_cart
    assert stats.rejected() == 0
    assert stats.frames_lost == 0 if period_us == 20 else stats.frames_lost < 10


def test_voltage_watchdog_and_limit_brake_from_the_isr(sim):
    keep = [cmd_hex(P.clear_latch())]
    for _ in range(5):
        keep += [cmd_hex(P.set_voltage(6.0, 12.0)), "run 10000"]
    lines = keep + ["peek 88", "peek 89", "peek 102",        # driving: OCR1A = 200, INA high
                    "run 60000", "peek 88", "peek 89", "peek 102"]   # stale: watchdog brake
    # right switch: braked within 40 us (measured worst case about 26 us, see PROTOCOL.md)
    lines += [cmd_hex(P.set_voltage(6.0, 12.0)), "run 3000", "pin D 1 1", "run 40",
              "peek 88", "peek 89", "peek 102", "run 3000"]
    frames, stats, peeks = sim(lines)
    drive, stale, limit = peeks[0:3], peeks[3:6], peeks[6:9]
    assert drive[0] + 256 * drive[1] == 200 and drive[2] & INA and not drive[2] & INB
    assert stale[0] + 256 * stale[1] == 400 and not stale[2] & (INA | INB)
    assert limit[0] + 256 * limit[1] == 400 and not limit[2] & (INA | INB)
    driving = [f for f in frames if f.duty == 200]
    assert driving and not any(f.has(P.FLAG_WATCHDOG) for f in driving)
    assert any(f.has(P.FLAG_WATCHDOG) and f.duty == 0 for f in frames[len(driving):])
    last = frames[-1]
    assert last.has(P.FLAG_LATCH_RIGHT) and last.has(P.FLAG_LIMIT_RIGHT) and last.duty == 0
    assert last.rx_bad == 0 and stats.rejected() == 0


def test_homing_helper_stops_at_its_switch_and_captures_the_count(sim):
    lines = [cmd_hex(P.clear_latch())]
    for _ in range(3):
        lines += [cmd_hex(P.start_homing(-120)), "run 10000"]
    lines += ["quad E 5 4 -300 20", cmd_hex(P.start_homing(-120)), "run 2000",
              "pin D 0 1", "run 40", "peek 88", "peek 89", "peek 102", "run 3000"]
    frames, stats, peeks = sim(lines)
    homing = [f for f in frames if f.has(P.FLAG_HOMING)]
    assert homing and all(f.duty == -120 for f in homing[1:])
    last = frames[-1]
    assert last.has(P.FLAG_HOMING_DONE) and last.has(P.FLAG_LATCH_LEFT) and not last.has(P.FLAG_HOMING)
    assert last.limit_count == last.count_cart == homing[0].count_cart - 300
    assert peeks[0] + 256 * peeks[1] == 400 and not peeks[2] & (INA | INB)


def test_limit_brakes_within_40_us_at_every_phase_of_the_loop(sim):
    """An edge during the main loop's masked safety update must not wait for the next poll."""
    worst = 0.0
    for offset in range(0, 1000, 13):                 # 77 phases across the 1 ms sample loop
        lines = [cmd_hex(P.clear_latch())]
        for _ in range(3):
            lines += [cmd_hex(P.set_voltage(6.0, 12.0)), "run 10000"]
        lines += [f"run {offset}", "pin D 1 1"]
        lines += ["run 1", "peek 88", "peek 89", "peek 102"] * 40
        _, _, peeks = sim(lines)
        trace = list(zip(peeks[0::3], peeks[1::3], peeks[2::3]))
        braked = [i for i, (lo, hi, ph) in enumerate(trace) if lo + 256 * hi == 400 and not ph & (INA | INB)]
        assert braked, f"no brake within 40 us at phase {offset} us"
        worst = max(worst, braked[0] + 1)
    assert worst <= 40


def test_driver_fault_pin_brakes_and_is_reported(sim):
    lines = [cmd_hex(P.clear_latch())]
    for _ in range(3):
        lines += [cmd_hex(P.set_voltage(-6.0, 12.0)), "run 5000"]
    lines += ["pin B 6 0", cmd_hex(P.set_voltage(-6.0, 12.0)), "run 2000", "peek 88", "peek 89",
              "peek 102"]
    frames, _, peeks = sim(lines)
    assert any(f.duty == -200 for f in frames)
    last = frames[-1]
    assert last.has(P.FLAG_DRIVER_FAULT) and last.has(P.FLAG_BRAKING) and last.duty == 0
    assert peeks[0] + 256 * peeks[1] == 400 and not peeks[2] & (INA | INB)
