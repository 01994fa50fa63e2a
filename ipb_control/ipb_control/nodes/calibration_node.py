"""``ros2 run ipb_control calibration``: limit-switch homing (thesis section 4.3.5).

Drives ``/ipb/motor/voltage`` through :class:`ipb_control.calibration.Homing`
at ``rate`` Hz from ``/ipb/joint_states`` and ``/ipb/limit/left|right``,
then publishes the latched JSON result on ``/ipb/calibration/result`` and
stops commanding (the controller takes over: start it with
``wait_for_calibration:=true``).  The phase and a human-readable message go
to the latched ``/ipb/calibration/status``.  On abort the motor gets 0 V.
The node stays up after finishing so the latched result remains available.
"""
import json
import time

from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64, String
from std_srvs.srv import Trigger

from ipb_msgs import contract, qos
from ipb_msgs.convert import ContractError, joint_state_to_arrays
from ipb_msgs.node_main import run
from ipb_msgs.rig import load_rig

from ..calibration import PAUSE_LEFT, PAUSE_RIGHT, Homing, config_for_rig
from ..calibration_result import RESULT_TOPIC, STATUS_TOPIC


class CalibrationNode(Node):
    def __init__(self):
        super().__init__("ipb_calibration")
        rig = load_rig(self.declare_parameter("rig", "thesis").value)
        rate = float(self.declare_parameter("rate", 100.0).value)
        seek = float(self.declare_parameter("seek_voltage", 0.0).value)
        margin = float(self.declare_parameter("soft_margin", 0.05).value)
        self.homing = Homing(config_for_rig(rig, seek_voltage=seek or None, soft_margin=margin))
        self.x = None
        self.x_time = None
        self.left = self.right = False
        self.pub = self.create_publisher(Float64, contract.MOTOR_VOLTAGE, qos.COMMAND)
        self.result_pub = self.create_publisher(String, RESULT_TOPIC, qos.LATCHED)
        self.status_pub = self.create_publisher(String, STATUS_TOPIC, qos.LATCHED)
        self.create_subscription(JointState, contract.JOINT_STATES, self.on_state, qos.SENSOR)
        self.create_subscription(Bool, contract.LIMIT_LEFT, lambda m: setattr(self, "left", m.data), qos.LATCHED)
        self.create_subscription(Bool, contract.LIMIT_RIGHT, lambda m: setattr(self, "right", m.data), qos.LATCHED)
        # The real DAQ (and its emulator) brake and latch at a switch until told otherwise.
        self.clear_latch = self.create_client(Trigger, contract.DAQ_CLEAR_LATCH)
        self.last_phase = None
        self.last_message = None
        self.t_start = time.monotonic()
        self.timer = self.create_timer(1.0 / rate, self.on_timer)

    def on_state(self, msg):
        try:
            _, pos, _ = joint_state_to_arrays(msg)
        except ContractError as exc:
            self.get_logger().warning(str(exc), throttle_duration_sec=5.0)
            return
        self.x, self.x_time = float(pos[0]), time.monotonic()

    def on_timer(self):
        now = time.monotonic()
        if self.x is None and now - self.t_start < 2.0:
            return  # give discovery a moment before the first JointState counts as missing
        age = now - (self.t_start if self.x_time is None else self.x_time)
        volts = self.homing.update(now, self.x, self.left, self.right, age)
        self.pub.publish(Float64(data=float(volts)))
        if self.homing.phase != self.last_phase:
            self.last_phase = self.homing.phase
            # braking at a switch (0 V): release the DAQ's latch so the next phase can drive away
            if self.homing.phase in (PAUSE_LEFT, PAUSE_RIGHT) and self.clear_latch.service_is_ready():
                self.clear_latch.call_async(Trigger.Request())
                self.get_logger().info("at the switch: clearing the DAQ latch")
        if self.homing.message != self.last_message:
            self.last_message = self.homing.message
            log = self.get_logger().error if self.homing.phase == "aborted" else self.get_logger().info
            log(self.homing.message)
            self.status_pub.publish(String(data=json.dumps(
                {"phase": self.homing.phase, "message": self.homing.message})))
        if self.homing.finished:
            if self.homing.result is not None:
                self.result_pub.publish(String(data=self.homing.result.to_json()))
            self.timer.cancel()


def main():
    run(CalibrationNode)
