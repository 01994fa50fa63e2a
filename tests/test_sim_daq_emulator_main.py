"""The emulator's pty runner: arguments, ROS-style parameters, frames on the pty."""
import os
import time

import pytest

from ipb_daq import protocol as P
from ipb_sim.daq_emulator import FirmwareEmulator
from ipb_sim.daq_emulator_main import Lateness, PtyEndpoint, main, parse_args, run


def test_ros_parameters_override_options():
    a = parse_args(["--rig", "thesis", "--ros-args", "-p", "rig:=upgraded", "-p",
                    "initial_state:=[0.0, 3.1, 0.0, 0.0]", "-p", "hold_until_command:=true"])
    assert a.rig == "upgraded" and a.initial_state == [0.0, 3.1, 0.0, 0.0] and a.hold_until_command


@pytest.mark.parametrize("argv", [["--ros-args", "-p", "bogus:=1"], ["--rate", "0"],
                                  ["--ros-args", "-p", "initial_state:=[1, 2]"], ["--rig", "nope"],
                                  ["--realtime-priority", "100"], ["--ros-args", "-p", "realtime_priority:=-1"]])
def test_bad_input_is_one_line_and_exit_code_2(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ipb_sim emulator: error:")


def test_run_writes_paced_frames_and_reads_commands(tmp_path):
    link = str(tmp_path / "daq")
    ep = PtyEndpoint(link)
    host = os.open(link, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    try:
        emu = FirmwareEmulator("thesis", [0.0, 0.2, 0.0, 0.0])
        os.write(host, P.pack_command(P.set_voltage(3.0, 12.0)))
        late = Lateness()
        t0 = time.monotonic()
        stats = run(emu, ep, rate=1000.0, duration=0.2, lateness=late)
        elapsed = time.monotonic() - t0
        data = b""
        while True:
            try:
                chunk = os.read(host, 65536)
            except BlockingIOError:
                break
            if not chunk:
                break
            data += chunk
    finally:
        os.close(host)
        ep.close()
    frames = [P.unpack_telemetry(p) for p in P.FrameParser().feed(b"\x00" + data)]
    assert stats.sent == 200 and len(frames) == 200 and elapsed >= 0.19
    assert [f.seq for f in frames] == list(range(200))  # none skipped, even after a stall
    assert {b.t_us - a.t_us for a, b in zip(frames, frames[1:])} <= {999, 1000, 1001}
    assert frames[5].duty == 100                    # the command arrived through the pty ...
    assert frames[-1].has(P.FLAG_WATCHDOG)          # ... and was not repeated: watchdog brake
    assert late.n == 200 and late.percentile(50) >= 0
    assert not os.path.exists(link)                 # the link is removed on close


class _StallingEndpoint:
    """Collects frames; the ``stall_at``-th write stalls this process for ``stall_s``.

    ``commands`` maps a frame count to bytes the host "writes" once that many frames went out.
    """

    def __init__(self, stall_at, stall_s, commands=None):
        self.frames, self.stall_at, self.stall_s = [], stall_at, stall_s
        self.commands = dict(commands or {})

    def read(self):
        return self.commands.pop(len(self.frames), b"")

    def write(self, data):
        self.frames.append(data)
        if len(self.frames) == self.stall_at:
            time.sleep(self.stall_s)


def test_burst_after_a_stall_stops_at_the_duration():
    ep = _StallingEndpoint(stall_at=190, stall_s=0.05)  # 50 samples due, only 10 left
    stats = run(FirmwareEmulator("thesis", [0.0, 0.2, 0.0, 0.0]), ep, rate=1000.0, duration=0.2)
    assert stats.sent == 200 and len(ep.frames) == 200


def test_a_long_stall_slips_the_clock_instead_of_skipping_samples():
    """A 150 ms stall: 20 ms are caught up in a burst, 130 ms slip; no frame skipped."""
    ep = _StallingEndpoint(stall_at=50, stall_s=0.15)
    stats = run(FirmwareEmulator("thesis", [0.0, 0.2, 0.0, 0.0]), ep, rate=1000.0, duration=0.3,
                max_burst_s=0.02)
    frames = [P.unpack_telemetry(p) for p in P.FrameParser().feed(b"\x00" + b"".join(ep.frames))]
    assert [f.seq for f in frames] == list(range(300))
    assert {b.t_us - a.t_us for a, b in zip(frames, frames[1:])} <= {999, 1000, 1001}
    assert stats.slips >= 1 and stats.slipped_s >= 0.1
    assert stats.realtime_factor < 0.8  # 0.3 s of firmware time took >= 0.43 s


def test_commands_are_read_before_every_sample_of_a_burst():
    """The watchdog (50 ms) must not trip inside a catch-up burst while the host commands."""
    cmd = P.pack_command(P.set_voltage(3.0, 12.0))
    # a stall at frame 20, then (as the host keeps writing) a command before every burst sample
    ep = _StallingEndpoint(stall_at=20, stall_s=0.2, commands={k: cmd for k in range(0, 200)})
    run(FirmwareEmulator("thesis", [0.0, 0.2, 0.0, 0.0]), ep, rate=1000.0, duration=0.2,
        max_burst_s=0.04)
    frames = [P.unpack_telemetry(p) for p in P.FrameParser().feed(b"\x00" + b"".join(ep.frames))]
    assert not any(f.has(P.FLAG_WATCHDOG) for f in frames[1:])


def test_a_run_that_sent_nothing_says_so_without_nan():
    from ipb_sim.daq_emulator_main import RunStats

    assert RunStats(rate=1000.0).describe() == "0 frames (no real-time factor)"


@pytest.mark.parametrize("brakes_after, waited, stops", [(1, 0.0, True), (0, 0.0, False), (0, 1.0, True)])
def test_the_emulator_serves_on_after_a_stop_until_the_hosts_brake(brakes_after, waited, stops, monkeypatch):
    """Like the firmware, it outlives its host: a stop ends it once the bridge braked (or LINGER_S)."""
    from ipb_sim import daq_emulator_main as m

    class Emu:
        brake_commands = 0

    emu, stopping, now = Emu(), [], [100.0]
    monkeypatch.setattr(m.time, "monotonic", lambda: now[0])
    stop = m.StopWhenHostDone(emu, stopping)
    assert stop() is False  # no stop asked
    stopping.append("SIGINT")
    assert stop() is False  # asked: wait for the brake
    emu.brake_commands += brakes_after
    now[0] += waited * m.StopWhenHostDone.LINGER_S
    assert stop() is stops


def test_the_emulator_counts_the_brakes_it_accepted():
    emu = FirmwareEmulator("thesis", [0.0, 0.0, 0.0, 0.0])
    emu.receive(P.pack_command(P.set_voltage(1.0, emu.supply)), 1000)
    assert (emu.brake_commands, emu.last_command) == (0, P.CMD_SET_VOLTAGE)
    emu.receive(P.pack_command(P.brake()), 2000)
    assert (emu.brake_commands, emu.last_command) == (1, P.CMD_BRAKE)
