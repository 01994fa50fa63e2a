"""The launch files: ``ipb bringup``'s defaults and nodes, loaded without launch_ros.

The launch files are correct by construction: they declare ``ipb bringup``'s options with
its parser's defaults and start the NodeSpecs of :func:`ipb_bringup.cli_bringup.graph_nodes`.
``ros2 launch`` itself runs in tests/test_bringup_ros2_launch.py.
"""
import argparse
import importlib.util
from pathlib import Path

import pytest

from ipb_bringup import cli_bringup, launch_graph

LAUNCH_DIR = Path(__file__).resolve().parents[1] / "ipb_bringup" / "launch"
MODES = ("sim", "hil", "vision")


def _load(mode):
    spec = importlib.util.spec_from_file_location(f"{mode}_launch", LAUNCH_DIR / f"{mode}.launch.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # imports no launch module at load time
    return module


def _cli(*argv):
    parser = argparse.ArgumentParser()
    cli_bringup.add_arguments(parser)
    return parser.parse_args(list(argv))


@pytest.mark.parametrize("mode", MODES)
def test_launch_file_loads_without_launch_ros(mode):
    assert callable(_load(mode).generate_launch_description)


@pytest.mark.parametrize("mode", ["sim", "hil"])
def test_launch_defaults_are_ipb_bringups(mode):
    args = dict((n, d) for n, d, _ in launch_graph.launch_arguments(mode))
    assert args["controller"] == cli_bringup.DEFAULTS["controller"] == "lqr"
    assert args["rig"] == cli_bringup.DEFAULTS["rig"] == "upgraded"
    assert float(args["theta0"]) == cli_bringup.DEFAULTS["theta0"]
    assert args["namespace"] == "/ipb"


@pytest.mark.parametrize("mode", ["sim", "hil"])
def test_launch_nodes_are_ipb_bringups(mode, tmp_path):
    record = str(tmp_path / "r.mcap")
    expected = cli_bringup.graph_nodes(_cli(mode, "--record", record), record)
    got = launch_graph.node_specs(mode, {"record": record})
    assert [(s.package, s.executable) for s in got] == [(s.package, s.executable) for s in expected]
    for a, b in zip(got, expected):
        want = dict(b.parameters)
        if b.executable == "plant":  # no status monitor under ros2 launch
            want["wait_for_subscribers"] -= 1
        assert a.parameters == want
        assert a.namespace is None  # the nodes' own /ipb


def test_launch_arguments_reach_the_nodes(tmp_path):
    specs = launch_graph.node_specs("sim", {"controller": "pid", "rig": "thesis", "theta0": "2.0",
                                            "vision": "true", "record": str(tmp_path / "r.mcap"),
                                            "namespace": "/bench2"})
    by_exe = {s.executable: s for s in specs}
    assert by_exe["controller"].parameters["controller"] == "pid"
    assert by_exe["plant"].parameters["rig"] == "thesis"
    assert {"camera", "tracker"} <= set(by_exe)
    assert all(["-r", "__ns:=/bench2"] == s.ros_arguments()[-2:] for s in specs)


def test_vision_launch_is_the_camera_and_tracker_of_bringup_sim_vision(tmp_path):
    specs = launch_graph.node_specs("vision", {"record": str(tmp_path / "r.mcap")})
    assert [s.executable for s in specs] == ["camera", "tracker"]


def _ros2_sources():
    spec = importlib.util.spec_from_file_location("prepare_ros2", LAUNCH_DIR.parents[1] / "scripts" / "prepare_ros2.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.sources()


@pytest.mark.parametrize("mode", MODES)
def test_launch_description_builds_where_launch_ros_exists(mode):
    if _ros2_sources() is None:  # with ../shared/ros2, scripts/setup.sh prepared launch_ros: no skip
        pytest.importorskip("launch_ros", reason="no launch_ros and no ../shared/ros2 to prepare it from")
    description = _load(mode).generate_launch_description()
    names = {a.name for a in description.entities if hasattr(a, "default_value")}
    assert "namespace" in names
