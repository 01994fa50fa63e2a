"""Feasibility: limits in closed form, the thesis's conclusion, motor scaling and search, the CLI."""
import math

import pytest

from ipb_bringup.cli import main as ipb_main
from ipb_control import feasibility as fz
from ipb_msgs.rig import load_rig


@pytest.fixture(scope="module")
def thesis():
    return load_rig("thesis")


def test_limits_of_the_thesis_motor(thesis):
    lim = fz.motor_limits(thesis)
    # no-load speed 12 * 0.7007 / (0.7007^2 + 4.5562 * 7.4356e-3) rad/s = 16.02 rad/s (table 3.3)
    assert lim["speed_mps"] / 0.006 == pytest.approx(16.02, abs=0.01)
    # datasheet 150 RPM x 6 mm: 0.0942 m/s; the identified model gives 0.0961 m/s
    assert lim["speed_mps"] == pytest.approx(150 * 2 * math.pi / 60 * 0.006, rel=0.03)
    assert lim["torque_nm"] == pytest.approx(0.7007 * 12 / 4.5562)
    assert lim["force_n"] == pytest.approx(lim["torque_nm"] / 0.006)


@pytest.fixture(scope="module")
def thesis_5deg(thesis):
    return fz.assess(thesis, "lqr", {}, 5.0, 3.0)


def test_thesis_motor_cannot_stabilise_5_deg(thesis_5deg):
    res = thesis_5deg
    assert not res["stabilised"]
    assert res["kpis"]["fallen"]
    # the cart runs at its top speed and the law needs far more than the supply
    assert res["peaks"]["speed_mps"] == pytest.approx(res["limits"]["speed_mps"], rel=0.01)
    assert res["required"]["voltage_v"] > 3 * res["limits"]["voltage_v"]
    assert res["peaks"]["voltage_v"] == pytest.approx(12.0)


def test_upgraded_rig_stabilises_5_deg():
    res = fz.assess(load_rig("upgraded"), "lqr", {}, 5.0, 4.0)
    assert res["stabilised"] and res["targets_met"], res["reasons"]


def test_scaling_follows_the_gear_ratio(thesis):
    rig = fz.scaled_motor_rig(thesis, 35.0, 24.0)
    a, b = thesis.actuator, rig.actuator
    assert b["torque_constant"] == pytest.approx(a["torque_constant"] / 2)
    assert b["back_emf_constant"] == pytest.approx(a["back_emf_constant"] / 2)
    assert b["inertia"] == pytest.approx(a["inertia"] / 4)
    assert b["damping"] == pytest.approx(a["damping"] / 4)
    assert b["resistance"] == a["resistance"] and b["voltage_limit"] == 24.0


def test_upgraded_preset_is_the_catalogue_motor(thesis):
    expected = fz.scaled_motor_rig(thesis, 6.25, 12.0).actuator
    shipped = load_rig("upgraded").actuator
    assert shipped["type"] == expected["type"] == "dc_motor"
    for key in ("torque_constant", "back_emf_constant", "resistance", "inertia", "damping",
                "pulley_radius", "voltage_limit"):
        assert shipped[key] == pytest.approx(expected[key], rel=1e-5), key


def test_catalogue_ratios_are_the_37d_datasheet_ones():
    # Pololu 37D datasheet (thesis ref. [17]): no gearbox, 6.3 (6.25), 10, 19 (18.75), 30, 50, 70,
    # 100 (102.08), 131 (131.25), 150; no 4.4:1
    assert fz.GEAR_RATIOS == (1.0, 6.25, 10.0, 18.75, 30.0, 50.0, 70.0, 102.08, 131.25, 150.0)
    assert fz.THESIS_RATIO in fz.GEAR_RATIOS


def test_encoder_speed_limit_from_counts_per_mm(thesis):
    # 10000 counts / (2 pi 6 mm) = 265.3 counts/mm; 50 000 edges/s / 265.3 counts/mm = 0.1885 m/s
    assert fz.encoder_speed_limit(thesis) == pytest.approx(50_000 / (10_000 / (2 * math.pi * 6.0)) / 1000)
    assert fz.motor_limits(thesis)["encoder_speed_mps"] == pytest.approx(0.18850, abs=1e-5)


def test_thesis_motor_stays_within_the_encoder_budget(thesis_5deg):
    # top speed 0.096 m/s: about 25 500 edges/s, half the firmware's exact-counting budget
    edges = thesis_5deg["peaks"]["cart_encoder_edges_per_s"]
    assert edges == pytest.approx(thesis_5deg["peaks"]["speed_mps"] * 10_000 / (2 * math.pi * 0.006))
    assert edges < fz.FIRMWARE_EDGE_RATE


def test_catalogue_order_cheapest_supply_then_from_the_thesis_ratio_down():
    order = fz.catalogue(ratios=(100.0, 70.0, 10.0), voltages=(12.0, 24.0))
    assert order == [(70.0, 12.0), (10.0, 12.0), (100.0, 12.0), (70.0, 24.0), (10.0, 24.0), (100.0, 24.0)]


@pytest.mark.parametrize("kw", [{"ratio": 0.0, "voltage": 12.0}, {"ratio": 10.0, "voltage": 30.0}])
def test_bad_candidates(thesis, kw):
    with pytest.raises(fz.FeasibilityError):
        fz.scaled_motor_rig(thesis, **kw)


def _cli(argv):
    """Run ``ipb feasibility`` through the one CLI error handler."""
    return ipb_main(["feasibility", *argv])


def test_cli_reports_the_thesis_conclusion(capsys):
    assert _cli(["--rig", "thesis", "--controller", "lqr", "--theta0", "5", "--duration", "2"]) == 0
    out = capsys.readouterr().out
    assert "NOT stabilised" in out and "asks > limit" in out
    assert "floor: no input within the supply catches the pendulum" in out


@pytest.mark.parametrize("argv, message", [
    (["--rig", "no_such_rig"], "no such preset"), (["--controller", "nope"], "unknown controller"),
    (["--param", "oops"], "KEY=VALUE"), (["--write-rig", "x.yaml"], "needs --search"),
])
def test_cli_errors_are_one_line(capsys, argv, message):
    assert _cli(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("ipb feasibility: error: ") and message in err and err.count("\n") == 1
