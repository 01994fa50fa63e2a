"""The RK4 integrator (ipb_sim.integrator): compiled = reference, and one call per shooting run."""
import math

import numpy as np
import pytest

from ipb_sim import integrator
from ipb_sim.effects.belt_compliance import BeltCompliance
from ipb_sim.effects.coulomb import CartCoulombFriction, PendulumCoulombFriction
from ipb_sim.plant import Plant
from ipb_sim.terms import nominal_terms
from ipb_msgs.rig import load_rig

RATE = 500.0


def _terms(compliant):
    rig = load_rig("upgraded")
    terms = list(nominal_terms(rig)) + [PendulumCoulombFriction(torque=3e-4), CartCoulombFriction(force=0.05)]
    if compliant:
        terms.append(BeltCompliance(stiffness=2e4, damping=20.0))
    return rig, terms


def _inputs(n, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / RATE + rng.normal(0.0, 2e-5, n) * (np.arange(n) > 0)
    u = np.repeat(rng.uniform(-4.0, 4.0, n // 25 + 1), 25)[:n]
    return np.sort(t), u


@pytest.mark.parametrize("compliant", [False, True])
def test_compiled_run_matches_the_python_reference(compliant):
    rig, terms = _terms(compliant)
    fast = Plant(rig, terms=terms, compiled=True).compile()
    slow = Plant(rig, terms=terms, compiled=False)
    t, u = _inputs(400)
    s0 = np.zeros(fast.n_states)
    s0[1] = math.pi - 0.05
    a = fast._run(s0, t, u, fast.params, fast.core, 1.0 / RATE)
    b = slow._run(s0, t, u, slow.params, slow.core, 1.0 / RATE)
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("compliant", [False, True])
@pytest.mark.parametrize("compiled", [False, True])
def test_run_segments_equals_one_run_per_segment(compliant, compiled):
    rig, terms = _terms(compliant)
    plant = Plant(rig, terms=terms, compiled=compiled)
    n = 301
    t, u = _inputs(n, seed=1)
    bounds = np.array([0, 112, 224, n - 1], dtype=np.int64)
    rng = np.random.default_rng(2)
    states = np.zeros((bounds.size - 1, plant.n_states))
    states[:, 0] = rng.uniform(-0.1, 0.1, states.shape[0])
    states[:, 1] = math.pi + rng.uniform(-0.1, 0.1, states.shape[0])
    traj, ends = plant._run_segments(states, t, u, bounds, plant.params, plant.core, 1.0 / RATE)
    run = plant._run
    for j in range(bounds.size - 1):
        a, b = bounds[j], bounds[j + 1]
        seg = run(states[j], t[a:b + 1], u[a:b + 1], plant.params, plant.core, 1.0 / RATE)
        np.testing.assert_array_equal(traj[a:b], seg[:-1])
        np.testing.assert_array_equal(ends[j], seg[-1])
    np.testing.assert_array_equal(traj[-1], ends[-1])


def test_end_stop_clamps_the_cart_in_the_scalar_step():
    rig, terms = _terms(False)
    plant = Plant(rig, terms=terms, compiled=False)
    t = np.arange(2000) / RATE
    u = np.full(t.size, 12.0)  # full voltage to the right for 4 s: the cart reaches the stop
    s0 = np.array([0.0, math.pi, 0.0, 0.0])
    traj = plant._run(s0, t, u, plant.params, plant.core, 1.0 / RATE)
    x_stop = plant.core[6]
    assert np.max(traj[:, 0]) == pytest.approx(x_stop)
    assert np.all(np.abs(traj[:, 0]) <= x_stop)


def test_build_caches_compiled_functions_by_the_terms_classes():
    _, terms = _terms(False)
    a = integrator.build(terms, compiled=True)
    b = integrator.build(list(terms), compiled=True)
    assert a is b and len(a) == 4
