"""Tests of the ``ipb diagnose`` and ``ipb bench-suite`` command modules: exit codes, outputs."""
import json

import pytest

from ipb_bringup.cli import main as ipb_main


def _one_error_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ipb ")
    assert "Traceback" not in err[0]
    return err[0]


def test_corrupt_bag_exits_2_with_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not a bag at all" * 100)
    assert ipb_main(["diagnose", str(bad), "--quiet"]) == 2
    assert "error" in _one_error_line(capsys)


def test_missing_topics_exit_2(tmp_path, capsys):
    from ipb_msgs.bag import BagWriter
    from ipb_msgs import contract
    path = tmp_path / "empty.mcap"
    with BagWriter(path) as bag:
        bag.write_bool(contract.LIMIT_LEFT, 0.0, False)
    assert ipb_main(["diagnose", str(path), "--quiet"]) == 2
    assert "/ipb/joint_states" in _one_error_line(capsys)


@pytest.mark.parametrize("rig_text", ["gravity: [", "cart: {mass: -1}\ngravity: 9.8\nencoders: {}\ntrack: {}"])
def test_bad_rig_exits_2(tmp_path, capsys, rig_text):
    rig = tmp_path / "rig.yaml"
    rig.write_text(rig_text)
    assert ipb_main(["diagnose", str(tmp_path / "x.mcap"), "--rig", str(rig), "--quiet"]) == 2
    assert "rig" in _one_error_line(capsys)


def test_bench_suite_bad_rig_exits_2(tmp_path, capsys):
    assert ipb_main(["bench-suite", str(tmp_path), "--rig", "nosuchrig"]) == 2
    _one_error_line(capsys)


def test_diagnose_writes_json_report_and_rig(tmp_path, capsys):
    from ipb_sim.diagnose import suite
    from ipb_msgs.rig import load_rig
    case = suite.Case("cli_case", [{"name": "pendulum_coulomb_friction", "torque": 5e-4}], "swing", 3,
                      duration=12.0)
    suite.write_case(case, tmp_path)
    out = tmp_path / "out.json"
    code = ipb_main(["diagnose", str(tmp_path / "cli_case.mcap"), "--json", str(out), "--report",
                                str(tmp_path / "rep"), "--effects", "pendulum_coulomb_friction", "--quiet"])
    assert code == 0
    text = capsys.readouterr().out
    assert "WHERE" in text and "WHAT" in text and "held-out" in text
    res = json.loads(out.read_text())
    assert set(res) == {"findings", "indistinguishable", "mismatch", "fit", "discovered", "complete"}
    assert res["complete"] is True
    assert res["findings"][0]["effect"] == "pendulum_coulomb_friction"
    html = (tmp_path / "rep" / "index.html").read_text()
    # 4 plots, and 2 residual-force plots when the term search ran.
    assert html.count("data:image/png;base64,") == (6 if res["fit"]["discovery"]["ran"] else 4)
    improved = load_rig(str(tmp_path / "rep" / "improved.yaml"))
    assert improved.effects[0]["name"] == "pendulum_coulomb_friction"


@pytest.mark.parametrize("stop", [KeyboardInterrupt, OSError(28, "No space left on device")])
def test_a_failure_while_writing_the_report_leaves_no_output(tmp_path, capsys, monkeypatch, stop):
    """JSON and rig are written before the report; a Ctrl-C or an error then must leave none of them."""
    import types

    from ipb_msgs.rig import load_rig
    from ipb_sim.diagnose import pipeline, report, suite
    case = suite.Case("cli_case", [], "swing", 3, duration=4.0)
    suite.write_case(case, tmp_path)

    def broken_report(*args, **kwargs):
        raise stop
    # the diagnosis itself is not under test here: a finished one, then the report fails
    monkeypatch.setattr(pipeline, "diagnose", lambda rec, rig, **kw: types.SimpleNamespace(
        improved_rig=load_rig("thesis"), result={"fit": {"verdict": "nothing found"}}, rec=rec))
    monkeypatch.setattr(report, "write_report", broken_report)
    code = ipb_main(["diagnose", str(tmp_path / "cli_case.mcap"), "--json", str(tmp_path / "out.json"),
                     "--report", str(tmp_path / "rep"), "--rig-out", str(tmp_path / "rig.yaml"), "--quiet"])
    err = capsys.readouterr().err
    assert (code, err.strip()) == ((130, "ipb diagnose: interrupted") if stop is KeyboardInterrupt else
                                   (2, "ipb diagnose: error: No space left on device"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cli_case.mcap"]
