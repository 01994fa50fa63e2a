"""``ipb bench check`` (ipb_daq.bench_check) against the firmware emulator: in-process and on a pty."""
import json
import math
import os
import threading

import numpy as np
import pytest

from ipb_bringup.cli import main as ipb_main
from ipb_daq import firmware_model as fm
from ipb_daq import protocol as P
from ipb_daq.bench_check import limit_logic
from ipb_daq.bench_check.check import BenchCheck
from ipb_daq.bench_check.link import BenchLinkError
from ipb_daq.bench_check.report import write_report
from ipb_daq.bench_check.session import BenchSession
from ipb_daq.bench_check.steps_sensors import swing_centre
from ipb_msgs.rig import load_rig
from ipb_sim.daq_emulator import FirmwareEmulator
from ipb_sim.daq_emulator_faults import parse_faults
from ipb_sim.daq_emulator_main import HandFifo, PtyEndpoint, run
from ipb_sim.emulated_bench import EmulatedBenchLink, EmulatedHand

RIG = load_rig("upgraded")


def check(fault="", **link_kw):
    emu = FirmwareEmulator(RIG, faults=parse_faults(fault))
    with BenchSession(EmulatedBenchLink(emu, **link_kw), RIG) as session:
        session.connect()
        bench = BenchCheck(session, EmulatedHand(emu), RIG, log=lambda _line: None)
        bench.run()
    return bench, emu


@pytest.fixture(scope="module")
def healthy():
    return check("")


@pytest.fixture(scope="module")
def reversed_motor():
    return check("reverse_motor")


def test_check_names_the_fault(healthy, reversed_motor):
    for (bench, emu), fault in ((healthy, ""), (reversed_motor, "reverse_motor")):
        assert bench.faults() == parse_faults(fault).names()
        assert emu.safety.output().duty == 0       # left braked


@pytest.mark.slow
@pytest.mark.parametrize("fault", ["belt_slip=8N", "swap_cart_encoder", "swap_pendulum_encoder,pendulum_cpr=8192", "cart_cpr=8192",
                                   "deadband=1.5V", "stuck_limit=right", "dead_limit=left"])
def test_check_names_the_fault_slow(fault):
    bench, _ = check(fault)
    assert bench.faults() == parse_faults(fault).names()


@pytest.mark.slow
def test_a_fault_that_masks_another_says_so():
    # reversed leads: the check does not drive to the switches, so the encoder's scale cannot be measured
    bench, _ = check("reverse_motor,cart_cpr=8192")
    assert bench.faults() == ["reverse_motor"]
    assert bench.hidden()["cart_cpr"] == ["reverse_motor"]
    track = next(r for r in bench.results if r.name == "track_length")
    assert track.status == "SKIP" and track.masked_by == ["reverse_motor"] and "hidden by reverse_motor" in track.line()


@pytest.mark.slow
@pytest.mark.parametrize("fault", ["dead_limit=left,stuck_limit=right", "stuck_limit=left,swap_limits",
                                   "swap_limits,dead_limit=left"])
def test_hand_presses_split_switch_wirings_the_drives_cannot(fault):
    bench, _ = check(fault)
    assert bench.faults() == parse_faults(fault).names()
    assert next(r for r in bench.results if r.name == "limit_inputs").faults == parse_faults(fault).names()


def test_hand_press_on_a_switch_turns_on_its_input_for_a_second():
    emu = FirmwareEmulator(RIG, faults=parse_faults("swap_limits"))
    emu.hand_do("press_left")
    flags = []
    for k in range(1, 1500):
        emu.step(k * 1000)
        flags.append(emu.last)
    held = [bool(t.flags & P.FLAG_LIMIT_RIGHT) for t in flags]  # the swapped input
    assert all(held[:990]) and not any(held[1010:]) and not any(t.flags & P.FLAG_LIMIT_LEFT for t in flags)


def test_healthy_bench_facts(healthy):
    bench, _ = healthy
    f = bench.facts
    assert (f.pend_sign, f.motor_sign, f.cart_sign) == (1, 1, 1)
    span = abs(f.ends[1][1] - f.ends[-1][1]) * 2 * math.pi * RIG.cart_pulley_radius / 10000
    assert span == pytest.approx(RIG.track["length"], abs=2e-3)
    assert all(r.status == "PASS" for r in bench.results)


@pytest.mark.parametrize("swapped", [False, True])
@pytest.mark.parametrize("left", limit_logic.STATES)
@pytest.mark.parametrize("right", limit_logic.STATES)
def test_limit_logic_recovers_a_single_hypothesis(swapped, left, right):
    states = {"left": left, "right": right}
    rest, ends = limit_logic.predict(swapped, states, motor_sign=1)
    fits = limit_logic.explain(rest, ends, motor_sign=1)
    truth = limit_logic.faults_of(swapped, states)
    assert fits and all(len(f) <= len(truth) for f in fits)
    if len(truth) <= 1:
        assert fits == [truth]


