"""Tests of ipb_sim.diagnose.trials: no single candidate ends a diagnosis; Ctrl-C keeps a partial result."""
import json
import math

import pytest

from ipb_sim.diagnose import suite
from ipb_sim.diagnose.candidates import Engine
from ipb_sim.diagnose.data import uniform_recording
from ipb_sim.diagnose.errors import DiagnosisInterrupted
from ipb_sim.diagnose.pipeline import diagnose
from ipb_sim.diagnose.trials import FitDiverged, attempt, finite
from ipb_sim.terms import TermError

#: The error message a pair fit produced on physics outside the catalogue (issue 24).
NEGATIVE_DELAY = "input_delay.delay must not be negative, got -0.00124"
TRIED = ["pendulum_coulomb_friction", "input_delay"]


@pytest.fixture(scope="module")
def rec():
    case = suite.Case("pivot_friction", [{"name": "pendulum_coulomb_friction", "torque": 5e-4}], "steps_swing", 3,
                      duration=5.0)
    stamps, q, t_u, u, _ = suite.simulate_case(case)
    return uniform_recording(stamps, q, t_u, u, name="pivot_friction")


@pytest.fixture(scope="module")
def rig():
    from ipb_msgs.rig import load_rig
    return load_rig("thesis")


def test_attempt_returns_the_value_or_records_the_failure():
    failed, lines = [], []
    assert attempt("a", lambda: 3, failed, lines.append) == 3
    assert failed == [] and lines == []

    def bad():
        raise TermError(NEGATIVE_DELAY)
    assert attempt("input_delay alone", bad, failed, lines.append) is None
    assert failed == [{"trial": "input_delay alone", "reason": NEGATIVE_DELAY}]
    assert lines == [f"  skipped input_delay alone: {NEGATIVE_DELAY}"]


@pytest.mark.parametrize("error", [KeyError("a programming error"), KeyboardInterrupt()])
def test_attempt_lets_other_exceptions_through(error):
    def raise_it():
        raise error
    with pytest.raises(type(error)):
        attempt("x", raise_it, [])


def test_finite_rejects_a_diverged_fit():
    class Fitted:
        train_cost = math.nan
    with pytest.raises(FitDiverged):
        finite(Fitted())


def _inject(monkeypatch, fail):
    """Engine.fit raises what ``fail(effects, call_number)`` returns (None: fits normally)."""
    real = Engine.fit
    calls = []

    def fit(self, effects, *a, **k):
        calls.append(tuple(effects))
        error = fail(tuple(effects), len(calls))
        if error is not None:
            raise error
        return real(self, effects, *a, **k)
    monkeypatch.setattr(Engine, "fit", fit)
    return calls


def test_a_candidate_with_an_invalid_effect_is_skipped(monkeypatch, rec, rig):
    _inject(monkeypatch, lambda effects, n: TermError(NEGATIVE_DELAY) if "input_delay" in effects else None)
    res = diagnose(rec, rig, effects=TRIED, discover=False).result
    assert res["complete"] is True
    assert [f["effect"] for f in res["findings"]] == ["pendulum_coulomb_friction"]
    delay = next(c for c in res["fit"]["candidates"] if c["effect"] == "input_delay")
    assert delay["skipped"] == f"its fit failed: {NEGATIVE_DELAY}"
    assert {"trial": "input_delay alone", "reason": NEGATIVE_DELAY} in res["fit"]["failed_trials"]
    json.dumps(res, allow_nan=False)


@pytest.mark.parametrize("first_failing_call", [2, 3, 4])
def test_any_later_fit_failing_still_ends_in_a_result(monkeypatch, rec, rig, first_failing_call):
    """Every fit from the n-th on fails (the single fits, the polish, the final refit, ...)."""
    calls = _inject(monkeypatch, lambda effects, n: (
        ArithmeticError("singular") if n >= first_failing_call else None))
    res = diagnose(rec, rig, effects=TRIED, discover=False).result
    assert len(calls) >= first_failing_call
    assert res["complete"] is True and res["fit"]["failed_trials"]
    assert all(t["reason"] == "singular" for t in res["fit"]["failed_trials"])


def test_ctrl_c_keeps_a_partial_result_marked_incomplete(monkeypatch, rec, rig):
    _inject(monkeypatch, lambda effects, n: KeyboardInterrupt() if n == 2 else None)
    with pytest.raises(DiagnosisInterrupted) as stop:
        diagnose(rec, rig, effects=TRIED, discover=False)
    res = stop.value.diagnosis.result
    assert isinstance(stop.value, KeyboardInterrupt)
    assert res["complete"] is False and res["fit"]["interrupted"] == "during the catalogue search"
    assert res["fit"]["verdict"].startswith("incomplete (interrupted during the catalogue search)")
    assert [c["effect"] for c in res["fit"]["candidates"]] == ["pendulum_coulomb_friction"]
    json.dumps(res, allow_nan=False)


def test_cli_writes_the_partial_json_on_ctrl_c(monkeypatch, tmp_path, capsys):
    from ipb_bringup.cli import main as ipb_main
    case = suite.Case("cli_stop", [{"name": "pendulum_coulomb_friction", "torque": 5e-4}], "steps_swing", 3,
                      duration=5.0)
    suite.write_case(case, tmp_path)
    _inject(monkeypatch, lambda effects, n: KeyboardInterrupt() if n == 2 else None)
    out = tmp_path / "partial.json"
    code = ipb_main(["diagnose", str(tmp_path / "cli_stop.mcap"), "--json", str(out), "--quiet",
                     "--effects", *TRIED, "--no-discover"])
    assert code == 130
    assert json.loads(out.read_text())["complete"] is False
