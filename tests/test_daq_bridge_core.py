"""Bridge logic without ROS: emulator frames -> samples, diagnostics, command policy."""
import math

import numpy as np
import pytest

from ipb_daq import protocol as P
from ipb_daq.bridge_core import (BridgeError, CommandPolicy, DiagnosticsJudge, TelemetryDecoder,
                                 flag_names)
from ipb_daq.conversions import CountScale
from ipb_daq.emulator import FirmwareEmulator
from ipb_msgs.rig import load_rig


def decoder():
    return TelemetryDecoder(CountScale.from_rig(load_rig("thesis")), velocity_cutoff_hz=30.0)


def test_samples_follow_the_emulated_plant():
    emu = FirmwareEmulator("thesis", [0.1, 0.5, 0.0, 0.0])
    dec = decoder()
    samples, truth = [], []
    dec.feed(b"\x00", 999.0)                        # the firmware's boot delimiter
    for k in range(1500):
        wire = emu.step(1000 * k)
        samples += dec.feed(wire, 1000.0 + k * 1e-3 + 3e-4)
        truth.append(emu.state.copy())
    truth = np.array(truth)[-len(samples):]
    pos = np.array([s.position for s in samples])
    steps = dec.scale.x_step, dec.scale.theta_step
    assert np.all(np.abs(pos - truth[:, :2]) <= np.array(steps) / 2 + 1e-12)
    vel = np.array([s.velocity for s in samples])
    # a 30 Hz first-order filter delays by 1/(2 pi 30) = 5.3 ms (+ half a sample)
    lag = 6
    err = vel[500:, 1] - truth[500 - lag:-lag, 3]
    assert np.sqrt(np.mean(err ** 2)) < 0.1
    stamps = np.array([s.stamp for s in samples])
    assert np.allclose(np.diff(stamps), 1e-3, atol=1e-6)
    assert dec.diagnostics()["parser_frames_ok"] == len(samples) == 1500


def test_garbage_between_frames_is_counted_never_published():
    emu = FirmwareEmulator("thesis")
    dec = decoder()
    good = [emu.step(1000 * k) for k in range(4)]
    stream = b"\x00" + good[0] + b"\x13\x37garbage\x00" + good[1][:12] + b"\x00" + good[3]
    out = dec.feed(stream, 5.0)
    assert [s.telemetry.seq for s in out] == [0, 3]
    d = dec.diagnostics()
    assert d["parser_frames_lost"] == 2 and d["parser_seq_gaps"] == 1
    assert d["parser_truncated"] + d["parser_bad_type"] + d["parser_bad_crc"] == 2


def test_reset_link_restarts_sequence_and_clock():
    emu = FirmwareEmulator("thesis")
    dec = decoder()
    dec.feed(b"\x00" + emu.step(0) + emu.step(1000), 1.0)
    dec.reset_link()
    emu.seq = 500
    dec.feed(b"\x00" + emu.step(2000), 1.002)
    assert dec.diagnostics()["parser_frames_lost"] == 0 and dec.connections == 1


def test_flag_names():
    assert flag_names(P.FLAG_WATCHDOG | P.FLAG_LATCH_LEFT) == ["latch_left", "watchdog"]


def test_command_policy_keepalive_then_one_brake_then_silence():
    pol = CommandPolicy(12.0, command_timeout=0.105, keepalive_period=0.02)
    assert pol.on_tick(0.0) is None                                # nothing before any command
    frame = pol.on_voltage(6.0, 1.0)
    cmd = P.unpack_command(P.cobs_decode(frame[:-1])[:-2])
    assert cmd == P.set_voltage(6.0, 12.0)
    sent = [t for t in (1.0 + k / 1000 for k in range(1, 300)) if pol.on_tick(t) is not None]
    # keep-alives at 1.02 .. 1.10 (20 ms apart), one BRAKE at 1.106, then nothing
    assert sent == pytest.approx([1.02, 1.04, 1.06, 1.08, 1.10, 1.106])
    assert pol.stale


def test_nan_voltage_is_sent_as_zero_and_bad_parameters_raise():
    pol = CommandPolicy(12.0)
    cmd = P.unpack_command(P.cobs_decode(pol.on_voltage(math.nan, 0.0)[:-1])[:-2])
    assert cmd.voltage_mv == 0
    for kwargs in (dict(supply_voltage=0.0), dict(supply_voltage=12.0, keepalive_period=0.06)):
        with pytest.raises(BridgeError):
            CommandPolicy(**kwargs)


@pytest.mark.parametrize("values,level", [
    (dict(connected=False), 2),
    (dict(connected=True, flags="driver_fault"), 2),
    (dict(connected=True, flags="braking,watchdog", commands_stale=True), 0),
    (dict(connected=True, flags="watchdog", commands_stale=False), 1),
    (dict(connected=True, flags="latch_left", commands_stale=True), 1),
])
def test_diagnostics_levels(values, level):
    assert DiagnosticsJudge().judge(values)[0] == level


def test_diagnostics_warns_on_counter_increase_only():
    judge = DiagnosticsJudge()
    assert judge.judge(dict(connected=True, parser_bad_crc=3))[0] == 1
    assert judge.judge(dict(connected=True, parser_bad_crc=3))[0] == 0


def test_diagnostics_error_when_the_open_port_goes_silent():
    judge = DiagnosticsJudge(silence_timeout=0.5)
    frames = [(0.0, 10), (1.0, 1010), (2.0, 1010), (3.0, 1010), (4.0, 1010), (5.0, 2010)]
    report = [judge.judge(dict(connected=True, parser_frames_ok=n), now) for now, n in frames]
    assert [level for level, _ in report] == [0, 0, 2, 2, 2, 0]
    assert report[4][1] == "DAQ port open but silent: no telemetry for 3.0 s"


def test_diagnostics_silence_restarts_at_reconnect():
    judge = DiagnosticsJudge(silence_timeout=0.5)
    judge.judge(dict(connected=True, parser_frames_ok=5), 0.0)
    assert judge.judge(dict(connected=False, parser_frames_ok=5), 1.0) == (2, "DAQ not connected")
    assert judge.judge(dict(connected=True, parser_frames_ok=5), 1.2)[0] == 0


def test_brake_sends_one_brake_and_then_silence():
    from ipb_daq import protocol as P
    policy = CommandPolicy(12.0)
    policy.on_voltage(3.0, 0.0)
    assert policy.brake(0.001) == P.pack_command(P.brake())
    assert policy.stale and all(policy.on_tick(0.001 + 0.01 * k) is None for k in range(10))


def test_diagnostics_error_names_the_commanders():
    level, text = DiagnosticsJudge().judge(dict(connected=True, commanders="2 commanders on /v: /c x2"))
    assert (level, text) == (2, "2 commanders on /v: /c x2: braked")


def test_diagnostics_error_before_the_first_frame():
    judge = DiagnosticsJudge()
    assert judge.judge(dict(connected=True, parser_frames_ok=0), 0.0) == (
        2, "DAQ port open but silent: no telemetry yet")
    assert judge.judge(dict(connected=True, parser_frames_ok=7), 0.2)[0] == 0