@pytest.mark.parametrize("swapped", [False, True])
@pytest.mark.parametrize("left", limit_logic.STATES)
@pytest.mark.parametrize("right", limit_logic.STATES)
@pytest.mark.parametrize("motor_sign", [1, -1])
def test_limit_logic_with_hand_presses_recovers_every_wiring_of_two_faults(swapped, left, right, motor_sign):
    states = {"left": left, "right": right}
    truth = limit_logic.faults_of(swapped, states)
    rest, ends = limit_logic.predict(swapped, states, motor_sign)
    hand = limit_logic.predict_hand(swapped, states)
    drives = ends if motor_sign > 0 else {}  # reversed leads: the check does not drive to the ends
    fits = limit_logic.explain(rest, drives, motor_sign, hand)
    if len(truth) <= 2:
        assert fits == [truth]
    else:  # both switches broken and the inputs swapped: the swap is invisible, the fewer faults win
        assert fits and all(len(f) < len(truth) for f in fits)


def test_swing_centre_cancels_the_decay():
    t = np.arange(0, 6, 1e-3)
    y = 3.0 + 1500 * np.exp(-0.04 * t) * np.cos(2 * np.pi * t / 1.4)
    assert swing_centre(y - 3.0) + 3.0 == pytest.approx(3.0, abs=1.0)
    assert abs(0.5 * (y.max() + y.min()) - 3.0) > 10  # the plain mid-range is biased


def test_daq_that_dies_mid_drive_is_braked():
    emu = FirmwareEmulator(RIG)
    link = EmulatedBenchLink(emu, die_after_s=0.3)
    session = BenchSession(link, RIG, silence_s=0.2)
    session.connect()
    with pytest.raises(BenchLinkError, match="stopped answering"):
        session.drive(3.0, 2.0)
    assert emu.safety.watchdog and emu.safety.output().brake == fm.DUTY_MAX


def test_ctrl_c_leaves_the_motor_braked():
    emu = FirmwareEmulator(RIG)
    session = BenchSession(EmulatedBenchLink(emu), RIG)
    session.connect()

    def interrupt(ses):
        if ses.t > 0.2:
            raise KeyboardInterrupt
        return False

    with pytest.raises(KeyboardInterrupt):
        session.drive(3.0, 2.0, until=interrupt)
    assert emu.safety.output().brake == fm.DUTY_MAX and session.volts == 0.0


def test_report_files(tmp_path, reversed_motor):
    bench, _ = reversed_motor
    path = write_report(tmp_path, bench.results, {"rig": "upgraded", "port": "emulator"}, bench.facts)
    doc = json.loads(path.read_text())
    assert doc["verdict"] == "FAIL" and doc["faults"] == ["reverse_motor"]
    page = (tmp_path / "index.html").read_text()
    assert "swap the two motor wires" in page and "C-clamps" in page


def test_not_a_daq_is_one_line_exit_2(capsys, tmp_path):
    master, slave = os.openpty()  # a port that never sends telemetry
    try:
        code = ipb_main(["bench", "check", "--port", os.ttyname(slave), "--out", str(tmp_path),
                         "--yes", "--hand", "skip"])
    finally:
        os.close(master)
        os.close(slave)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "no DAQ telemetry" in err[0]


def test_missing_port_is_exit_2(capsys, tmp_path):
    assert ipb_main(["bench", "check", "--port", str(tmp_path / "none"), "--out", str(tmp_path), "--yes",
                     "--hand", "skip"]) == 2
    assert "cannot open" in capsys.readouterr().err


@pytest.mark.slow
def test_cli_on_the_pty_emulator_with_its_hand(tmp_path, capsys):
    link, fifo = str(tmp_path / "daq"), str(tmp_path / "hand")
    ep = PtyEndpoint(link)
    emu = FirmwareEmulator(RIG, faults=parse_faults("swap_cart_encoder"))
    hand = HandFifo(fifo, emu)
    stop = threading.Event()
    feeder = threading.Thread(target=run, args=(emu, ep), kwargs=dict(duration=300.0, stop=stop.is_set,
                                                                      poll=hand.poll))
    feeder.start()
    try:
        code = ipb_main(["bench", "check", "--port", link, "--rig", "upgraded", "--out", str(tmp_path / "out"),
                         "--hand-fifo", fifo])
    finally:
        stop.set()
        feeder.join(10)
        ep.close()
        hand.close()
    doc = json.loads((tmp_path / "out" / "check.json").read_text())
    assert code == 1 and doc["faults"] == ["swap_cart_encoder"]
    assert emu.safety.output().brake == fm.DUTY_MAX
