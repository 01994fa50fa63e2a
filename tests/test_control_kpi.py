"""KPIs on signals with closed-form answers, and from an MCAP recording through ``ipb kpi``."""
import json
import math

import numpy as np
import pytest

from ipb_bringup.cli import main as ipb_main
from ipb_control import kpi
from ipb_msgs import bag, contract

TAU = 0.2


def decay(d0=5.0, n=2001, duration=4.0):
    t = np.linspace(0.0, duration, n)
    return t, d0 * np.exp(-t / TAU)


def test_rise_time_of_an_exponential_is_tau_ln9():
    t, y = decay()
    assert kpi.rise_time(t, y) == pytest.approx(TAU * math.log(9), abs=2 * (t[1] - t[0]))


def test_settling_time_of_an_exponential_is_tau_ln20():
    t, y = decay()
    assert kpi.settling_time(t, y) == pytest.approx(TAU * math.log(20), abs=2 * (t[1] - t[0]))


@pytest.mark.parametrize("zeta", [0.2, 0.5])
def test_overshoot_of_a_damped_oscillator(zeta):
    wn = 10.0
    wd = wn * math.sqrt(1 - zeta ** 2)
    t = np.linspace(0, 3, 30001)
    # free response from y0 = 1 at rest
    y = np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))
    assert kpi.overshoot(t, y) == pytest.approx(math.exp(-zeta * math.pi / math.sqrt(1 - zeta ** 2)),
                                                rel=1e-4)


def test_no_overshoot_and_negative_initial_side():
    t, y = decay(d0=-3.0)
    assert kpi.overshoot(t, y) == 0.0
    assert kpi.rise_time(t, y) == pytest.approx(TAU * math.log(9), abs=0.01)


def test_unsettled_signal_has_no_settling_time():
    t = np.linspace(0, 1, 101)
    assert kpi.settling_time(t, np.cos(20 * t)) is None


def test_recovery_kpis_and_fall():
    t, dev = decay(d0=5.0)
    theta = math.pi + np.radians(dev)
    x = 0.05 * np.sin(3 * t)
    u = np.linspace(-7.0, 2.0, t.size)
    k = kpi.recovery_kpis(t, theta, x, t, u)
    assert k["initial_deviation_deg"] == pytest.approx(5.0)
    assert k["settling_time_s"] == pytest.approx(TAU * math.log(20), abs=0.005)
    assert k["peak_cart_excursion_m"] == pytest.approx(0.05, abs=1e-4)
    assert k["peak_voltage_v"] == pytest.approx(7.0)
    assert not k["fallen"]
    assert kpi.meets_targets(k) == (True, [])
    fell = kpi.recovery_kpis(t, math.pi + np.radians(5.0 * np.exp(t)), x)
    assert fell["fallen"] and fell["settling_time_s"] is None
    assert "fell" in kpi.meets_targets(fell)[1]


@pytest.mark.parametrize("d0, settle, cart, ok", [
    (2.0, 1.9, 0.09, True), (2.0, 2.1, 0.05, False), (2.0, 1.0, 0.11, False),
    (10.0, 4.9, 0.19, True), (10.0, 5.1, 0.1, False), (10.0, 1.0, 0.21, False),
])
def test_targets_small_and_large(d0, settle, cart, ok):
    k = {"initial_deviation_deg": d0, "settling_time_s": settle, "overshoot_deg": 0.0,
         "peak_cart_excursion_m": cart, "fallen": False}
    assert kpi.meets_targets(k)[0] is ok


@pytest.mark.parametrize("d0, expected", [(1.0, (2.0, 0.10)), (-3.0, (2.0, 0.10)), (5.0, (5.0, 0.20)),
                                          (15.0, (5.0, 0.20))])
def test_targets_for_the_small_and_large_cases(d0, expected):
    assert kpi.targets_for(d0) == expected


