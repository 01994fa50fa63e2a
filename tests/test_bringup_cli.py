"""The ipb command: dispatch, `ipb run` like `ros2 run`, one-line errors."""
import pytest

from conftest import ipb_command
from ipb_bringup import cli
from ipb_bringup.cli_run import executables


def test_help_lists_every_command(capsys):
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    for name in cli.COMMANDS:
        assert name in out


def test_unknown_command_exits_2(capsys):
    assert cli.main(["frobnicate"]) == 2
    assert "unknown command" in capsys.readouterr().err


@pytest.mark.parametrize("module", sorted(set(cli.COMMANDS.values())))
def test_every_command_module_has_the_interface(module):
    import importlib
    mod = importlib.import_module(module)
    assert callable(mod.add_arguments) and callable(mod.main) and mod.__doc__.strip()


@pytest.mark.parametrize("package, names", [("ipb_sim", {"plant"}), ("ipb_bringup", {"recorder", "ipb"}),
                                            ("ipb_control", {"controller"})])
def test_run_finds_the_colcon_executables(package, names):
    assert names <= set(executables(package))


@pytest.mark.parametrize("args, expect", [(["run", "no_such_pkg", "x"], "package 'no_such_pkg' not found"),
                                          (["run", "ipb_sim", "nope"], "no executable 'nope' in ipb_sim: ")])
def test_run_errors(ros_env, args, expect):
    proc = ipb_command(*args, env=ros_env)
    assert proc.returncode == 2 and expect in proc.stderr


def test_rig_show_and_bad_rig(tmp_path, ros_env):
    proc = ipb_command("rig", "show", "thesis", env=ros_env)
    assert proc.returncode == 0 and "torque_constant: 0.7007" in proc.stdout
    bad = tmp_path / "bad.yaml"
    bad.write_text("gravity: 9.81\ncart: {mass: -2, viscous_friction: 0}\nencoders: {counts_per_rev: 4}\n"
                   "track: {length: 1}\n")
    proc = ipb_command("rig", "check", str(bad), env=ros_env)
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"ipb rig: error: rig {bad}: cart.mass must be positive, got -2"


def test_bag_info_and_recover_errors(tmp_path, ros_env):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x00" * 100)
    for args in (["bag", "info", str(junk)], ["bag", "recover", str(junk), str(tmp_path / "o.mcap")]):
        proc = ipb_command(*args, env=ros_env)
        assert proc.returncode == 2 and proc.stderr.startswith("ipb bag: error:")


def test_error_line_is_one_line_with_the_file_for_os_errors():
    exc = FileNotFoundError(2, "No such file or directory", "in.mcap")
    assert cli.error_line("ipb kpi", exc) == "ipb kpi: error: in.mcap: No such file or directory"
    assert cli.error_line("ipb rig", ValueError("first\nsecond")) == "ipb rig: error: first"


@pytest.mark.parametrize("module", sorted(set(cli.COMMANDS.values()) | {"ipb_bringup.cli_play", "ipb_sim.cli_import"}))
def test_no_tool_prints_its_own_bad_input_exit(module):
    """Exit status 2 (bad input) comes from the one handler in ipb_bringup.cli only."""
    import importlib
    source = open(importlib.import_module(module).__file__).read()
    assert "return 2" not in source and "exit(2)" not in source


def test_bringup_summarizes_a_bag_its_killed_recorder_left(tmp_path):
    from ipb_bringup.cli_bringup import summarize_incomplete
    from ipb_msgs import bag, contract

    path = tmp_path / "run.mcap"
    writer = bag.BagWriter(path, chunk_size=256)
    for k in range(50):
        writer.write_joint_state(contract.JOINT_STATES, 0.01 * k, [0.0, 3.1])
    writer._stream.close()  # killed: chunks on disk, no summary or footer
    text = summarize_incomplete(str(path), -9, "truncated")
    assert text.startswith(f"The recorder (exit -9) did not close {path}; recovered ")
    n = int(text.split("; recovered ")[1].split()[0])
    assert 30 <= n < 50  # the torn last chunk is lost
    assert f"Encoders: {n} samples" in text and (tmp_path / "run_recovered.mcap").exists()


