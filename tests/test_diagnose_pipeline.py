"""End-to-end tests of ipb_sim.diagnose.pipeline on short simulated recordings, one per effect family.

Each fast case tries the true effect and a look-alike (the full catalogue runs
in the slow tests and in benchmarks/diagnose_suite_score.py).
"""
import math

import numpy as np
import pytest

from ipb_sim.diagnose import suite
from ipb_sim.diagnose.data import uniform_recording
from ipb_sim.diagnose.errors import DiagnoseError
from ipb_sim.diagnose.pipeline import diagnose
from ipb_sim.plant import Plant
from ipb_msgs.rig import load_rig

TOP_KEYS = {"findings", "indistinguishable", "mismatch", "fit", "discovered", "complete"}


@pytest.fixture(scope="module")
def rig():
    return load_rig("thesis")


def _run(rig, effects, excitation, tried, seed=5, duration=14.0):
    case = suite.Case("t", effects, excitation, seed, duration=duration)
    stamps, q, t_u, u, _ = suite.simulate_case(case)
    return diagnose(uniform_recording(stamps, q, t_u, u, name="t"), rig, effects=tried)


def _check_contract(res):
    assert set(res) == TOP_KEYS
    for f in res["findings"]:
        assert {"effect", "parameters", "stderr", "evidence", "summary"} <= set(f)
        assert set(f["parameters"]) == set(f["stderr"])
        assert isinstance(f["summary"], str) and f["summary"].endswith(".")
    for w in res["mismatch"]["windows"]:
        assert set(w) == {"start", "end", "signal", "rms"} and w["start"] <= w["end"]
    assert {"nominal", "improved", "holdout"} <= set(res["fit"])
    for pair in res["indistinguishable"]:
        assert len(pair) == 2


@pytest.mark.parametrize("effect,params,excitation,tried", [
    ("pendulum_coulomb_friction", {"torque": 4e-4}, "swing", ["pendulum_coulomb_friction", "pendulum_air_drag"]),
    ("input_delay", {"delay": 0.003}, "steps", ["input_delay", "voltage_deadzone"]),
    ("pendulum_encoder_slip", {"events": 3, "offset": -6 * math.pi / 10000}, "steps_swing",
     ["pendulum_encoder_slip", "pendulum_coulomb_friction"]),
])
def test_effect_family_is_found_and_fitted(rig, effect, params, excitation, tried):
    diag = _run(rig, [{"name": effect, **params}], excitation, tried)
    res = diag.to_json()
    _check_contract(res)
    assert res["findings"] and res["findings"][0]["effect"] == effect
    found = res["findings"][0]["parameters"]
    if effect == "pendulum_encoder_slip":
        # Only slips at reversals inside the fit part can be seen: compare the per-event slip.
        assert found["events"] <= params["events"]
        params = {"per_event": params["offset"] / params["events"]}
        found = {"per_event": found["offset"] / found["events"]}
    for key, true in params.items():
        assert found[key] == pytest.approx(true, rel=0.25)
    assert res["fit"]["holdout"]["improvement"] > 0.1
    improved = diag.improved_rig
    assert [e["name"] for e in improved.effects] == [effect]
    Plant(improved)  # the improved rig builds a plant


def test_null_case_finds_nothing(rig):
    diag = _run(rig, [], "steps", ["cart_coulomb_friction", "track_tilt"])
    res = diag.to_json()
    _check_contract(res)
    assert res["findings"] == []
    assert res["fit"]["verdict"] == "the nominal model explains the recording to the noise level"
    assert res["fit"]["nominal"]["rms_over_noise"]["x"] < 2.0


