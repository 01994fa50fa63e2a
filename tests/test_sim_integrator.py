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


_CACHED_RUN = """
import math, sys
import numpy as np
from ipb_sim.plant import Plant
from ipb_sim.terms import nominal_terms
from ipb_sim.effects.coulomb import PendulumCoulombFriction
from ipb_msgs.rig import load_rig
rig = load_rig("upgraded")
p = Plant(rig, terms=list(nominal_terms(rig)) + [PendulumCoulombFriction(torque=3e-4)]).compile()
t = np.arange(200) / 500.0
st = np.zeros((2, 4)); st[:, 1] = math.pi - 0.1
traj, _ = p._run_segments(st, t, np.zeros(200), np.array([0, 100, 199]), p.params, p.core, 0.0021)
stats = p._run_segments.stats
print(sum(stats.cache_hits.values()), sum(stats.cache_misses.values()), repr(float(traj[-1, 1])))
"""


def test_a_compiled_build_is_cached_on_disk_for_the_next_process(tmp_path):
    # Compiling the integrator takes seconds per combination of terms (every `ipb diagnose`
    # paid it twice); the generated module is cached by numba in IPB_CACHE_DIR.
    import os
    import subprocess
    import sys
    env = {**os.environ, "IPB_CACHE_DIR": str(tmp_path)}
    env.pop("IPB_NO_NUMBA", None)
    runs = [subprocess.run([sys.executable, "-c", _CACHED_RUN], env=env, capture_output=True, text=True,
                           timeout=300, check=True).stdout.split() for _ in range(2)]
    assert runs[0][:2] == ["0", "1"]  # first process: compiled (a miss), written to the cache
    assert runs[1][:2] == ["1", "0"]  # second: loaded from it
    assert runs[0][2] == runs[1][2]   # the same numbers
    generated = list((tmp_path / "integrators").glob("ipb_rk4_*.py"))
    assert len(generated) == 1 and "pendulum_coulomb_friction" in generated[0].read_text()


def test_the_python_reference_needs_no_cache_folder(tmp_path, monkeypatch):
    monkeypatch.setenv("IPB_CACHE_DIR", str(tmp_path / "never"))
    _, terms = _terms(False)
    rhs, rk4, run, run_segments = integrator.build(terms, compiled=False)
    s = np.array([0.0, math.pi - 0.1, 0.0, 0.0])
    assert rk4(s, 1.0, 0.002, Plant(load_rig("upgraded"), terms=terms).params,
               Plant(load_rig("upgraded"), terms=terms).core).shape == (4,)
    assert not (tmp_path / "never").exists()


def _session_spring(x, th, xd, thd, u, p, i):
    return 0.0, -p[i] * th


def test_a_term_class_made_in_a_session_builds_and_runs(tmp_path, monkeypatch):
    # a user's plug-in defined in a notebook: its module is not importable, so the cache key
    # falls back to the kernel's code
    from ipb_sim.terms import Term
    monkeypatch.setenv("IPB_CACHE_DIR", str(tmp_path))
    cls = type("SessionSpring", (Term,), {"name": "session_spring", "param_names": ("k",),
                                          "units": {"k": "N m/rad"}, "__module__": "not_importable",
                                          "force": staticmethod(_session_spring)})
    rig = load_rig("upgraded")
    plant = Plant(rig, terms=list(nominal_terms(rig)) + [cls(k=0.01)]).compile()
    t = np.arange(100) / RATE
    traj = plant._run(np.array([0.0, 0.1, 0.0, 0.0]), t, np.zeros(100), plant.params, plant.core, 1.0 / RATE)
    assert np.all(np.isfinite(traj)) and abs(traj[-1, 1]) < 0.1  # swinging back from 0.1 rad


@pytest.mark.parametrize("compiled", [False, True])
def test_a_term_at_zero_size_is_skipped_and_changes_nothing(compiled):
    # Coulomb frictions at 0 N (their zero_force_param): the force sum skips them, and the
    # trajectory is the nominal plant's bit for bit; at a non-zero size they act.
    rig = load_rig("upgraded")
    t, u = _inputs(400, seed=3)
    s0 = np.array([0.0, math.pi - 0.05, 0.0, 0.0])
    bare = Plant(rig, terms=list(nominal_terms(rig)), compiled=compiled)
    zero = Plant(rig, terms=list(nominal_terms(rig)) + [PendulumCoulombFriction(torque=0.0),
                                                         CartCoulombFriction(force=0.0)], compiled=compiled)
    some = Plant(rig, terms=list(nominal_terms(rig)) + [PendulumCoulombFriction(torque=3e-4),
                                                         CartCoulombFriction(force=0.0)], compiled=compiled)
    a = bare._run(s0, t, u, bare.params, bare.core, 1.0 / RATE)
    b = zero._run(s0, t, u, zero.params, zero.core, 1.0 / RATE)
    c = some._run(s0, t, u, some.params, some.core, 1.0 / RATE)
    assert np.array_equal(a, b)
    assert np.max(np.abs(c[:, 3] - a[:, 3])) > 1e-3


def test_the_force_sum_gates_only_terms_that_name_a_zero_force_parameter():
    rig, terms = _terms(False)
    forces, i = [], 0
    for term in terms:
        if term.has_force:
            forces.append((type(term), i, False))
        i += len(term.param_names)
    text, _ = integrator._source(forces, None)
    gates = [line.strip() for line in text.splitlines() if line.strip().startswith("if p[")]
    # The two Coulomb terms (their torque / force) follow the nominal terms' parameters.
    offsets = [off for cls, off, _ in forces if cls in (PendulumCoulombFriction, CartCoulombFriction)]
    assert gates == [f"if p[{off}] != 0.0:" for off in offsets]