@pytest.mark.parametrize("k, ratio", [
    # worst of settling 1.0 / 2 s, cart 0.09 / 0.1 m, overshoot 0.5 / 2 deg
    ({"initial_deviation_deg": 2.0, "settling_time_s": 1.0, "overshoot_deg": 0.5,
      "peak_cart_excursion_m": 0.09, "fallen": False}, 0.9),
    ({"initial_deviation_deg": 10.0, "settling_time_s": 4.0, "overshoot_deg": 1.0,
      "peak_cart_excursion_m": 0.05, "fallen": False}, 0.8),
    ({"initial_deviation_deg": 10.0, "settling_time_s": None, "overshoot_deg": 1.0,
      "peak_cart_excursion_m": 0.05, "fallen": False}, math.inf),
    ({"initial_deviation_deg": 10.0, "settling_time_s": 1.0, "overshoot_deg": 1.0,
      "peak_cart_excursion_m": 0.05, "fallen": True}, math.inf),
])
def test_target_ratio_is_the_worst_kpi_over_its_target(k, ratio):
    assert kpi.target_ratio(k) == pytest.approx(ratio)


@pytest.mark.parametrize("t, y", [([0.0], [1.0]), ([0, 1], [1.0, math.nan]), ([1, 0], [1, 1])])
def test_bad_signals(t, y):
    with pytest.raises(kpi.KPIError):
        kpi.rise_time(t, y)


@pytest.fixture
def recording(tmp_path):
    """1 s of rest at 5 deg (controller not yet acting), then an exponential recovery."""
    path = tmp_path / "rec.mcap"
    with bag.BagWriter(str(path)) as w:
        for k in range(3001):
            t = 100.0 + k * 0.002
            since = max(0.0, t - 101.0)
            dev = 5.0 * math.exp(-since / TAU)
            w.write_joint_state(contract.JOINT_STATES, t, [0.01 * since, math.pi + math.radians(dev)])
            w.write_float64(contract.MOTOR_VOLTAGE, t, 0.0 if t < 101.0 else -3.0 * math.exp(-since))
    return path


@pytest.mark.parametrize("start, settling, duration", [
    (0.0, 1.0 + TAU * math.log(20), 6.0), (1.0, TAU * math.log(20), 5.0),
    (None, TAU * math.log(20), 5.0),  # the default skips the held initial state (a bench streams it)
])
def test_kpis_from_bag(recording, start, settling, duration):
    k = kpi.kpis_from_bag(str(recording), start=start)
    assert k["initial_deviation_deg"] == pytest.approx(5.0, abs=0.05)
    assert k["settling_time_s"] == pytest.approx(settling, abs=0.01)
    assert k["peak_voltage_v"] == pytest.approx(3.0, abs=0.01)
    assert k["duration_s"] == pytest.approx(duration, abs=0.01)


def _cli(argv):
    """Run ``ipb kpi`` through the one CLI error handler."""
    return ipb_main(["kpi", *argv])


