"""Every node declares every parameter with a description (``ros2 param describe``).

Each node class is built in this process (they are importable, ~50 lines of wiring) in a
context of its own, and every parameter it declared, apart from rclpy's own, must carry a
description; parameters read only at start are read-only.
"""
import pytest

pytestmark = pytest.mark.ros

NODES = [("ipb_sim.nodes.plant_node", "PlantNode"), ("ipb_control.nodes.controller_node", "ControllerNode"),
         ("ipb_control.nodes.calibration_node", "CalibrationNode"), ("ipb_daq.nodes.bridge_node", "BridgeNode"),
         ("ipb_vision.nodes.tracker_node", "TrackerNode"), ("ipb_sim.camera.camera_node", "CameraNode"),
         ("ipb_bringup.nodes.recorder_node", "RecorderNode")]
RCLPY_OWN = {"use_sim_time", "start_type_description_service"}


def _build(module, cls, context):
    """``module.cls()`` created in ``context`` (the node classes take no context argument)."""
    import importlib

    import rclpy

    node_class = getattr(importlib.import_module(module), cls)
    original = rclpy.node.Node.__init__

    def in_context(self, *a, **k):
        original(self, *a, context=context, **k)

    rclpy.node.Node.__init__ = in_context
    try:
        return node_class()
    finally:
        rclpy.node.Node.__init__ = original


@pytest.mark.parametrize("module, cls", NODES)
def test_every_parameter_has_a_descriptor(module, cls, tmp_path):
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context, args=["--ros-args", "-p", f"output:={tmp_path / 'r.mcap'}",
                                      "-p", f"port:={tmp_path / 'no_such_port'}"])
    node = _build(module, cls, context)
    try:
        names = [n for n in node.list_parameters([], 0).names if n not in RCLPY_OWN]
        assert names
        for name in names:
            assert node.describe_parameter(name).description, f"{cls}: {name} has no description"
    finally:
        if hasattr(node, "close"):
            node.close()
        node.destroy_node()
        rclpy.shutdown(context=context)


@pytest.mark.parametrize("module, cls", NODES[:1] + NODES[1:2] + NODES[3:4])
def test_realtime_priority_is_declared_off_by_default(module, cls, tmp_path):
    """Plant, controller and bridge: ``realtime_priority`` (read at start, 0 = normal scheduling)."""
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context, args=["--ros-args", "-p", f"port:={tmp_path / 'no_such_port'}"])
    node = _build(module, cls, context)
    try:
        assert node.get_parameter("realtime_priority").value == 0
        d = node.describe_parameter("realtime_priority")
        assert d.read_only and "SCHED_FIFO" in d.description
        assert node.fast.realtime_priority == 0
    finally:
        if hasattr(node, "close"):
            node.close()
        node.destroy_node()
        rclpy.shutdown(context=context)


def test_controller_law_parameters_follow_the_law(tmp_path):
    """The active law's parameters carry the law's descriptions and ranges; a swap redeclares."""
    import rclpy

    from ipb_control.nodes.controller_node import ControllerNode
    from ipb_control.laws.pid import PIDController

    rclpy.init(args=["--ros-args", "-p", "controller:=pid", "-p", "pid.kp:=50.0", "-p", "rig:=upgraded"])
    try:
        node = ControllerNode()
        d = node.describe_parameter("pid.derivative_cutoff_hz")
        assert d.description == PIDController.descriptions["derivative_cutoff_hz"]
        assert d.floating_point_range[0].to_value == PIDController.ranges["derivative_cutoff_hz"][1]
        assert node.get_parameter("pid.kp").value == 50.0 and node.loop.controller.params["kp"] == 50.0
        bad = node.set_parameters([rclpy.parameter.Parameter("pid.tracking_time", value=-1.0)])[0]
        assert not bad.successful and "tracking_time" in bad.reason
        assert not node.set_parameters([rclpy.parameter.Parameter("rate", value=10.0)])[0].successful
        assert node.set_parameters([rclpy.parameter.Parameter("pid.kd", value=3.0)])[0].successful
        assert node.loop.controller.params["kd"] == 3.0
        assert node.set_parameters([rclpy.parameter.Parameter("controller", value="lqr")])[0].successful
        for _ in range(2000):  # the redeclaration runs right after the callback, on the executor
            rclpy.spin_once(node, timeout_sec=0.01)
            names = set(node.list_parameters([], 0).names)
            if "lqr.Q" in names:
                break
        assert {"lqr.Q", "lqr.R"} <= names and not any(n.startswith("pid.") for n in names)
        node.close()  # stops its wait-set thread before the handles go
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
