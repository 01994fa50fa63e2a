"""The controller node's ``estimator`` parameters: selection at start, switch and refusal at run time."""
import pytest

pytestmark = pytest.mark.ros


def test_estimator_is_selected_switched_and_a_failing_design_refused():
    import rclpy

    from ipb_control.estimator import VelocityEstimator
    from ipb_control.estimators import KalmanEstimator
    from ipb_control.nodes.controller_node import ControllerNode

    rclpy.init(args=["--ros-args", "-p", "controller:=lqr", "-p", "rig:=upgraded", "-p", "estimator:=kalman",
                     "-p", "estimator_process_noise_v:=0.2"])
    try:
        node = ControllerNode()
        assert isinstance(node.loop.estimator, KalmanEstimator)
        assert node.loop.estimator.process_noise_v == 0.2
        assert node.describe_parameter("estimator").description.startswith("state estimator")
        running = node.loop.estimator
        bad = node.set_parameters([rclpy.parameter.Parameter("estimator_pivot_noise", value=-1.0)])[0]
        assert not bad.successful
        assert bad.reason == ("kalman: pivot_noise must be a finite standard deviation >= 0, got -1.0")
        zero = node.set_parameters_atomically([rclpy.parameter.Parameter("estimator_process_noise_v", value=0.0),
                                               rclpy.parameter.Parameter("estimator_pivot_noise", value=0.0)])
        assert not zero.successful and "does not stabilise" in zero.reason
        assert node.loop.estimator is running and node.loop.controller_name == "lqr"
        assert node.get_parameter("estimator_pivot_noise").value == 0.1  # refused: unchanged
        ok = node.set_parameters([rclpy.parameter.Parameter("estimator", value="filtered_difference")])[0]
        assert ok.successful and isinstance(node.loop.estimator, VelocityEstimator)
        assert node.loop.controller_name == "lqr"
        bad_name = node.set_parameters([rclpy.parameter.Parameter("estimator", value="luenberger")])[0]
        assert not bad_name.successful and "estimator must be one of" in bad_name.reason
        node.close()
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