def test_cli_writes_json(recording, tmp_path, capsys):
    out = tmp_path / "k.json"
    assert _cli([str(recording), "--start", "1", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["targets_met"] is True
    assert "settling time" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [["/nonexistent.mcap"], ["REC", "--topic", "/nope"]])
def test_cli_bad_input_is_one_line_and_code_2(recording, capsys, argv):
    argv = [str(recording) if a == "REC" else a for a in argv]
    assert _cli(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("ipb kpi: error: ") and err.count("\n") == 1


@pytest.mark.parametrize("amplitude, freq", [(2.0, 5.0), (0.5, 12.5)])
def test_effort_of_a_sine_over_whole_periods(amplitude, freq):
    """RMS A/sqrt2, total variation 4 A per period, two sign changes per period, loss A^2 / 2 R."""
    t = np.arange(0, 20000 + 1) * 1e-4  # 2 s, sampled well above the sine
    v = amplitude * np.sin(2 * math.pi * freq * t + 0.1)  # phase: no sample exactly at zero
    k = kpi.effort_kpis(t, v, resistance=4.0)
    assert k["rms_voltage_v"] == pytest.approx(amplitude / math.sqrt(2), rel=1e-3)
    assert k["voltage_tv_per_s"] == pytest.approx(4 * amplitude * freq, rel=1e-3)
    assert k["sign_changes_per_s"] == pytest.approx(2 * freq, abs=0.5)
    assert k["copper_loss_w"] == pytest.approx(amplitude ** 2 / 2 / 4.0, rel=1e-3)
    assert k["window_s"] == pytest.approx(2.0)


def test_effort_sign_changes_skip_zero_samples_and_loss_needs_a_resistance():
    k = kpi.effort_kpis([0.0, 1.0, 2.0, 3.0, 4.0], [1.0, 0.0, 0.0, -1.0, -1.0])
    assert k["sign_changes_per_s"] == pytest.approx(0.25)
    assert k["voltage_tv_per_s"] == pytest.approx(0.5)
    assert k["copper_loss_w"] is None
    with pytest.raises(kpi.KPIError, match="resistance"):
        kpi.effort_kpis([0.0, 1.0], [1.0, 1.0], resistance=-1.0)


def test_settled_effort_uses_the_window_after_settling():
    """Exponential recovery from 5 deg; a +-0.1 V square wave after settling only is what is measured."""
    t, dev = decay()
    ts = kpi.settling_time(t, dev)
    v = np.where(t < ts, 6.0, np.where(np.arange(t.size) % 2, 0.1, -0.1))
    k = kpi.settled_effort_kpis(t, v, np.zeros_like(t), math.pi + np.radians(dev), resistance=2.0)
    assert k["effort_window_start_s"] == pytest.approx(ts)
    assert k["rms_voltage_v"] == pytest.approx(0.1)
    assert k["copper_loss_w"] == pytest.approx(0.005)
    assert k["voltage_tv_per_s"] == pytest.approx(0.2 / (t[1] - t[0]), rel=1e-2)


def test_settled_effort_of_a_fall_is_none():
    t = np.linspace(0, 1, 101)
    k = kpi.settled_effort_kpis(t, np.ones_like(t), np.zeros_like(t), math.pi + np.radians(40 * t))
    assert set(k) == set(kpi.EFFORT_KEYS) and all(v is None for v in k.values())


def test_kpis_from_bag_effort_uses_the_recorded_rigs_resistance(recording, tmp_path):
    no_rig = kpi.kpis_from_bag(str(recording), start=1.0)
    assert no_rig["copper_loss_w"] is None and no_rig["resistance_ohm"] is None
    path = tmp_path / "with_status.mcap"
    with bag.BagWriter(str(path)) as w:
        w.write(contract.CONTROL_STATUS, "std_msgs/msg/String", {"data": json.dumps(
            {"controller": "lqr", "law": {"rig": {"actuator": {"resistance": 4.5}}}})}, int(99e9))
        for k in range(3001):
            t = 100.0 + k * 0.002
            since = max(0.0, t - 101.0)
            w.write_joint_state(contract.JOINT_STATES, t,
                                [0.01 * since, math.pi + math.radians(5.0 * math.exp(-since / TAU))])
            w.write_float64(contract.MOTOR_VOLTAGE, t, 0.0 if t < 101.0 else -3.0 * math.exp(-since))
    k = kpi.kpis_from_bag(str(path), start=1.0)
    s = np.arange(0, 2501) * 0.002
    window = s >= k["effort_window_start_s"] - 1e-9
    direct = kpi.effort_kpis(s[window], -3.0 * np.exp(-s[window]), 4.5)
    assert k["resistance_ohm"] == 4.5
    assert k["effort_window_start_s"] == pytest.approx(TAU * math.log(20), abs=0.01)
    for key in ("rms_voltage_v", "voltage_tv_per_s", "copper_loss_w"):
        assert k[key] == pytest.approx(direct[key], rel=0.02)


def test_cli_reports_chatter_with_the_rigs_resistance(recording, tmp_path, capsys):
    out = tmp_path / "k.json"
    assert _cli([str(recording), "--start", "1", "--rig", "upgraded", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "RMS voltage" in text and "copper loss" in text
    data = json.loads(out.read_text())
    assert data["resistance_ohm"] == pytest.approx(4.5562)  # upgraded.yaml, thesis table 3.2
    assert data["copper_loss_w"] == pytest.approx(data["rms_voltage_v"] ** 2 / 4.5562)