def test_cart_fixed_rig_pendulum_only(rig):
    fixed = rig.with_overrides({"cart.fixed": True})
    true = fixed.with_overrides({"effects": [{"name": "pendulum_air_drag", "coefficient": 4e-4}]})
    t = np.arange(0, 14, 0.002)
    s = Plant(true).simulate([0.0, 1.2, 0.0, 0.0], t, np.zeros_like(t))
    from ipb_sim.sensors import Encoders
    q = Encoders(fixed).quantize(s[:, :2])
    diag = diagnose(uniform_recording(t, q, name="fixed"), fixed,
                    effects=["pendulum_air_drag", "pendulum_coulomb_friction", "cart_coulomb_friction"])
    res = diag.to_json()
    assert res["findings"][0]["effect"] == "pendulum_air_drag"
    skipped = {c["effect"]: c.get("skipped") for c in res["fit"]["candidates"]}
    assert "fixed" in skipped["cart_coulomb_friction"]
    assert "x" not in res["fit"]["nominal"]["rms"]


def test_unknown_effect_name_is_rejected(rig):
    t = np.arange(0, 2, 0.002)
    rec = uniform_recording(t, np.zeros((t.size, 2)))
    with pytest.raises(DiagnoseError, match="unknown"):
        diagnose(rec, rig, effects=["warp_drive"])


def test_moving_cart_on_fixed_cart_rig_is_rejected(rig):
    t = np.arange(0, 2, 0.002)
    rec = uniform_recording(t, np.stack([0.1 * t, np.zeros_like(t)], axis=1))
    with pytest.raises(DiagnoseError, match="fixed"):
        diagnose(rec, rig.with_overrides({"cart.fixed": True}))


@pytest.mark.slow
@pytest.mark.parametrize("effect,params,excitation", [
    ("belt_compliance", {"stiffness": 8000.0, "damping": 20.0}, "steps"),
    ("cart_coulomb_friction", {"force": 0.1}, "steps"),
    ("voltage_deadzone", {"threshold": 0.05}, "chirp"),
    ("track_tilt", {"angle": 0.003}, "steps"),
])
def test_full_catalogue_finds_cart_side_effects(rig, effect, params, excitation):
    diag = _run(rig, [{"name": effect, **params}], excitation, None, duration=20.0)
    res = diag.to_json()
    assert res["findings"][0]["effect"] == effect or any(effect in p for p in res["indistinguishable"])


def _cart_only_force_rig():
    from cart_force_rig import cart_force_rig
    return cart_force_rig(track={"length": 2.0})


def test_cart_only_force_input_rig():
    from ipb_sim.sensors import Encoders
    rig = _cart_only_force_rig()
    true = rig.with_overrides({"effects": [{"name": "cart_coulomb_friction", "force": 0.1}]})
    t = np.arange(0, 14, 0.002)
    u, _ = suite.excitation("chirp", t, np.random.default_rng(2), 10.0)
    u *= 0.05  # +-0.25 N drive: the cart stays well inside the track
    s = Plant(true).simulate([0.0, 0.0, 0.0, 0.0], t, u)
    q = Encoders(rig).quantize(s[:, :2])
    diag = diagnose(uniform_recording(t, q, t, u, name="cart"), rig,
                    effects=["cart_coulomb_friction", "pendulum_air_drag"])
    res = diag.to_json()
    assert res["findings"][0]["effect"] == "cart_coulomb_friction"
    assert res["findings"][0]["parameters"]["force"] == pytest.approx(0.1, rel=0.25)
    assert "theta" not in res["fit"]["nominal"]["rms"]
    skipped = {c["effect"]: c.get("skipped") for c in res["fit"]["candidates"]}
    assert "no pendulum" in skipped["pendulum_air_drag"]


class _ScriptedEngine:
    """Engine stand-in for :func:`try_pairs`: fits are labels, evidence is looked up."""

    specs = {}  # no effect spec: no physical-range check

    def __init__(self, evidence):
        self.table = evidence
        self.fits = []
        self.warm = {}

    def fit(self, effects, start, grid_effect=None, warm=None):
        self.fits.append(tuple(effects))
        self.warm[tuple(effects)] = warm
        return tuple(sorted(effects))

    def evidence(self, cand, ref):
        return self.table.get((cand, ref), _BAD)


_GOOD = {"heldout_improvement": 0.3, "heldout_t": 5.0, "heldout_lr": 50.0, "delta_bic": 30.0,
         "fit_improvement": 0.2}
