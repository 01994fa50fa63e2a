"""Tests of ipb_sim.diagnose.batch_table: the folder command's summary rows, without ``nan``."""
import pytest

from ipb_sim.diagnose import batch_table

NAN = float("nan")


def _fake_result(improvement=0.25, findings=("track_tilt",), complete=True):
    return {"findings": [{"effect": f} for f in findings], "complete": complete,
            "fit": {"verdict": "x", "nominal": {"failure": None}, "holdout": {"improvement": improvement},
                    "seconds": 3.0}}


@pytest.mark.parametrize("result, verdict, gain", [
    (_fake_result(), "1 finding", 0.25),
    (_fake_result(NAN, ()), "unexplained residual", None),
    (_fake_result(0.5, ("a", "b"), complete=False), "incomplete (interrupted)", 0.5),
])
def test_summary_row(result, verdict, gain):
    row = batch_table.row_of("rec", result)
    assert (row["verdict"], row["fit_gain"]) == (verdict, gain)
    assert "nan" not in " ".join(batch_table.markdown([row]))


def test_failed_row_and_progress_line():
    row = batch_table.failed_row("rec", "DiagnoseError: no /ipb/joint_states messages")
    assert batch_table.progress_line(2, 5, row) == "[2/5] rec: failed: DiagnoseError: no /ipb/joint_states messages"
    assert batch_table.cells(row)[4:] == ("\u2014", "\u2014")
