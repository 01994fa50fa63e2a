"""Tests of ipb_sim.diagnose.catalogue: every catalogue effect has a fit spec that fits the rig."""
import numpy as np
import pytest

from ipb_sim.diagnose.catalogue import SPECS, Context, not_applicable
from ipb_sim.diagnose.data import Recording
from ipb_sim.diagnose.model import FitModel
from ipb_sim.effects import CATALOGUE
from ipb_msgs.rig import load_rig
from ipb_sim.terms import term_class


def test_every_catalogue_effect_has_a_spec():
    assert set(SPECS) == set(CATALOGUE)


@pytest.fixture(scope="module")
def ctx():
    rig = load_rig("thesis")
    t = np.arange(0, 6, 0.002)
    x = 0.01 * np.sin(2 * np.pi * 0.5 * t)
    rec = Recording(t, np.stack([x, 0.3 * np.sin(4.4 * t)], axis=1), 3 * np.sign(np.sin(np.pi * t)))
    return Context(FitModel(rig), rec, np.zeros((t.size, 2)), np.ones(2))


@pytest.mark.parametrize("name", sorted(SPECS))
def test_grid_points_build_valid_terms(name, ctx):
    grid = SPECS[name].grid(ctx)
    assert grid
    for point in grid:
        term_class(name)(**point)  # raises TermError on a bad point
    scales = SPECS[name].scale(ctx, grid[0])
    assert all(s > 0 and lo < hi for s, lo, hi in scales.values())


def test_slip_grid_has_one_event_per_stepping_reversal(ctx):
    from ipb_sim.effects import cart_reversal_times
    rev = cart_reversal_times(ctx.rec.t, ctx.rec.q[:, 0])
    r = np.zeros((ctx.rec.t.size, 2))
    r[:, 1] = -0.002 * (ctx.rec.t >= rev[0]) + 0.0012 * (ctx.rec.t >= rev[2])  # two steps, either sign
    r[:, 1] += np.random.default_rng(1).normal(0.0, 2e-4, ctx.rec.t.size)
    grid = SPECS["pendulum_encoder_slip"].grid(Context(ctx.model, ctx.rec, r, np.ones(2)))
    point = grid[0]  # events as they happen; the rest are the uniform form's starts
    assert point["events"] == 0.0 and all(p["events"] >= 1 and "size_1" not in p for p in grid[1:])
    assert point["time_1"] == pytest.approx(rev[0], abs=0.01) and point["size_1"] == pytest.approx(-0.002, rel=0.1)
    assert point["time_2"] == pytest.approx(rev[2], abs=0.01) and point["size_2"] == pytest.approx(0.0012, rel=0.15)
    assert "size_3" not in point
    scales = SPECS["pendulum_encoder_slip"].scale(ctx, point)
    assert set(scales) == {"size_1", "size_2"}


def test_slip_report_lists_the_events_only():
    spec = SPECS["pendulum_encoder_slip"]
    params = {"events": 0.0, "offset": 0.0, "time_1": 2.0, "size_1": 0.001, "time_2": 1.0, "size_2": -0.003,
              "time_3": 0.0, "size_3": 0.0}
    shown, errs, text = spec.describe(params, {"size_1": 1e-4, "size_2": 2e-4}, {})
    assert shown == {"events": 2.0, "offset": pytest.approx(-0.002), "time_1": 1.0, "size_1": -0.003,
                     "time_2": 2.0, "size_2": 0.001}
    assert errs["size_1"] == 2e-4 and "2 slip event(s)" in text


def test_delay_grid_is_whole_samples_in_three_start_groups(ctx):
    spec = SPECS["input_delay"]
    grid = spec.grid(ctx)
    samples = [p["delay"] / ctx.rec.dt for p in grid]
    whole = [s for s in samples if s >= 1]
    np.testing.assert_allclose(whole, np.round(whole))
    assert max(whole) * ctx.rec.dt >= 0.08  # covers delays of tens of ms
    assert {spec.start_groups(p) for p in grid} == {0, 1, 2}


@pytest.mark.parametrize("rig_change,effect,reason", [
    ({"cart.fixed": True}, "cart_coulomb_friction", "fixed"),
    ({}, "input_delay", "no input"),
])
def test_not_applicable_reasons(rig_change, effect, reason):
    rig = load_rig("thesis").with_overrides(rig_change) if rig_change else load_rig("thesis")
    t = np.arange(0, 2, 0.002)
    rec = Recording(t, np.zeros((t.size, 2)), np.zeros(t.size))
    assert reason in not_applicable(SPECS[effect], FitModel(rig), rec)


def test_belt_starts_are_grouped_by_damping_ratio():
    from types import SimpleNamespace
    from ipb_sim.diagnose.catalogue import SPECS
    from ipb_sim.diagnose.model import FitModel
    from ipb_sim.terms import term_class
    rig = load_rig("thesis")
    model = FitModel(rig, [term_class("belt_compliance")(stiffness=1e4, damping=10.0)])
    ctx = SimpleNamespace(model=model, rec=None, residual=None, weights=None)
    spec = SPECS["belt_compliance"]
    labels = [spec.start_groups(p) for p in spec.grid(ctx)]
    assert len(set(labels)) == 3 and all(labels.count(lab) == 5 for lab in set(labels))


def test_discrete_parameter_walks_to_the_lowest_cost_neighbour():
    from types import SimpleNamespace
    from ipb_sim.diagnose.candidates import Engine
    from ipb_sim.diagnose.catalogue import SPECS
    from dataclasses import replace
    engine = Engine.__new__(Engine)
    # A discrete count held in the fit and stepped afterwards (the mechanism, on a slip count).
    engine.specs = {"pendulum_encoder_slip": replace(SPECS["pendulum_encoder_slip"], fixed=("events",))}
    key = "pendulum_encoder_slip.events"

    class Prob:
        calls = []

        def fit(self, values, names, states=None, max_nfev=None):
            self.calls.append(values[key])
            return SimpleNamespace(cost=(values[key] - 2.0) ** 2 + 1.0, states=states, values={})

    grid = [{"events": float(e), "offset": 0.0} for e in range(1, 8)]
    start = SimpleNamespace(cost=(5.0 - 2.0) ** 2 + 1.0, states=None, values={})
    prob = Prob()
    values, fit = engine._profile_fixed(prob, "pendulum_encoder_slip", {key: 5.0}, start, [], grid, 5)
    assert values[key] == 2.0 and fit.cost == 1.0
    assert prob.calls == [4.0, 3.0, 2.0, 1.0]  # down while it improves; 3 is known to be worse


@pytest.mark.parametrize("stiffness, damping, plausible", [
    (2e4, 20.0, True),     # the suites' belts: damping ratio ~0.08
    (1.0e4, 177.0, True),  # just under critical (zeta 0.996 with the upgraded rig's 0.79 kg)
    (1565.0, 138.0, False),  # what mimicked a 4 ms delay on a balancing run: zeta 2
])
def test_a_belt_damped_beyond_critical_is_outside_its_physical_range(stiffness, damping, plausible):
    rig = load_rig("upgraded")
    model = FitModel(rig, [term_class("belt_compliance")(stiffness=stiffness, damping=damping)])
    m_cart = model.plant.core[7] + model.plant.core[1]
    zeta = damping / (2 * np.sqrt(stiffness * m_cart))
    why = SPECS["belt_compliance"].implausible({"stiffness": stiffness, "damping": damping}, model)
    assert (why is None) == plausible == (zeta <= 1.0)
    if not plausible:
        assert "delay" in why
