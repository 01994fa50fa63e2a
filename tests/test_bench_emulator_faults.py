"""Fault injection of the firmware emulator (ipb_sim.daq_emulator_faults)."""
import math
import os
import time

import pytest

from ipb_daq import protocol as P
from ipb_msgs.rig import load_rig
from ipb_sim.daq_emulator import FirmwareEmulator
from ipb_sim.daq_emulator_faults import (GT2_PITCH, FaultSpec, FaultSpecError, fault_from_mapping,
                                         parse_faults)
from ipb_sim.daq_emulator_main import HandFifo


def drive(emu, volts, seconds, rate=1000):
    """Drive ``volts`` for ``seconds`` of firmware time with a 10 ms keep-alive."""
    t0 = emu._last_us
    for i in range(1, int(seconds * rate) + 1):
        now = t0 + i * 1000
        if i % 10 == 1:
            emu.receive(P.pack_command(P.set_voltage(volts, emu.supply)), now)
        emu.step(now)
    return emu.last


@pytest.mark.parametrize("text, names", [
    ("", []),
    ("swap_pendulum_encoder,belt_slip=8N", ["belt_slip", "swap_pendulum_encoder"]),
    ("cart_cpr=8192,reverse_motor", ["cart_cpr", "reverse_motor"]),
    ("dead_limit=left,stuck_limit=right", ["dead_limit_left", "stuck_limit_right"]),
    ("deadband=0.8V,motor_seed=3", ["deadband", "motor_constants"]),
    ("swap_limits,swap_cart_encoder", ["swap_cart_encoder", "swap_limits"]),
])
def test_parse_names(text, names):
    assert parse_faults(text).names() == names


@pytest.mark.parametrize("text, match", [
    ("belt_slip=-1N", "must be > 0"), ("dead_limit=up", "left or right"), ("teleport", "unknown fault"),
    ("dead_limit=left,stuck_limit=left", "both dead and stuck"), ("cart_cpr=1.5", "whole number"),
])
def test_parse_rejects(text, match):
    with pytest.raises(FaultSpecError, match=match):
        parse_faults(text)


def test_yaml_file(tmp_path):
    path = tmp_path / "faults.yaml"
    path.write_text("swap_cart_encoder: true\nbelt_slip: 8\nmotor: {resistance: 3.0}\n")
    spec = parse_faults(str(path))
    assert spec == fault_from_mapping({"swap_cart_encoder": True, "belt_slip": 8, "motor": {"resistance": 3}})
    assert spec.true_rig(load_rig("upgraded")).actuator["resistance"] == 3.0


def test_merged_pairs():
    both = parse_faults("dead_limit=left").merged(parse_faults("stuck_limit=right,deadband=1V"))
    assert both.names() == ["dead_limit_left", "deadband", "stuck_limit_right"]


def test_hidden_motor_is_seeded_and_bounded():
    rig = load_rig("upgraded")
    a = parse_faults("motor_seed=4").true_rig(rig).actuator
    b = parse_faults("motor_seed=4").true_rig(rig).actuator
    assert a == b
    for key in ("torque_constant", "back_emf_constant", "resistance", "inertia", "damping"):
        assert 0.7 <= a[key] / rig.actuator[key] <= 1.3
    assert a != rig.actuator


@pytest.mark.parametrize("fault, sign", [("", 1), ("reverse_motor", -1)])
def test_motor_polarity(fault, sign):
    emu = FirmwareEmulator("upgraded", faults=parse_faults(fault))
    drive(emu, 2.0, 0.3)
    assert sign * emu.state[0] > 1e-3


@pytest.mark.parametrize("fault, ratio", [("", 1), ("swap_pendulum_encoder", -1), ("pendulum_cpr=2048", 0.2048)])
def test_pendulum_count(fault, ratio):
    theta = 0.5
    emu = FirmwareEmulator("upgraded", initial_state=(0, theta, 0, 0), faults=parse_faults(fault))
    emu.step(1000)
    ideal = theta / (2 * math.pi / 10000)
    assert emu.last.count_pend == pytest.approx(ratio * ideal, abs=1.5)


def test_cart_counts_swapped_and_rescaled():
    x = 0.1
    emu = FirmwareEmulator("upgraded", initial_state=(x, 0, 0, 0),
                           faults=parse_faults("swap_cart_encoder,cart_cpr=4096"))
    emu.step(1000)
    ideal = x / (2 * math.pi * 0.006 / 10000)
    assert emu.last.count_cart == pytest.approx(-0.4096 * ideal, abs=1.5)


@pytest.mark.parametrize("fault, x, flags", [
    ("", 0.75, P.FLAG_LIMIT_RIGHT), ("dead_limit=right", 0.75, 0),
    ("stuck_limit=left", 0.0, P.FLAG_LIMIT_LEFT), ("swap_limits", 0.75, P.FLAG_LIMIT_LEFT),
    ("swap_limits", -0.75, P.FLAG_LIMIT_RIGHT),
])
def test_limit_switch_faults(fault, x, flags):
    emu = FirmwareEmulator("upgraded", initial_state=(x, 0, 0, 0), faults=parse_faults(fault))
    emu.step(1000)
    assert emu.last.flags & (P.FLAG_LIMIT_LEFT | P.FLAG_LIMIT_RIGHT) == flags


def test_deadband_stops_small_voltages():
    emu = FirmwareEmulator("upgraded", faults=parse_faults("deadband=1.5V"))
    drive(emu, 1.4, 0.3)
    assert emu.state[0] == 0.0
    drive(emu, 3.0, 0.3)
    assert emu.state[0] > 0.0


def test_belt_slip_skips_one_tooth_per_hard_push():
    rig = load_rig("upgraded")
    emu = FirmwareEmulator(rig, faults=parse_faults("belt_slip=8N"))
    drive(emu, 6.0, 0.4)  # 2.3 N/V x 6 V = 13.7 N at the start: above 8 N once
    per_count = 2 * math.pi * rig.cart_pulley_radius / rig.encoders["counts_per_rev"]
    assert emu.hardware.cart_slip == -round(GT2_PITCH / per_count)
    healthy = FirmwareEmulator(rig)
    drive(healthy, 6.0, 0.4)
    assert healthy.last.count_cart - emu.last.count_cart == round(GT2_PITCH / per_count)


def test_hand_fifo_holds_and_releases(tmp_path):
    emu = FirmwareEmulator("upgraded")
    path = str(tmp_path / "hand")
    hand = HandFifo(path, emu)
    try:
        fd = os.open(path, os.O_WRONLY)
        os.write(fd, b"hold 1.5\n")
        deadline = time.monotonic() + 5
        while emu.hand is None and time.monotonic() < deadline:
            hand.poll()
        assert emu.hand == 1.5 and emu.state[1] == 1.5
        os.write(fd, b"release\n")
        while emu.hand is not None and time.monotonic() < deadline:
            hand.poll()
        os.close(fd)
        assert emu.hand is None
    finally:
        hand.close()


def test_healthy_spec_is_default():
    assert FaultSpec().names() == [] and parse_faults("none") == FaultSpec()
