"""The firmware emulator: commands, watchdog, limit latch, encoders, lost edges."""
import numpy as np
import pytest

from ipb_daq import protocol as P
from ipb_sim.daq_emulator import EdgeBudget, EdgeDecoder, FirmwareEmulator
from ipb_daq import firmware_model as fm


def run(emu, seconds, start_us, command=None, every_us=10_000):
    """Step at 1 kHz, sending ``command`` every ``every_us``; returns (last telemetry, end time)."""
    t_us = start_us
    for k in range(int(seconds * 1000)):
        if command is not None and k * 1000 % every_us == 0:
            emu.receive(P.pack_command(command), t_us)
        emu.step(t_us)
        t_us += 1000
    return emu.last, t_us


def test_starts_braked_and_counts_match_the_encoder_model():
    emu = FirmwareEmulator("thesis", [0.0, 0.4, 0.0, 0.0])
    t, _ = run(emu, 0.3, 0)
    assert t.has(P.FLAG_WATCHDOG) and t.has(P.FLAG_BRAKING) and t.duty == 0
    want = emu.encoders.counts(emu.state[None, :2])[0]
    assert (t.count_cart, t.count_pend) == (int(want[0]), int(want[1]))
    assert t.err_cart == t.err_pend == 0
    assert t.seq == 299


def test_positive_voltage_drives_plus_x_and_watchdog_brakes_when_commands_stop():
    emu = FirmwareEmulator("thesis", [0.0, 0.0, 0.0, 0.0])
    t, now = run(emu, 0.5, 0, P.set_voltage(6.0, 12.0), every_us=1000)
    assert t.duty == 200 and not t.has(P.FLAG_WATCHDOG)
    assert emu.state[0] > 0.005 and emu.state[2] > 0
    t, now = run(emu, 0.049, now)                    # commands stopped, still inside 50 ms
    assert not t.has(P.FLAG_WATCHDOG)
    t, now = run(emu, 0.004, now)
    assert t.has(P.FLAG_WATCHDOG) and t.has(P.FLAG_BRAKING)


def test_limit_switch_latches_brakes_and_clear_lets_it_drive_away():
    emu = FirmwareEmulator("thesis", [0.72, 0.0, 0.0, 0.0])   # 1 cm before the right switch
    t, now = run(emu, 1.0, 0, P.set_voltage(12.0, 12.0))
    assert t.has(P.FLAG_LATCH_RIGHT) and t.has(P.FLAG_BRAKING) and t.duty == 0
    assert t.limit_count >= emu.encoders.counts(np.array([[0.74, 0.0]]))[0][0]
    t, now = run(emu, 0.1, now, P.set_voltage(-12.0, 12.0))   # latched: still braked
    assert t.has(P.FLAG_LATCH_RIGHT) and t.duty == 0
    emu.receive(P.pack_command(P.clear_latch()), now)
    t, now = run(emu, 0.5, now, P.set_voltage(-12.0, 12.0))
    assert not t.has(P.FLAG_LATCH_RIGHT) and t.duty == -400 and emu.state[0] < 0.74


def test_corrupt_commands_are_counted_and_ignored():
    emu = FirmwareEmulator("thesis")
    good = P.pack_command(P.set_voltage(3.0, 12.0))
    bad = bytearray(good)
    bad[2] ^= 0x10
    emu.receive(bytes(bad) + P.pack_command(P.brake(900)) + good, 0)
    t = P.unpack_telemetry(P.FrameParser().feed(b"\x00" + emu.step(1000))[0])
    assert t.rx_bad == 2 and t.duty == 100


@pytest.mark.parametrize("capacity,lost", [(None, False), (60_000.0, False), (20_000.0, True)])
def test_edges_beyond_capacity_are_lost_and_counted(capacity, lost):
    budget = EdgeBudget(capacity)
    dec = EdgeDecoder(0, budget)
    position = 0
    for _ in range(200):                               # 50 counts per ms = 50 000 edges/s
        budget.refill(1e-3)
        position += 50
        dec.move_to(position)
    assert (dec.count != position) == lost
    if not lost:
        assert dec.errors == 0
    else:                      # 30 of 50 lost per ms: 30 mod 4 = 2 -> seen as illegal jumps
        assert dec.errors == 200


def test_both_encoders_share_the_budget():
    budget = EdgeBudget(60_000.0)                      # enough for one at 50 000/s, not for two
    a, b = EdgeDecoder(0, budget), EdgeDecoder(0, budget)
    for k in range(1, 201):
        budget.refill(1e-3)
        a.move_to(50 * k)
        b.move_to(-50 * k)
    # b gets 10 of its 50 edges per ms; 40 lost is a multiple of 4: the ISR sees the
    # right channel state and nothing looks wrong - quadrature cannot see every loss
    assert a.count == 10_000 and b.count == -2_000 and b.errors == 0


def test_edge_decoder_tracks_each_edge_both_ways():
    dec = EdgeDecoder(7)
    for target in (10, -3, 250, 249):
        dec.move_to(target)
        assert (dec.count, dec.errors) == (target, 0)
    assert fm.quadrature_state(dec.count) == dec.decoder.state


def test_hold_until_command_freezes_the_plant_until_the_first_voltage():
    emu = FirmwareEmulator("thesis", [0.0, 3.0, 0.0, 0.0], hold_until_command=True)
    t, now = run(emu, 0.2, 0)
    assert emu.state[1] == 3.0 and t.count_pend == int(emu.encoders.counts(emu.state[None, :2])[0][1])
    emu.receive(P.pack_command(P.brake()), now)        # not a voltage: still held
    run(emu, 0.05, now)
    assert emu.state[1] == 3.0
    run(emu, 0.3, now + 50_000, P.set_voltage(0.0, 12.0))
    assert emu.state[1] != 3.0                          # released: the pendulum falls


def test_first_voltage_commands_are_kept_with_their_arrival_time():
    from ipb_sim.daq_emulator import FIRST_COMMANDS

    emu = FirmwareEmulator("thesis", [0.0, 3.0, 0.0, 0.0])
    emu.receive(P.pack_command(P.brake()), 1_000)      # not a voltage: not kept
    for k in range(FIRST_COMMANDS + 5):
        emu.receive(P.pack_command(P.set_voltage(k % 7 - 3.0, 12.0)), 2_000 + 2_000 * k)
    assert len(emu.first_commands) == FIRST_COMMANDS
    assert emu.first_commands[:2] == [(2_000, -3000), (4_000, -2000)]  # (firmware us, mV)
