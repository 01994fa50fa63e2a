"""ipb_vision.strict_json: NaN/inf become null, everything else passes through."""
import json

import numpy as np
import pytest

from ipb_vision.strict_json import jsonable


@pytest.mark.parametrize("value, expected", [
    (float("nan"), None), (float("inf"), None), (-float("inf"), None), (1.5, 1.5), (3, 3),
    ("nan", "nan"), (None, None), (np.float64("nan"), None), (np.float64(2.0), 2.0),
    ({"a": [1.0, float("nan")], "b": (float("inf"), "x")}, {"a": [1.0, None], "b": [None, "x"]}),
])
def test_jsonable_replaces_non_finite_floats(value, expected):
    assert jsonable(value) == expected


def test_jsonable_output_is_strict_json():
    text = json.dumps(jsonable({"rms": float("nan"), "n": 3}), allow_nan=False)
    assert json.loads(text) == {"rms": None, "n": 3}


def test_report_no_longer_imports_the_cli():
    import ipb_vision.report as report

    assert "cli_compare" not in open(report.__file__).read()
