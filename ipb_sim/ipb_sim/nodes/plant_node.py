"""``ros2 run ipb_sim plant``: the nonlinear plant simulator node.

Subscribes /ipb/motor/voltage, integrates the rig's plant model and publishes
/ipb/joint_states (quantised encoders + filtered-difference velocity),
/ipb/sim/true_joint_states (unquantised) and /ipb/limit/left|right, paced to
the wall clock (``time_scale`` 1) or faster; ``publish_clock`` publishes
/clock so other nodes can run with ``use_sim_time``.
"""
import time

from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64

from ipb_msgs import contract, qos
from ipb_msgs.convert import make_joint_state
from ipb_msgs.node_main import run
from ipb_msgs.units import seconds_to_stamp
from ipb_sim.bench import SimulatedBench


class PlantNode(Node):
    """Wiring of :class:`ipb_sim.bench.SimulatedBench` to the contract topics."""

    def __init__(self):
        super().__init__("plant")
        rig = self.declare_parameter("rig", "thesis").value
        rate = self.declare_parameter("rate", 500.0).value
        initial = self.declare_parameter("initial_state", [0.0, 0.0, 0.0, 0.0]).value
        timeout = self.declare_parameter("command_timeout", 0.05).value
        self.time_scale = self.declare_parameter("time_scale", 1.0).value
        self.publish_clock = self.declare_parameter("publish_clock", False).value
        # Hold time at 0 until this many nodes listen (the recorder sees the start).
        self.wait_for = self.declare_parameter("wait_for_subscribers", 0).value
        self.wait_for_truth = self.declare_parameter("wait_for_truth_subscribers", 0).value
        # ...and, optionally, until a controller is publishing (its start-up can take seconds).
        self.wait_command = self.declare_parameter("wait_for_command", False).value
        self.got_command = False
        self.wait_until = time.monotonic() + self.declare_parameter("wait_timeout", 10.0).value
        self.bench = SimulatedBench(rig, rate, list(initial), timeout)
        self.pub_meas = self.create_publisher(JointState, contract.JOINT_STATES, qos.SENSOR)
        self.pub_true = self.create_publisher(JointState, contract.SIM_TRUE_JOINT_STATES, qos.SENSOR)
        self.pub_left = self.create_publisher(Bool, contract.LIMIT_LEFT, qos.LATCHED)
        self.pub_right = self.create_publisher(Bool, contract.LIMIT_RIGHT, qos.LATCHED)
        self.pub_clock = self.create_publisher(Clock, "/clock", 10) if self.publish_clock else None
        self.create_subscription(Float64, contract.MOTOR_VOLTAGE, self.on_voltage, qos.COMMAND)
        self.t0_wall = time.monotonic()
        self.t0_stamp = 0.0 if self.publish_clock else time.time()
        self.limits = None
        self.create_timer(self.bench.dt / self.time_scale, self.on_tick)
        self.get_logger().info(f"plant: rig {self.bench.plant.rig.name}, {rate:g} Hz, "
                               f"initial state {list(initial)}")

    def on_voltage(self, msg):
        self.got_command = True
        self.bench.command(msg.data, self.bench.t)

    def on_tick(self):
        if self.wait_for or self.wait_for_truth or self.wait_command:
            now = time.monotonic()
            ready = (self.pub_meas.get_subscription_count() >= self.wait_for
                     and self.pub_true.get_subscription_count() >= self.wait_for_truth
                     and (self.got_command or not self.wait_command))
            if not ready and now < self.wait_until:
                return
            # Matching is asymmetric: give the readers 0.5 s to match us too.
            self.wait_until = min(self.wait_until, now + 0.5)
            if now < self.wait_until:
                return
            self.get_logger().info(f"{self.pub_meas.get_subscription_count()} subscribers: starting")
            self.wait_for, self.wait_for_truth, self.wait_command = 0, 0, False
            self.t0_wall = time.monotonic()
            self.t0_stamp = 0.0 if self.publish_clock else time.time()
        due = (time.monotonic() - self.t0_wall) * self.time_scale
        for _ in range(50):  # catch up after a late tick, bounded
            if self.bench.t + self.bench.dt > due + 1e-9:
                break
            s = self.bench.advance()
            stamp = self.t0_stamp + s.t
            self.pub_meas.publish(make_joint_state(stamp, s.position, s.velocity))
            self.pub_true.publish(make_joint_state(stamp, s.true_position, s.true_velocity))
            if self.pub_clock is not None:
                clock = Clock()
                clock.clock.sec, clock.clock.nanosec = seconds_to_stamp(stamp)
                self.pub_clock.publish(clock)
            if (s.limit_left, s.limit_right) != self.limits:
                self.limits = (s.limit_left, s.limit_right)
                self.pub_left.publish(Bool(data=s.limit_left))
                self.pub_right.publish(Bool(data=s.limit_right))


def main():
    run(PlantNode)


if __name__ == "__main__":
    main()
