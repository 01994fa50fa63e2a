"""Tests of benchmarks/closed_loop_concealment.py (the closed-loop suite's concealment criteria,
used by the scoring benchmark only): KPI blocks on closed-form signals, the balance start, and
the KPI fit of the rig file's nominal values."""
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import closed_loop_concealment as cl  # noqa: E402

RATE = 500.0


def test_kpis_per_block_of_constant_signals():
    n = 8000
    t = np.arange(n) / RATE
    q = np.stack([np.full(n, 0.03), np.full(n, math.pi + 0.01)], axis=1)
    u = np.full(n, -2.0)
    k = cl.kpis_per_block(t, q, u, np.full(n, 0.01), 0)
    assert set(k) == {"theta_rms", "x_err_rms", "u_mean", "u_rms"}
    assert all(v.shape == (cl.BLOCKS,) for v in k.values())
    np.testing.assert_allclose(k["theta_rms"], 0.01)
    np.testing.assert_allclose(k["x_err_rms"], 0.02)
    np.testing.assert_allclose(k["u_mean"], -2.0)
    np.testing.assert_allclose(k["u_rms"], 2.0)


def test_balance_start_is_after_the_last_sample_far_from_upright():
    n = 5000
    theta = np.full(n, math.pi)
    theta[:1200] = 0.0  # hanging until sample 1200, then upright
    q = np.stack([np.zeros(n), theta], axis=1)
    assert cl.balance_start(q, RATE) == 1200 + int(cl.SETTLE_S * RATE)
    assert cl.balance_start(q[1200:], RATE) == int(cl.SETTLE_S * RATE)


def test_kpi_z_is_the_difference_in_standard_errors_of_the_recording():
    a = {"u_rms": np.array([1.0, 3.0] * 4)}
    se = np.std(a["u_rms"], ddof=1) / math.sqrt(cl.BLOCKS)
    z = cl._kpi_z(a, {"u_rms": np.full(8, 2.0 + 3 * se)})
    assert z["u_rms"] == pytest.approx(3.0)
    assert cl._kpi_z({"u_mean": np.ones(8)}, {"u_mean": np.ones(8)})["u_mean"] == 0.0


def _short_case(name, effects, seed=7011):
    from ipb_control.suite_closed_loop import ClosedLoopCase
    return ClosedLoopCase(name, effects, "steps", seed, duration=8.0)


def test_kpi_fit_conceals_a_null_at_the_rig_files_values():
    # A null's true values differ from the rig file's by the suite's perturbation (a few %),
    # which moves no KPI by 2 standard errors: the first twin (the rig file) matches.
    fit = cl.kpi_fit(_short_case("null", []))
    assert fit["concealed"] and fit["runs"] == 1
    assert all(f == 1.0 for f in fit["factors"].values())
    assert set(fit["factors"]) == set(cl.TOLERANCE)
    assert max(fit["z"].values()) <= cl.Z_TOLERANCE


def test_kpi_fit_does_not_conceal_a_belt_the_law_chatters_on():
    # 5e3 N/m, 10 N s/m: the rigid-drive LQR chatters (command RMS ~9 V against ~5 V); no
    # nominal value inside its tolerance makes a rigid model chatter.
    case = _short_case("soft belt", [{"name": "belt_compliance", "stiffness": 5e3, "damping": 10.0}])
    fit = cl.kpi_fit(case, max_runs=8)
    assert not fit["concealed"] and fit["runs"] == 8
    assert fit["z"]["u_rms"] > 10 * cl.Z_TOLERANCE
    lo_hi = [cl.TOLERANCE[k] for k in sorted(cl.TOLERANCE)]
    assert all(lo <= fit["factors"][k] <= hi for k, (lo, hi) in zip(sorted(cl.TOLERANCE), lo_hi))


def test_case_replace_keeps_the_schedule():
    # The KPI fit's twin is the case without effects: same seed, law and schedule.
    from ipb_control.suite_closed_loop import reference
    case = _short_case("c", [{"name": "input_delay", "delay": 0.004}])
    twin = replace(case, effects=[])
    t = np.arange(int(case.duration * RATE)) / RATE
    np.testing.assert_array_equal(reference(case, t), reference(twin, t))
