"""Motor search: Bryson grid, per-motor LQR tuning, floors skipping impossible cases, the preset it ships."""
import argparse

import numpy as np
import pytest

from ipb_control import cli_feasibility, feasibility as fz, feasibility_search as fs
from ipb_control.laws.lqr import PRESET_WEIGHTS, LQRController
from ipb_control.plugin import make_controller
from ipb_msgs.rig import load_rig

#: The weight set the full search picks for 6.25:1 at 12 V (Bryson x_max 0.1 m, theta_max 0.02 rad).
TUNED = fs.lqr_weights(0.1, 0.02, 12.0)


@pytest.fixture(scope="module")
def thesis():
    return load_rig("thesis")


@pytest.fixture(scope="module")
def geared(thesis):
    return fz.scaled_motor_rig(thesis, 6.25, 12.0)


def test_bryson_weights():
    w = fs.lqr_weights(0.1, 0.05, 12.0)
    assert w["Q"] == pytest.approx([100.0, 400.0, 0.0, 0.0]) and w["R"] == pytest.approx(1 / 144)


def test_grid_starts_with_the_law_default_and_scales_r_with_the_supply():
    grid = fs.tuning_grid(12.0)
    assert len(grid) == len(fs.TUNING_X_MAX) * len(fs.TUNING_THETA_MAX) == 16
    assert grid[0]["Q"] == pytest.approx(LQRController.defaults["Q"])
    assert grid[0]["R"] == pytest.approx(LQRController.defaults["R"])
    assert [w["R"] for w in fs.tuning_grid(24.0)] == pytest.approx([1 / 576] * 16)


def test_default_weights_miss_10_deg_on_the_geared_motor_and_tuning_fixes_it(geared):
    default = fs.run_case(geared, "lqr", fs.tuning_grid(12.0)[0], 10.0, delays=(0,))
    assert not default["targets_met"] and default["kpis"]["peak_cart_excursion_m"] > 0.2
    tuning = fs.tune_lqr(geared, [10.0], grid=[fs.tuning_grid(12.0)[0], TUNED])
    assert tuning.params == TUNED and tuning.met == 1
    res = tuning.results[0]
    assert res["targets_met"] and res["kpis"]["peak_cart_excursion_m"] <= 0.2
    assert 0 < tuning.worst_ratio <= 1.0 and res["delays"] == fs.CASE_DELAYS


def test_a_late_command_breaks_the_high_gain_set_at_1_deg(geared):
    # Bryson x_max 0.05 m, theta_max 0.01 rad: settles 1 deg at once, chatters out of the 0.05 deg band when 4 ms late
    stiff = fs.lqr_weights(0.05, 0.01, 12.0)
    assert fs.run_case(geared, "lqr", stiff, 1.0, delays=(0,))["targets_met"]
    late = fs.run_case(geared, "lqr", stiff, 1.0, delays=(0, 2))
    assert not late["targets_met"] and late["delay"] == 2


def test_search_walks_from_the_thesis_ratio_down_and_skips_impossible_cases(thesis):
    rows = []
    res = fs.search_motors(thesis, ratios=(70.0, 6.25), voltages=(12.0,), cases=(1.0, 15.0), duration=3.0,
                           grid=[fs.tuning_grid(12.0)[0]], log=rows.append)
    assert [(r["ratio"], r["voltage"]) for r in rows] == [(70.0, 12.0), (6.25, 12.0)]
    thesis_row, geared_row = rows
    # 70:1 at 12 V: 15 deg cannot be caught at all; the default LQR misses even 1 deg
    assert thesis_row["floors"][15.0] is None and thesis_row["possible"] == [1.0] and thesis_row["met"] == 0
    # 6.25:1: 15 deg needs more than 0.2 m whatever the controller, so only 1 deg is simulated
    assert geared_row["floors"][15.0] > 0.2 and geared_row["possible"] == [1.0] and geared_row["met"] == 1
    assert (res.ratio, res.voltage, res.all_met) == (6.25, 12.0, False)
    assert [r["theta0_deg"] for r in res.results] == [1.0, 15.0]
    assert res.results[0]["targets_met"] and not res.results[1]["targets_met"]


def test_fixed_gains_are_not_tuned(thesis):
    rows = []
    fixed = {"Q": [100.0, 400.0, 0.0, 0.0], "R": 1 / 144}
    res = fs.search_motors(thesis, params=fixed, ratios=(6.25,), voltages=(12.0,), cases=(1.0,), duration=3.0,
                           log=rows.append)
    assert rows[0]["params"] == fixed and res.params == fixed and res.all_met


def test_upgraded_rig_uses_its_preset_weights_and_user_values_win(geared):
    upgraded = load_rig("upgraded")
    ctrl = make_controller("lqr", upgraded)
    same = make_controller("lqr", geared, fs.lqr_weights(0.2, 0.05, 12.0))  # the grid set, by name
    assert ctrl.K == pytest.approx(same.K)
    assert "tuned for rig upgraded" in ctrl.describe()
    # gentler than the law's defaults in every gain (robust through the serial link)
    assert np.all(np.abs(ctrl.K) < np.abs(make_controller("lqr", geared).K))
    assert make_controller("lqr", upgraded, {"R": 1.0}).params["R"] == 1.0  # what the user sets wins


@pytest.mark.parametrize("theta0", [1.0, 3.0, 5.0, 10.0])
def test_upgraded_rig_meets_the_targets_with_its_default_lqr(theta0):
    res = fz.assess(load_rig("upgraded"), "lqr", {}, theta0, 6.0)
    assert res["targets_met"], res["reasons"]


def test_the_laws_own_defaults_miss_10_deg_on_the_upgraded_rig():
    res = fz.assess(load_rig("upgraded"), "lqr", dict(Q=LQRController.defaults["Q"]), 10.0, 6.0)
    assert not res["targets_met"] and 0.2 < res["kpis"]["peak_cart_excursion_m"] < 0.21


@pytest.mark.slow
def test_full_search_recommends_the_upgraded_preset(thesis, tmp_path, capsys):
    parser = argparse.ArgumentParser()
    cli_feasibility.add_arguments(parser)
    rig_path = tmp_path / "best.yaml"
    args = parser.parse_args(["--rig", "thesis", "--search", "--no-floor", "--write-rig", str(rig_path)])
    assert cli_feasibility.main(args) == 0
    out = capsys.readouterr().out
    assert "recommended: 6.25:1 at 12 V (meets the most targets (none meets all))" in out
    best = load_rig(str(rig_path))
    for key in ("torque_constant", "inertia", "voltage_limit"):
        assert best.actuator[key] == pytest.approx(load_rig("upgraded").actuator[key], rel=1e-5)


def test_cli_reports_the_least_floor_only_for_cases_every_candidate_computed():
    rows = [{"floors": {15.0: None, 10.0: 0.3}, "ratio": 70.0, "voltage": 12.0},
            {"floors": {15.0: 0.226}, "ratio": 6.25, "voltage": 24.0},
            {"floors": {15.0: 0.247}, "ratio": 1.0, "voltage": 24.0}]
    assert cli_feasibility._least_floors(rows) == [(15.0, 0.226, 6.25, 24.0)]
    assert cli_feasibility._least_floors(rows[:1]) == [(10.0, 0.3, 70.0, 12.0), (15.0, None, None, None)]
