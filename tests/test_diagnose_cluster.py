"""Tests of ipb_sim.diagnose.cluster: jobs on Dask, a raising job retried once, results in order."""
import os
from pathlib import Path

import pytest


def test_a_job_that_raises_is_retried_once(tmp_path):
    from ipb_sim.diagnose.cluster import JobFailed, each_result, open_client
    with open_client(workers=1) as client:
        out = dict(each_result(client, _fails_first_time, [str(tmp_path / "a"), str(tmp_path / "b")]))
        never = dict(each_result(client, _always_fails, [1]))
    assert out == {0: "second try", 1: "second try"}
    assert isinstance(never[0], JobFailed) and never[0].kind == "RuntimeError"


def _fails_first_time(flag):
    if not os.path.exists(flag):
        Path(flag).write_text("tried")
        raise RuntimeError("first try fails")
    return "second try"


def _always_fails(_):
    raise RuntimeError("always")


@pytest.mark.parametrize("workers", [1, 2])
def test_map_results_keeps_item_order(workers):
    from ipb_sim.diagnose.cluster import map_results
    assert list(map_results(_square, range(5), workers=workers)) == [0, 1, 4, 9, 16]


def test_map_results_names_a_failed_job():
    from ipb_sim.diagnose.cluster import map_results
    with pytest.raises(RuntimeError, match="job 0"):
        list(map_results(_always_fails, [7], workers=2))


def _square(x):
    return x * x
