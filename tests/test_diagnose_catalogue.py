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


def test_slip_grid_offset_is_least_squares_fit_of_a_step_residual(ctx):
    from ipb_sim.effects import cart_reversal_times
    rev = cart_reversal_times(ctx.rec.t, ctx.rec.q[:, 0])
    r = np.zeros((ctx.rec.t.size, 2))
    r[:, 1] = -0.002 * (ctx.rec.t >= rev[0])  # one lost step of 2 mrad at the first reversal
    grid = SPECS["pendulum_encoder_slip"].grid(Context(ctx.model, ctx.rec, r, np.ones(2)))
    assert grid[0]["events"] == 1.0 and grid[0]["offset"] == pytest.approx(-0.002)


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
    engine = Engine.__new__(Engine)
    engine.specs = {"pendulum_encoder_slip": SPECS["pendulum_encoder_slip"]}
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
