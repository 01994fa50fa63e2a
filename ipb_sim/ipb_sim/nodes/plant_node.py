"""``ros2 run ipb_sim plant``: the nonlinear plant simulator node.

Subscribes /ipb/motor/voltage, integrates the rig's plant model and publishes
/ipb/joint_states (quantised encoders + filtered-difference velocity),
/ipb/sim/true_joint_states (unquantised) and /ipb/limit/left|right, paced to
the wall clock (``time_scale`` 1) or faster; ``publish_clock`` publishes
/clock so other nodes can run with ``use_sim_time``.

``lockstep:=true`` makes runs repeatable on a loaded machine: each sample
waits for the voltage answering it (at most ``lockstep_timeout`` wall
seconds, then the hold rule applies) and the plant never catches up after a
stall; sim time is published on /clock.  Pair it with the controller's
``trigger:=state`` and ``use_sim_time:=true``.  The command computed from
the sample at t is applied from t to t + 1/rate (no transport delay).
"""
import time

from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64

from ipb_msgs import contract, qos
from ipb_msgs.commanders import CommanderGuard, endpoint_names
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
        self.lockstep = self.declare_parameter("lockstep", False).value
        self.lockstep_timeout = self.declare_parameter("lockstep_timeout", 1.0).value
        self.publish_clock = self.declare_parameter("publish_clock", False).value or self.lockstep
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
        self.sub_voltage = self.create_subscription(Float64, contract.MOTOR_VOLTAGE, self.on_voltage,
                                                    qos.COMMAND)
        self.t0_wall = time.monotonic()
        self.t0_stamp = 0.0 if self.publish_clock else time.time()
        self.limits = None
        self.answered, self.sent_wall, self.lockstep_timeouts = True, 0.0, 0
        if self.lockstep:
            self.wait_for = max(self.wait_for, 1)  # someone to answer
        self.started = not (self.wait_for or self.wait_for_truth or self.wait_command)
        self.create_timer(self.bench.dt / self.time_scale, self.on_tick)
        self.commanders = CommanderGuard()  # two controllers must not fight: brake and say who
        self.create_timer(0.2, self.check_commanders)
        self.get_logger().info(f"plant: rig {self.bench.plant.rig.name}, {rate:g} Hz, "
                               f"initial state {list(initial)}")

    def check_commanders(self):
        text = self.commanders.update(endpoint_names(self.get_publishers_info_by_topic(contract.MOTOR_VOLTAGE)))
        if text and self.commanders.conflict:
            self.get_logger().error(text)
        elif text:
            self.get_logger().info(text)
        if self.commanders.conflict:
            self.bench.command(0.0, self.bench.t)  # 0 V across the motor: it brakes

    def on_voltage(self, msg):
        self.got_command = self.answered = True
        self.bench.command(0.0 if self.commanders.conflict else msg.data, self.bench.t)
        if self.lockstep and self.started:
            self.step_lockstep()  # the next sample at once (if due) instead of at the next tick

    def close(self):
        if self.lockstep_timeouts:
            self.get_logger().warning(f"lockstep: {self.lockstep_timeouts} samples got no answer "
                                      f"within {self.lockstep_timeout:g} s")

    def on_tick(self):
        if self.wait_for or self.wait_for_truth or self.wait_command:
            now = time.monotonic()
            ready = (self.pub_meas.get_subscription_count() >= self.wait_for
                     and self.pub_true.get_subscription_count() >= self.wait_for_truth
                     and (self.got_command or not self.wait_command)
                     # lockstep: the first answer must not be lost to an unmatched reader
                     and (self.sub_voltage.get_publisher_count() > 0 or not self.lockstep))
            if not ready and now < self.wait_until:
                return
            # Matching is asymmetric: give the readers 0.5 s to match us too.
            self.wait_until = min(self.wait_until, now + 0.5)
            if now < self.wait_until:
                return
            self.get_logger().info(f"{self.pub_meas.get_subscription_count()} subscribers: starting")
            self.wait_for, self.wait_for_truth, self.wait_command = 0, 0, False
            self.started = True
            self.t0_wall = time.monotonic()
            self.t0_stamp = 0.0 if self.publish_clock else time.time()
        if self.lockstep:
            self.step_lockstep()
            return
        due = (time.monotonic() - self.t0_wall) * self.time_scale
        for _ in range(50):  # catch up after a late tick, bounded
            if self.bench.t + self.bench.dt > due + 1e-9:
                break
            self.publish(self.bench.advance())

    def step_lockstep(self):
        """At most one sample per tick, once the previous one was answered (or timed out)."""
        now = time.monotonic()
        if not self.answered:
            if now < self.sent_wall + self.lockstep_timeout:
                return
            self.lockstep_timeouts += 1
            self.get_logger().warning("lockstep: no command answered the last sample in time",
                                      throttle_duration_sec=5.0)
        elif self.bench.t + self.bench.dt > (now - self.t0_wall) * self.time_scale + 1e-9:
            return  # not due: never faster than time_scale x real time
        self.answered = False
        self.sent_wall = now
        self.publish(self.bench.advance())

    def publish(self, s):
        """Publish one :class:`~ipb_sim.bench.Sample` (clock first, then states and switches)."""
        stamp = self.t0_stamp + s.t
        if self.pub_clock is not None:  # before the sample, so sim-time readers are not behind it
            clock = Clock()
            clock.clock.sec, clock.clock.nanosec = seconds_to_stamp(stamp)
            self.pub_clock.publish(clock)
        self.pub_meas.publish(make_joint_state(stamp, s.position, s.velocity))
        self.pub_true.publish(make_joint_state(stamp, s.true_position, s.true_velocity))
        if (s.limit_left, s.limit_right) != self.limits:
            self.limits = (s.limit_left, s.limit_right)
            self.pub_left.publish(Bool(data=s.limit_left))
            self.pub_right.publish(Bool(data=s.limit_right))

def main():
    run(PlantNode)


if __name__ == "__main__":
    main()
