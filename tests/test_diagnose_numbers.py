"""Tests of ipb_sim.diagnose.numbers and of the text output's times: no ``nan``, times from the start."""
import copy
import json
import math
import re
from types import SimpleNamespace

import pytest

from ipb_sim.diagnose import numbers, suite
from ipb_sim.diagnose.data import uniform_recording
from ipb_sim.diagnose.pipeline import diagnose

NAN = float("nan")
#: An epoch start stamp [s] (2025-12-17), as a recording from a real bench has.
EPOCH = 1766008000.0


@pytest.mark.parametrize("value, text", [
    (0.123, "held-out error -12.3 %"),
    (NAN, f"held-out error not computed ({numbers.NOT_FINITE_HELDOUT})"),
    (None, f"held-out error not computed ({numbers.NOT_FINITE_HELDOUT})"),
])
def test_heldout_change(value, text):
    assert numbers.heldout_change(value) == text


@pytest.mark.parametrize("rms, text", [({"x": 1e-3, "theta": 2e-4}, "x 1 mm, theta 0.2 mrad"),
                                       ({"x": math.inf}, "x not computed")])
def test_rms_text(rms, text):
    assert numbers.rms_text(rms) == text


def test_json_text_holds_null_for_nan():
    assert json.loads(numbers.json_text({"a": [NAN, 1.0], "b": {"c": -math.inf}})) == {"a": [None, 1.0],
                                                                                      "b": {"c": None}}


def test_evidence_without_nan():
    text = numbers.heldout_evidence({"heldout_improvement": 0.2, "heldout_t": NAN, "delta_bic": 3.0})
    assert text == "held-out error -20.0 %, t not computed, dBIC 3"


@pytest.fixture(scope="module")
def epoch_diag():
    case = suite.Case("epoch", [{"name": "pendulum_coulomb_friction", "torque": 5e-4}], "swing", 3, duration=5.0)
    stamps, q, t_u, u, _ = suite.simulate_case(case)
    rec = uniform_recording(stamps + EPOCH, q, t_u + EPOCH, u, name="epoch")
    return diagnose(rec, _thesis(), effects=["pendulum_coulomb_friction"], discover=False)


def _thesis():
    from ipb_msgs.rig import load_rig
    return load_rig("thesis")


def test_text_times_are_from_the_recording_start(epoch_diag):
    from ipb_sim.diagnose.summary import summary_lines
    windows = epoch_diag.result["mismatch"]["windows"]
    assert windows and windows[0]["start"] > EPOCH  # the JSON keeps the stamps
    text = "\n".join(summary_lines(epoch_diag))
    assert "1766" not in text
    w = windows[0]
    assert f"{w['start'] - EPOCH:7.2f} .. {w['end'] - EPOCH:7.2f} s" in text


def test_nothing_prints_nan(epoch_diag, tmp_path):
    """A diverged held-out prediction: every number that depends on it says "not computed"."""
    from ipb_sim.diagnose.summary import summary_lines
    from ipb_sim.diagnose.report import write_report
    res = copy.deepcopy(epoch_diag.result)
    res["fit"]["holdout"]["improvement"] = NAN
    res["fit"]["holdout"]["improved_rms"] = {k: NAN for k in res["fit"]["holdout"]["improved_rms"]}
    for c in res["fit"]["candidates"]:
        c["evidence"].update(heldout_improvement=NAN, heldout_t=NAN, delta_bic=NAN)
    diag = SimpleNamespace(**{**vars(epoch_diag), "result": res})
    text = "\n".join(summary_lines(diag))
    assert "nan" not in text.lower() and numbers.NOT_FINITE_HELDOUT in text
    page = write_report(diag, tmp_path).read_text()
    words = re.sub(r'src="data:[^"]*"', "", page)  # the plots' base64 may spell anything
    assert "nan" not in words.lower() and numbers.NOT_FINITE_HELDOUT in words
    assert json.loads((tmp_path / "diagnosis.json").read_text())["fit"]["holdout"]["improvement"] is None
