"""viewer/lab_requests.py: every field of a control request validated on the server (no ROS)."""
import json
import math

import pytest

from ipb_bringup.viewer.lab_requests import MAX_BODY, LabRequestError, parse

LAWS = ["lqr", "pid", "zero"]


def _body(**kw):
    return json.dumps({"client": "c1", "name": "Ada", **kw}).encode()


@pytest.mark.parametrize("data, words", [
    (b"{not json", "malformed JSON"),
    (b"[1, 2]", "JSON object"),
    (b"\xff\xfe", "malformed JSON"),
    (_body(action="explode"), "unknown action"),
    (json.dumps({"action": "law", "law": "lqr"}).encode(), "client"),
    (_body(action="law", law="nosuchlaw"), "unknown law"),
    (_body(action="law", law=["lqr"]), "unknown law"),
    (_body(action="param", param="lqr.R; rm -rf", value=1.0), "parameter name"),
    (b'{"client": "c1", "action": "param", "param": "lqr.R", "value": NaN}', "finite"),
    (b'{"client": "c1", "action": "param", "param": "lqr.R", "value": Infinity}', "finite"),
    (b'{"client": "c1", "action": "param", "param": "lqr.R", "value": -Infinity}', "finite"),
    (b'{"client": "c1", "action": "param", "param": "lqr.Q", "value": [1, NaN, 0, 0]}', "finite"),
    (_body(action="param", param="lqr.Q", value=[0.0] * 65), "at most 64"),
    (_body(action="param", param="lqr.design", value="x" * 300), "at most 256"),
    (_body(action="param", param="lqr.R", value={"a": 1}), "must be a number"),
    (_body(action="param", param="lqr.R"), "must be a number"),
    (_body(action="arm", armed="yes"), "true or false"),
    (_body(action="setpoint", x="0.1"), "must be a number"),
    (_body(action="setpoint", x=5.0), "within"),
    (b'{"client": "c1", "action": "setpoint", "x": NaN}', "finite"),
    (_body(action="tap", rad_s=True), "must be a number"),
    (_body(action="tap", rad_s=1e9), "within"),
    (_body(action="step", rad_s=0.5, window_s=0.01), "within"),
    (_body(action="pulse", volts=30, seconds=0.1), "within"),
    (_body(action="pulse", volts=3, seconds=0), "within"),
    (_body(action="pulse", volts=3, seconds=5), "within"),
    (_body(action="pulse", volts="3", seconds=0.1), "must be a number"),
    (_body(action="pulse", volts=math.nan, seconds=0.1), "must be finite"),
    (_body(action="pulse", volts=3), "must be a number"),
    (_body(action="step", disturbance="kick", rad_s=0.5), "disturbance must be"),
    (_body(action="record_start", recording="../etc/passwd"), "recording name"),
    (_body(action="record_start", recording=""), "recording name"),
    (_body(action="diagnose", recording="run1", effects="all"), "effects"),
])
def test_bad_requests_are_refused_with_a_sentence(data, words):
    with pytest.raises(LabRequestError) as info:
        parse(data, LAWS)
    assert words in str(info.value) and info.value.code == 400


def test_an_oversized_body_is_413():
    with pytest.raises(LabRequestError) as info:
        parse(b" " * (MAX_BODY + 1), LAWS)
    assert info.value.code == 413


@pytest.mark.parametrize("fields, args", [
    ({"action": "law", "law": "pid"}, {"law": "pid"}),
    ({"action": "param", "param": "lqr.Q", "value": [1, 2.5, 0, 0]}, {"param": "lqr.Q", "value": [1.0, 2.5, 0.0, 0.0]}),
    ({"action": "param", "param": "pid.kp", "value": 130}, {"param": "pid.kp", "value": 130}),
    ({"action": "param", "param": "armed", "value": False}, {"param": "armed", "value": False}),
    ({"action": "arm", "armed": False}, {"armed": False}),
    ({"action": "setpoint", "x": -0.2}, {"x": -0.2}),
    ({"action": "step", "rad_s": -0.5}, {"rad_s": -0.5, "window_s": 5.0}),
    ({"action": "pulse", "volts": -3, "seconds": 0.1}, {"volts": -3.0, "seconds": 0.1}),
    ({"action": "step", "disturbance": "pulse", "volts": 6, "seconds": 0.05, "window_s": 4},
     {"volts": 6.0, "seconds": 0.05, "window_s": 4.0}),
    ({"action": "diagnose", "recording": "run-1", "effects": ["cart_coulomb_friction"]},
     {"recording": "run-1", "effects": ["cart_coulomb_friction"]}),
    ({"action": "record_stop"}, {}),
])
def test_good_requests_come_out_clean(fields, args):
    req = parse(_body(**fields), LAWS)
    assert (req.client, req.name, req.action, req.args, req.takeover) == ("c1", "Ada", fields["action"], args, False)


def test_takeover_only_when_literally_true():
    assert parse(_body(action="claim", takeover=True), LAWS).takeover
    assert not parse(_body(action="claim", takeover="yes"), LAWS).takeover
    assert math.isclose(parse(_body(action="tap", rad_s=1), LAWS).args["rad_s"], 1.0)
