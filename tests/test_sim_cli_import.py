"""``ipb bag import`` command module: exit codes, one-line errors, output summary."""

import numpy as np
import pytest

from ipb_bringup.cli import main as ipb_main
from ipb_msgs import bag
from ipb_sim import cli_import


def _run(argv):
    """Run ``ipb bag import`` through the one CLI error handler."""
    return ipb_main(["bag", "import", *argv])


def test_help_line_is_the_docstrings_first_line():
    assert cli_import.__doc__.splitlines()[0].startswith("Turn CSV or MATLAB .mat columns")


def test_csv_import_writes_the_contract_topics(tmp_path, capsys):
    src = tmp_path / "run.csv"
    src.write_text("time_ms,angle,volts\n0,0.0,1\n2,0.1,2\n4,0.2,3\n")
    out = tmp_path / "run.mcap"
    assert _run([str(src), str(out), "--time", "time_ms", "--time-scale", "0.001",
                 "--theta", "angle", "--voltage", "volts"]) == 0
    assert bag.topics(out) == {"/ipb/joint_states": 3, "/ipb/motor/voltage": 3}
    t, pos, _ = bag.read_joint_states(out)
    np.testing.assert_allclose(t, [0.0, 0.002, 0.004])
    np.testing.assert_allclose(pos[:, 1], [0.0, 0.1, 0.2])
    printed = capsys.readouterr().out
    assert "wrote 3 samples" in printed and "note: no x column" in printed


@pytest.mark.parametrize("extra, message", [
    (["--theta", "nope"], "no column or variable 'nope'"),
    (["--theta", "angle", "--segments", "a,b"], "--segments"),
    (["--theta", "angle", "--every", "0"], "every"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, extra, message):
    src = tmp_path / "run.csv"
    src.write_text("t,angle\n0,0\n1,1\n")
    assert _run([str(src), str(tmp_path / "o.mcap"), "--time", "t"] + extra) == 2
    err = capsys.readouterr().err
    assert err.startswith("ipb bag import: error: ") and message in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_missing_source_is_exit_2(tmp_path, capsys):
    assert _run([str(tmp_path / "none.mat"), str(tmp_path / "o.mcap"), "--theta", "a", "--rate", "1"]) == 2
    assert "no such file" in capsys.readouterr().err


def test_unwritable_output_is_exit_2(tmp_path, capsys):
    src = tmp_path / "run.csv"
    src.write_text("t,angle\n0,0\n1,1\n")
    assert _run([str(src), str(tmp_path / "no_dir" / "o.mcap"), "--time", "t", "--theta", "angle"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ipb bag import: error:") and "cannot write" in err


@pytest.mark.parametrize("csv, extra, message", [
    ("t,angle\n-1,0\n-0.99,0.1\n", [], "times must not be negative"),
    ("t,angle\n0,0\n0.01,0.1\n", ["--delimiter", ",;"], "--delimiter must be one character"),
    ("t,angle\n0,0\n0.01,0.1\n", ["--time-scale", "nan"], "argument --time-scale: 'nan' is not a finite number"),
    ("t,angle\n0,0\n0.01,0.1\n", ["--x", "angle", "--x-scale", "inf"], "argument --x-scale"),
])
def test_bad_times_and_options_leave_no_bag(tmp_path, capsys, csv, extra, message):
    src = tmp_path / "run.csv"
    src.write_text(csv)
    assert _run([str(src), str(tmp_path / "run.mcap"), "--time", "t", "--theta", "angle", *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv"]


@pytest.mark.parametrize("output", ["run.csv", "link.csv"])
def test_the_output_may_not_be_the_source_even_through_a_link(tmp_path, capsys, output):
    src = tmp_path / "run.csv"
    src.write_text("t,angle\n0,0\n0.01,0.1\n")
    (tmp_path / "link.csv").symlink_to(src)
    assert _run([str(src), str(tmp_path / output), "--time", "t", "--theta", "angle"]) == 2
    assert "is the input" in capsys.readouterr().err
    assert src.read_text() == "t,angle\n0,0\n0.01,0.1\n"
