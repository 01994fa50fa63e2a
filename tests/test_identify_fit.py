"""Motor identification (ipb_sim.identify): the fit, the split, what a recording lacks."""
import math

import numpy as np
import pytest

from independent_plant import THESIS, Generator
from ipb_daq.bench_check.session import BenchSession
from ipb_msgs.rig import load_rig
from ipb_sim.daq_emulator import FirmwareEmulator
from ipb_sim.daq_emulator_faults import parse_faults
from ipb_sim.emulated_bench import EmulatedBenchLink
from ipb_sim.identify import experiment
from ipb_sim.identify.errors import IdentifyError
from ipb_sim.identify.model_quantities import combinations
from ipb_sim.identify.pipeline import identify
from ipb_sim.identify.split import split
from ipb_sim.identify.steps import Step, from_arrays, from_session, split_swinging, what_is_missing

RIG = load_rig("upgraded")


def emulated_steps(fault, initial_state=(0.0, 0.0, 0.0, 0.0)):
    spec = parse_faults(fault)
    emu = FirmwareEmulator(RIG, faults=spec, initial_state=initial_state)
    with BenchSession(EmulatedBenchLink(emu), RIG) as session:
        session.connect()
        plan = experiment.design(RIG)
        experiment.play(session, plan, 0, RIG, log=lambda _l: None)
        return from_session(session, plan), combinations(spec.true_rig(RIG), deadband=spec.deadband)


@pytest.fixture(scope="module")
def hidden_motor():
    steps, truth = emulated_steps("motor_seed=2,deadband=0.6V")
    doc, rig_out, _, _ = identify(steps, RIG, log=lambda _l: None)
    return doc, rig_out, truth


@pytest.mark.parametrize("key, tol", [("b", 0.05), ("c", 0.05), ("t_mech", 0.05), ("u0", 0.05), ("M_r", 0.15)])
def test_hidden_constants_within_targets(hidden_motor, key, tol):
    doc, _, truth = hidden_motor
    got = doc["combinations"][key]
    assert got["value"] == pytest.approx(truth[key], rel=tol)
    assert abs(got["value"] - truth[key]) < 4 * got["stderr"] + 1e-3 * abs(truth[key])


def test_identified_rig_reproduces_the_combinations(hidden_motor):
    doc, rig_out, truth = hidden_motor
    q = combinations(rig_out)
    for key in ("b", "c", "M_r", "u0"):
        assert q[key] == pytest.approx(doc["combinations"][key]["value"], rel=1e-9, abs=1e-9)
    assert load_rig(rig_out) is rig_out and rig_out.actuator["type"] == "dc_motor"


def test_held_out_fit_beats_the_rig_file(hidden_motor):
    doc, _, _ = hidden_motor
    assert doc["held_out"]["fitted"]["steady_pct"] < 1.0 < doc["held_out"]["rig file"]["steady_pct"]


def independent_recording(scale=1.1):
    """Designed steps on the generator that shares no code with ipb_sim (upgraded motor, Jm x scale)."""
    n = 6.25 / 70
    bench = dict(THESIS, Kt=0.7007 * n * 1.2, Kb=0.7007 * n * 1.2, Jm=0.011355 * n * n * scale,
                 Dm=0.0074356 * n * n * 0.8)
    plan = experiment.design(RIG)
    rate = 500.0
    u = [np.zeros(int(0.3 * rate))]
    for level in plan.levels[:5]:
        for sign in (1, -1):
            u.append(np.full(int(plan.hold * rate), sign * level))
        u.append(np.zeros(int(0.6 * rate)))
    u = np.concatenate(u)
    t, q, u = Generator(bench, rate_hz=rate).record(u)
    r = bench["r"]
    truth = {"b": bench["Kt"] / (bench["R"] * r), "c": (bench["Kt"] * bench["Kb"] / bench["R"] + bench["Dm"]) / r ** 2,
             "M_r": bench["Jm"] / r ** 2}
    return from_arrays(t, q[:, 0], q[:, 1], u), truth


def test_independent_generator():
    steps, truth = independent_recording()
    doc, _, _, _ = identify(steps, RIG, log=lambda _l: None)
    for key, tol in (("b", 0.05), ("c", 0.05), ("M_r", 0.15)):
        assert doc["combinations"][key]["value"] == pytest.approx(truth[key], rel=tol)


def test_split_recovers_the_constants_with_ra_and_no_load_current():
    true = load_rig("thesis").with_overrides({"actuator.back_emf_constant": 0.65, "actuator.damping": 0.01})
    q = combinations(true)
    act, r, b1 = true.actuator, true.actuator["pulley_radius"], true.cart["viscous_friction"]
    v0 = 12.0
    w0 = q["g"] * v0 / r
    i0 = (act["damping"] + b1 * r * r) * w0 / act["torque_constant"]  # torque balance at steady speed
    consts, notes = split(q, true, resistance=act["resistance"], no_load_current=i0, no_load_voltage=v0)
    for key in ("torque_constant", "back_emf_constant", "resistance", "inertia", "damping"):
        assert consts[key] == pytest.approx(act[key], rel=1e-9)
    assert any("no-load current" in n for n in notes)


def test_split_without_measurements_says_what_is_assumed():
    consts, notes = split(combinations(RIG), RIG)
    assert consts["torque_constant"] == pytest.approx(consts["back_emf_constant"])
    assert any("--resistance" in n for n in notes) and any("--no-load-current" in n for n in notes)


def _step(volts, seconds=0.8, swing=0.0):
    n = int(seconds * 1000)
    return Step(np.linspace(0, 0.1, n), swing * np.sin(np.linspace(0, 6, n)), np.full(n, volts), 1e-3, volts)


def test_what_is_missing():
    assert "nothing can be determined" in what_is_missing([], 0.1)[0]
    one_level = [_step(3.0), _step(-3.0)]
    text = " ".join(what_is_missing(one_level, 0.1))
    assert "two or more positive" in text and "two or more negative" in text
    assert "hold each step longer" in what_is_missing([_step(3.0, 0.2)], 0.1)[0]
    assert what_is_missing([_step(v) for v in (2.0, 4.0, -2.0, -4.0)], 0.1) == []


def test_no_steps_is_an_identify_error():
    t = np.arange(2000) * 1e-3
    with pytest.raises(IdentifyError, match="no voltage steps"):
        identify(from_arrays(t, 0 * t, 0 * t, 0 * t), RIG, log=lambda _l: None)


def test_swinging_steps_are_discarded():
    kept, dropped = split_swinging([_step(2.0), _step(3.0, swing=1.0)], math.radians(45))
    assert len(kept) == 1 and len(dropped) == 1 and dropped[0].volts == 3.0
