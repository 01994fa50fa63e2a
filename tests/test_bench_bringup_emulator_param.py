"""``ipb bringup hil --param emulator:KEY=VALUE``: the day-one flow's faulted emulator under the controller."""
import argparse

import pytest

from ipb_bringup import cli_bringup
from ipb_msgs.errors import UsageError
from ipb_sim.daq_emulator_main import parse_args


def graph(argv, tmp_path):
    parser = argparse.ArgumentParser()
    cli_bringup.add_arguments(parser)
    args = parser.parse_args(argv)
    return {n.executable: n for n in cli_bringup.graph_nodes(args, str(tmp_path / "r.mcap"))}


def test_emulator_keeps_the_true_rig_while_the_controller_uses_the_identified_one(tmp_path):
    nodes = graph(["hil", "--rig", "out/motor/identified.yaml", "--param", "emulator:rig=upgraded",
                   "--param", "emulator:fault=motor_seed=3"], tmp_path)
    emu = nodes["emulator"].parameters
    assert emu["rig"] == "upgraded" and emu["fault"] == "motor_seed=3"
    assert nodes["controller"].parameters["rig"] == "out/motor/identified.yaml"


def test_the_emulator_parses_the_parameters():
    args = parse_args(["--ros-args", "-p", "fault:=motor_seed=3", "-p", "time_scale:=2.0"])
    assert args.fault == "motor_seed=3" and args.time_scale == 2.0


def test_emulator_param_in_sim_mode_is_a_usage_error(tmp_path):
    with pytest.raises(UsageError, match="only in hil mode"):
        graph(["sim", "--param", "emulator:fault=reverse_motor"], tmp_path)
