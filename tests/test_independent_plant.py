"""Checks of the independent generator (tests/independent_plant.py) against closed forms,
and the diagnoser on its recordings (slow)."""
import math

import numpy as np
import pytest

from independent_plant import CART_FORCE, THESIS, Generator, square_wave, voltage_steps


def test_force_driven_cart_reaches_its_terminal_speed():
    # M v' = g u - b v  ->  v(t) = (g u / b) (1 - exp(-b t / M))
    gen = Generator(CART_FORCE, rate_hz=150.0)
    u = np.full(300, 0.5)
    s = gen.simulate(u, [0.0, 0.0, 0.0, 0.0])
    t = np.arange(u.size) / 150.0
    b, m, g = CART_FORCE["cart_viscous"], CART_FORCE["cart_mass"], CART_FORCE["gain"]
    np.testing.assert_allclose(s[:, 2], g * 0.5 / b * (1 - np.exp(-b * t / m)), atol=1e-9)


def test_small_swing_has_the_pendulum_period_with_the_cart_free():
    # Cart free, no drive, no friction: omega^2 = m g l (M + m) / (J (M + m) - m^2 l^2).
    bench = {**THESIS, "cart_viscous": 0.0, "pivot_viscous": 0.0, "Dm": 0.0, "Kb": 1e-12}
    gen = Generator(bench)
    s = gen.simulate(np.zeros(2500), [0.0, 0.01, 0.0, 0.0])
    m, l = bench["m"], bench["l"]
    J = bench["J_com"] + m * l * l
    M = bench["cart_mass"] + bench["Jm"] / bench["r"] ** 2
    omega = math.sqrt(m * bench["g"] * l * (M + m) / (J * (M + m) - (m * l) ** 2))
    crossings = np.nonzero(np.diff(np.sign(s[:, 1])) != 0)[0]
    period = 2 * np.mean(np.diff(crossings)) / 500.0
    assert period == pytest.approx(2 * math.pi / omega, rel=2e-3)


def test_delay_shifts_the_response_by_whole_samples():
    u = np.where(np.arange(400) >= 50, 3.0, 0.0)
    plain = Generator(THESIS).simulate(u, [0.0] * 4)
    late = Generator(THESIS, {"delay": 0.02}).simulate(u, [0.0] * 4)
    np.testing.assert_allclose(late[10:, 0], plain[:-10, 0], atol=1e-12)


def test_slips_are_whole_counts_at_reversals():
    rng = np.random.default_rng(0)
    gen = Generator(THESIS, {"slips": {"share": 0.5, "max_counts": 4}}, seed=3)
    u = voltage_steps(6000, 500.0, rng)
    t, q, _ = gen.record(u, (0.0, 0.5, 0.0, 0.0))
    events = gen.slip_truth()
    assert events
    counts = np.array([s for _, s in events]) / (2 * math.pi / 10000)
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-9)
    assert np.all(np.abs(counts) <= 4)
    clean = Generator(THESIS).record(u, (0.0, 0.5, 0.0, 0.0))[1]
    expected = np.zeros(t.size)
    for time, size in events:
        expected[t >= time - 1e-9] += size
    np.testing.assert_allclose(q[:, 1] - clean[:, 1], expected, atol=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("name,effect", [
    ("slips_random_1", "pendulum_encoder_slip"),
    ("cart_only_coulomb", "cart_coulomb_friction"),
    ("cart_only_tilt", "track_tilt"),
])
def test_diagnoser_names_the_effect_of_an_independent_recording(name, effect):
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import diagnose_independent as bench
    row = bench.run_case(name)
    assert row["findings"] and row["findings"][0]["effect"] == effect
    found = row["findings"][0]
    if effect == "pendulum_encoder_slip":
        n_true, n_found, pairs, n_false = bench.slip_comparison(row["truth"][effect]["events"],
                                                               found["parameters"], row["cut_time"])
        assert n_found == n_true == len(pairs) and n_false == 0
        for true, got in pairs:
            assert got == pytest.approx(true, rel=0.25)
    else:
        (key, true), = row["truth"][effect].items()
        assert found["parameters"][key] == pytest.approx(true, rel=0.25)