_BAD = {"heldout_improvement": -0.01, "heldout_t": -1.0, "heldout_lr": -1.0, "delta_bic": -5.0,
        "fit_improvement": 0.0}


def test_pairs_are_tried_among_the_likeliest_and_need_both_members():
    from ipb_sim.diagnose.search import PAIR_POOL, Candidate, try_pairs
    scored = [Candidate(n, (n,), {**_BAD, "fit_improvement": f}) for n, f in
              (("a", 0.05), ("b", 0.04), ("c", 0.03), ("d", 0.02), ("e", 0.01))]
    nominal = "nominal"
    ab, ac = ("a", "b"), ("a", "c")
    table = {(ab, nominal): {**_GOOD, "heldout_improvement": 0.5},
             (ab, ("a",)): {**_GOOD, "heldout_improvement": 0.2},   # b on top of a
             (ab, ("b",)): {**_GOOD, "heldout_improvement": 0.4},   # a on top of b
             (ac, nominal): {**_GOOD, "heldout_improvement": 0.6},  # better pair, but ...
             (ac, ("a",)): _BAD}                                    # ... c rides on a
    engine = _ScriptedEngine(table)
    findings, trials = try_pairs(engine, nominal, scored, lambda msg: None)
    assert len(trials) == PAIR_POOL * (PAIR_POOL - 1) // 2 and all("e" not in f for f in engine.fits)
    assert [c.name for c in findings] == ["a", "b"]  # a adds more on top of b
    assert [t["finding"] for t in trials if t["effects"] == ["a", "c"]] == [False]


def test_no_pair_passing_gives_no_findings():
    from ipb_sim.diagnose.search import Candidate, try_pairs
    scored = [Candidate(n, (n,), {**_BAD, "fit_improvement": 0.01}) for n in ("a", "b")]
    findings, trials = try_pairs(_ScriptedEngine({}), "nominal", scored, lambda msg: None)
    assert findings == [] and len(trials) == 1 and not trials[0]["finding"]


@pytest.mark.parametrize("gains,paired", [
    ((0.0, 0.0, 0.0), []),                                      # a null: no fit went anywhere
    ((0.0009, 0.0005, 0.0), []),                                # nor here: all below the bar
    ((0.01, 0.0, 0.0), [("a", "b"), ("a", "c")]),               # a partner fitted to 0 alone (MultiArm)
    ((0.01, 0.002, 0.0009), [("a", "b"), ("a", "c"), ("b", "c")]),
])
def test_a_pair_needs_one_member_with_support_alone(gains, paired):
    from ipb_sim.diagnose.search import Candidate, try_pairs
    from ipb_sim.diagnose.verdict import MIN_FIT_FOR_SECOND_ROUND
    assert MIN_FIT_FOR_SECOND_ROUND == 0.001
    scored = [Candidate(n, (n,), {**_BAD, "fit_improvement": g}) for n, g in zip("abc", gains)]
    engine, lines = _ScriptedEngine({}), []
    findings, trials = try_pairs(engine, "nominal", scored, lines.append)
    assert engine.fits == paired and findings == []
    assert [tuple(t["effects"]) for t in trials] == paired
    assert any(line.startswith("  no pairs: ") for line in lines) == (not paired)


def test_a_pair_starts_from_its_second_members_own_fit_unless_that_fit_found_nothing():
    from ipb_sim.diagnose.search import Candidate, try_pairs
    scored = [Candidate("a", ("a",), {**_BAD, "fit_improvement": 0.05}),
              Candidate("b", ("b",), {**_BAD, "fit_improvement": 0.04}),
              Candidate("c", ("c",), {**_BAD, "fit_improvement": 0.03, "at_lower_bound": 1.0})]
    engine = _ScriptedEngine({})
    try_pairs(engine, "nominal", scored, lambda msg: None)
    assert engine.warm == {("a", "b"): ("b",), ("a", "c"): None, ("b", "c"): None}

