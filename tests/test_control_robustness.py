"""Robustness sampling: the drawn ranges, the perturbed rig, the actuator's delay and dead band, the verdict."""
import math

import numpy as np
import pytest

from ipb_control.closed_loop import ClosedLoopRun, run_closed_loop
from ipb_control.robustness import RANGES, Actuator, draw_plants, is_stable, perturbed_rig
from ipb_msgs.rig import load_rig

RIG = load_rig("upgraded")


def test_draws_are_reproducible_and_within_their_ranges():
    a, b = draw_plants(RIG, 50, seed=3), draw_plants(RIG, 50, seed=3)
    assert [d.factors for d in a] == [d.factors for d in b]
    for name, (lo, hi, *_rest) in RANGES.items():
        values = np.array([d.factors[name] for d in a])
        assert np.all((values >= lo) & (values <= hi)), name
        assert values.std() > 0.1 * (hi - lo)  # spread over the range, not one value


def test_pivot_friction_is_log_uniform():
    """Log-uniform on [0.5, 2]: half the draws below 1 (uniform would give a third)."""
    values = np.array([d.factors["pivot_friction"] for d in draw_plants(RIG, 2000, seed=1)])
    assert np.mean(values < 1.0) == pytest.approx(0.5, abs=0.04)


def test_perturbed_rig_scales_the_named_parameters():
    f = {"motor_constant": 1.1, "resistance": 0.9, "cart_mass": 1.05, "pendulum_mass": 0.95,
         "pivot_friction": 2.0, "delay_s": 0.0, "deadband_v": 0.0}
    r = perturbed_rig(RIG, f)
    assert r.actuator["torque_constant"] == pytest.approx(0.0625625 * 1.1)
    assert r.actuator["back_emf_constant"] == pytest.approx(0.0625625 * 1.1)
    assert r.actuator["resistance"] == pytest.approx(4.5562 * 0.9)
    assert r.cart["mass"] == pytest.approx(0.7087 * 1.05)
    assert r.pendulum["mass"] == pytest.approx(0.085 * 0.95)
    assert r.pendulum["inertia_com"] == pytest.approx(0.005 * 0.95)
    assert r.pendulum["viscous_friction"] == pytest.approx(0.0016)
    assert r.encoders == RIG.encoders and r.actuator["voltage_limit"] == 12.0


@pytest.mark.parametrize("delay_samples, expected", [
    (0.0, [1.0, 0.0, 0.0, 0.0]),
    (1.0, [0.0, 1.0, 0.0, 0.0]),
    (1.5, [0.0, 0.5, 0.5, 0.0]),
    (2.25, [0.0, 0.0, 0.75, 0.25]),
])
def test_delay_is_the_mean_of_the_delayed_hold(delay_samples, expected):
    dt = 0.002
    act = Actuator(delay_samples * dt, 0.0, dt)
    out = [act(u) for u in (1.0, 0.0, 0.0, 0.0)]
    np.testing.assert_allclose(out, expected, atol=1e-12)


@pytest.mark.parametrize("u, expected", [(0.3, 0.0), (-0.5, 0.0), (2.0, 1.5), (-2.0, -1.5)])
def test_dead_band(u, expected):
    assert Actuator(0.0, 0.5, 0.002)(u) == pytest.approx(expected)


def _run(theta_tail_deg, duration=3.0):
    t = np.arange(0, duration + 1e-9, 0.01)
    state = np.zeros((t.size, 4))
    state[:, 1] = math.pi + math.radians(theta_tail_deg)
    n = t.size
    return ClosedLoopRun(t, state, state[:, :2], state[:, 2:], np.zeros(n), np.zeros(n), ["ok"] * n)


def test_verdict_on_runs_with_known_tails():
    assert is_stable(_run(0.5), 3.0) == (True, "ok")
    ok, reason = is_stable(_run(3.0), 3.0)
    assert not ok and "3.0 deg" in reason
    ok, reason = is_stable(_run(0.0, duration=1.0), 3.0)
    assert not ok and reason.startswith("tripped")


def test_nominal_lqr_with_delay_and_dead_band_is_stable():
    """The law designed on the nominal rig against a drawn plant: the benchmark's path."""
    draw = draw_plants(RIG, 1, seed=0)[0]
    run = run_closed_loop(RIG, "lqr", {}, 5.0, 4.0, estimator="kalman", plant_rig=draw.rig,
                          actuator=Actuator(0.004, 0.25, 0.002))
    assert is_stable(run, 4.0) == (True, "ok")
