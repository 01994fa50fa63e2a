"""viewer/lab_kpi.py: a step experiment's KPIs in closed form (no ROS)."""
import math

import numpy as np
import pytest

from ipb_bringup.viewer.lab_kpi import StepWindow, chatter_kpis, step_kpis


def test_chatter_of_a_square_wave():
    k = chatter_kpis([0.0, 1.0, 2.0, 3.0], [1.0, -1.0, 1.0, -1.0], resistance_ohm=2.0)
    assert k == pytest.approx({"rms_v": 1.0, "total_variation_v_per_s": 2.0, "sign_changes_per_s": 1.0,
                               "copper_loss_w": 0.5})


def test_chatter_of_too_short_a_record_is_undefined():
    assert chatter_kpis([0.0], [3.0], 1.0)["rms_v"] is None


TAU, PEAK_DEG, T_PEAK, DT = 0.2, 2.0, 0.1, 1e-3


def _recovery():
    """Lean rising linearly to PEAK_DEG at T_PEAK, then decaying with TAU; cart 5 cm out and back."""
    t = np.arange(0.0, 3.0, DT)
    dev = np.where(t < T_PEAK, PEAK_DEG * t / T_PEAK, PEAK_DEG * np.exp(-(t - T_PEAK) / TAU))
    x = 0.05 * np.sin(math.pi * t / 3.0)
    return t, math.pi + np.radians(dev), x


def test_step_kpis_recover_from_the_peak_in_closed_form():
    t, theta, x = _recovery()
    u = np.where(np.arange(t.size) % 2, 1.0, -1.0)
    k = step_kpis(t, theta, x, t, u, resistance_ohm=1.0)
    assert k["peak_at_s"] == pytest.approx(T_PEAK, abs=DT)
    assert k["initial_deviation_deg"] == pytest.approx(PEAK_DEG, rel=1e-3)
    assert k["rise_time_s"] == pytest.approx(TAU * math.log(9.0), abs=2 * DT)  # 10 % -> 90 % of the way back
    assert k["settling_time_s"] == pytest.approx(TAU * math.log(20.0), abs=2 * DT)  # within 5 % of the peak
    assert k["overshoot_deg"] == 0.0 and not k["fallen"]
    assert k["peak_cart_excursion_m"] == pytest.approx(0.05, abs=1e-6)
    assert k["peak_voltage_v"] == 1.0 and k["rms_v"] == pytest.approx(1.0)


def test_step_window_keeps_its_window_only_and_says_when_done():
    t, theta, x = _recovery()
    w = StepWindow(t0=0.5, window_s=1.0, tap_rad_s=0.3)
    for ti, th, xi in zip(t, theta, x):
        w.add_state(ti, xi, th)
        w.add_voltage(ti, 0.5)
    assert w.done(1.6) and not w.done(1.4)
    assert len(w.states) == pytest.approx(1000, abs=2)
    assert w.kpis(1.0)["window_s"] == pytest.approx(1.0, abs=2 * DT)
    assert StepWindow(0.0, 1.0, 0.1).kpis(1.0) is None