def _graph_args(argv):
    import argparse
    from ipb_bringup import cli_bringup
    parser = argparse.ArgumentParser()
    cli_bringup.add_arguments(parser)
    return cli_bringup, parser.parse_args(argv)


def test_param_reaches_the_bridge_in_hil_mode(tmp_path):
    # realtime_priority for HIL on the bench PC (docs/control.md) is passed this way
    cli_bringup, args = _graph_args(["hil", "--param", "bridge:realtime_priority=10",
                                     "--param", "controller:realtime_priority=10"])
    nodes = {n.executable: n for n in cli_bringup.graph_nodes(args, str(tmp_path / "r.mcap"))}
    assert nodes["bridge"].parameters["realtime_priority"] == 10
    assert nodes["controller"].parameters["realtime_priority"] == 10


def test_param_for_the_bridge_in_sim_mode_is_a_usage_error(tmp_path):
    from ipb_msgs.errors import UsageError
    cli_bringup, args = _graph_args(["sim", "--param", "bridge:realtime_priority=10"])
    with pytest.raises(UsageError, match="only in hil mode"):
        cli_bringup.graph_nodes(args, str(tmp_path / "r.mcap"))


@pytest.mark.parametrize("record, partial", [("out/run.mcap", "out/run.partial.mcap"), ("run", "run.partial.mcap"),
                                             ("/a.b/run.v2.mcap", "/a.b/run.v2.partial.mcap")])
def test_the_recorder_writes_a_partial_name_until_the_run_succeeded(record, partial):
    from ipb_bringup.cli_bringup import partial_path

    assert partial_path(record) == partial


def test_a_killed_recorders_partial_bag_is_recovered_beside_the_bag_asked_for(tmp_path):
    from ipb_bringup.cli_bringup import summarize_incomplete
    from ipb_msgs import bag, contract

    written = tmp_path / "run.partial.mcap"
    writer = bag.BagWriter(written, chunk_size=256)
    for k in range(50):
        writer.write_joint_state(contract.JOINT_STATES, 0.01 * k, [0.0, 3.1])
    writer._stream.close()  # killed: chunks on disk, no summary or footer
    text = summarize_incomplete(str(tmp_path / "run.mcap"), -9, "truncated", written=str(written))
    assert text.startswith(f"The recorder (exit -9) did not close {written}; recovered ")
    assert (tmp_path / "run_recovered.mcap").exists() and not (tmp_path / "run.mcap").exists()


@pytest.mark.parametrize("code, stats, closed", [(0, False, True), (-14, True, True), (-9, True, True),
                                                 (-14, False, False), (1, True, False), (None, True, False)])
def test_a_recorder_ended_by_signal_after_closing_its_bag_closed_it(tmp_path, code, stats, closed):
    """Its stats file is written right after the bag is closed: a kill in DDS teardown is no lost bag."""
    from ipb_bringup.cli_bringup import recorder_closed
    from ipb_bringup.delivery import stats_path

    if stats:
        (tmp_path / "recorder.stats.json").write_text("{}")
    assert stats_path(str(tmp_path), "recorder") == str(tmp_path / "recorder.stats.json")
    assert recorder_closed(str(tmp_path), code) is closed


def test_a_finished_bag_gets_its_name_though_the_recorder_died_in_teardown(tmp_path, capsys):
    from ipb_bringup.cli_bringup import _report
    from ipb_msgs import bag, contract

    partial, record = tmp_path / "run.partial.mcap", tmp_path / "run.mcap"
    writer = bag.BagWriter(partial)
    for k in range(50):
        writer.write_joint_state(contract.JOINT_STATES, 0.01 * k, [0.0, 3.1])
    writer.close()
    (tmp_path / "recorder.stats.json").write_text('{"topics": {}, "reliable": []}')
    code = _report(str(record), str(partial), str(tmp_path), {"recorder": -14, "plant": 0}, 50,
                   None, None, 0, 1.0, 0.5)
    assert code == 0 and record.exists() and not partial.exists()
    assert "ended by SIGALRM in its teardown" in capsys.readouterr().out
