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

When the machine cannot keep up, the clock slows uniformly
(:class:`ipb_sim.pacing.Pacer`): a backlog of up to ``max_lag`` s is caught
up, anything more slips; no physics is skipped.  At exit the node logs how
fast it ran ("ran at 0.62x real time"), the samples that left late and the
samples that got 0 V because the command was older than ``command_timeout``;
``stats_file`` (a path) gets the same as JSON.

A tap on the rod (the lab panel's disturbance): an std_msgs/Float64 on ``sim/tap`` adds that
many rad/s to the pendulum's angular velocity at the next sample (an angular impulse of
``J_pivot`` times it); a non-finite value or one beyond :data:`MAX_TAP` rad/s is ignored and logged.
A voltage pulse (the other disturbance): an std_msgs/Float64MultiArray ``[volts, seconds]`` on
``sim/voltage_pulse`` adds ``volts`` to the motor's voltage for ``seconds`` of sim time
(:meth:`ipb_sim.bench.SimulatedBench.pulse`: saturated with the command; non-finite, beyond
±24 V or outside (0, 2] s: ignored and logged).
"""
import json
from array import array
import time

from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64, Float64MultiArray

from ipb_msgs import contract, qos, realtime
from ipb_msgs.cdr import JointStateEncoder, decode_float64
from ipb_msgs.commanders import CommanderGuard
from ipb_msgs.contract import relative
from ipb_msgs.diagnostics import DiagnosticsPublisher
from ipb_msgs.fast_loop import FastLoop
from ipb_msgs.stamps import write_stamps
from ipb_msgs.node_main import SOURCE_LINGER_S, run
from ipb_msgs.ros_params import declarer
from ipb_msgs.units import seconds_to_stamp
from ipb_sim.bench import PulseError, SimulatedBench
from ipb_sim.pacing import Pacer
from ipb_sim.health import plant_report

#: Topic of a tap on the rod (relative to the node's namespace), std_msgs/Float64 [rad/s].
TAP_TOPIC = "sim/tap"
#: Largest tap accepted [rad/s]: about a 45 deg swing from hanging on the thesis rod.
MAX_TAP = 20.0
#: Topic of a voltage pulse (relative), std_msgs/Float64MultiArray ``[volts V, duration s]``.
PULSE_TOPIC = "sim/voltage_pulse"


#: Every parameter of the node and what it is (``ros2 param describe``; read-only: read at start).
PARAMETERS = {
    "rig": "rig preset name or YAML file",
    "rate": "sample rate [Hz]",
    "initial_state": "[x m, theta rad, x_dot m/s, theta_dot rad/s] at t = 0",
    "command_timeout": "a voltage is held at most this long without a new command [s], then 0 V",
    "time_scale": "sim seconds per wall second",
    "lockstep": "each sample waits for the command answering it",
    "lockstep_timeout": "lockstep: longest wait for an answer [s, wall]",
    "publish_clock": "publish /clock (sim time) for use_sim_time nodes",
    "wait_for_subscribers": "hold time at 0 until this many nodes subscribe to joint_states",
    "wait_for_truth_subscribers": "...and this many to sim/true_joint_states",
    "wait_for_command": "...and until a voltage command arrived",
    "wait_timeout": "start anyway after this long [s, wall]",
    "max_lag": "largest backlog the paced plant catches up on [s]; beyond it the sim clock slows",
    "stats_file": "write publish/command counts and stamps here at exit ('' = none)",
    "realtime_priority": realtime.PARAMETER_DESCRIPTION,
}


class PlantNode(Node):
    """Wiring of :class:`ipb_sim.bench.SimulatedBench` to the contract topics."""

    #: keep the writers after the last sample, for a recorder that is behind (ipb_msgs.node_main)
    LINGER_S = SOURCE_LINGER_S

    def __init__(self):
        super().__init__("plant", namespace=contract.NAMESPACE)
        param = declarer(self, PARAMETERS)
        rig = param("rig", "thesis")
        rate = param("rate", 500.0)
        initial = param("initial_state", [0.0, 0.0, 0.0, 0.0])
        timeout = param("command_timeout", 0.05)
        self.time_scale = param("time_scale", 1.0)
        self.lockstep = param("lockstep", False)
        self.lockstep_timeout = param("lockstep_timeout", 1.0)
        max_lag = param("max_lag", 0.02)
        self.stats_file = param("stats_file", "")
        self.publish_clock = param("publish_clock", False) or self.lockstep
        # Hold time at 0 until this many nodes listen (the recorder sees the start).
        self.wait_for = param("wait_for_subscribers", 0)
        self.wait_for_truth = param("wait_for_truth_subscribers", 0)
        # ...and, optionally, until a controller is publishing (its start-up can take seconds).
        self.wait_command = param("wait_for_command", False)
        self.got_command = False
        self.wait_until = time.monotonic() + param("wait_timeout", 10.0)
        self.bench = SimulatedBench(rig, rate, list(initial), timeout)
        self.pacer = Pacer(self.bench.dt, self.time_scale, max_lag)
        self.published = self.commands = 0
        self.stamps = array("d")  # of every JointState published: the summary finds them in the bag
        self.pub_meas = self.create_publisher(JointState, relative(contract.JOINT_STATES), qos.SENSOR)
        self.pub_true = self.create_publisher(JointState, relative(contract.SIM_TRUE_JOINT_STATES), qos.SENSOR)
        self.pub_left = self.create_publisher(Bool, relative(contract.LIMIT_LEFT), qos.LATCHED)
        self.pub_right = self.create_publisher(Bool, relative(contract.LIMIT_RIGHT), qos.LATCHED)
        self.pub_clock = self.create_publisher(Clock, "/clock", 10) if self.publish_clock else None
        # the sample timer and the command arrive in one wait-set thread, as raw CDR bytes
        self.fast = FastLoop(self, "ipb-plant-loop", param("realtime_priority", 0))
        self.encoder = JointStateEncoder()
        self.sub_voltage = self.fast.subscribe(Float64, relative(contract.MOTOR_VOLTAGE), self.on_voltage,
                                               qos.COMMAND)
        self.diagnostics = DiagnosticsPublisher(self)
        self.window = {"samples": 0, "timeouts": 0, "lockstep": 0, "wall": time.monotonic()}
        # the executor's timers take the loop's lock only around shared state (not the graph
        # query or the publish): a lock held by this normal-priority thread delays the loop
        self.create_timer(1.0, self.on_diagnostics)
        self.t0_stamp = 0.0 if self.publish_clock else time.time()
        self.limits = None
        self.answered, self.sent_wall, self.lockstep_timeouts = True, 0.0, 0
        if self.lockstep:
            self.wait_for = max(self.wait_for, 1)  # someone to answer
        self.started = not (self.wait_for or self.wait_for_truth or self.wait_command)
        self.fast.timer(self.bench.dt / self.time_scale, self.on_tick)
        self.commanders = CommanderGuard()  # two controllers must not fight: brake and say who
        self.create_timer(0.2, self.check_commanders)
        self.create_subscription(Float64, relative(TAP_TOPIC), self.fast.locked(self.on_tap), 10)
        self.create_subscription(Float64MultiArray, relative(PULSE_TOPIC), self.fast.locked(self.on_pulse), 10)
        self.fast.start()
        self.get_logger().info(f"plant: rig {self.bench.plant.rig.name}, {rate:g} Hz, "
                               f"initial state {list(initial)}")

    def check_commanders(self):
        self.commanders.check(self)  # the graph query, outside the lock (the loop reads .conflict)
        if self.commanders.conflict:
            with self.fast.lock:
                self.bench.command(0.0, self.bench.t)  # 0 V across the motor: it brakes

    def on_tap(self, msg):
        tap = float(msg.data)
        if not abs(tap) <= MAX_TAP:  # also NaN
            self.get_logger().warning(f"tap of {tap!r} rad/s ignored (at most {MAX_TAP:g})")
            return
        self.bench.state[3] += tap
        self.get_logger().info(f"tap: {tap:+.3f} rad/s on the rod at t = {self.bench.t:.3f} s")

    def on_pulse(self, msg):
        try:
            if len(msg.data) != 2:
                raise PulseError(f"a pulse is [volts, seconds], got {len(msg.data)} numbers")
            self.bench.pulse(msg.data[0], msg.data[1])
        except PulseError as exc:
            self.get_logger().warning(f"voltage pulse ignored: {exc}")
            return
        self.get_logger().info(f"voltage pulse: {msg.data[0]:+.3f} V for {msg.data[1]:.3f} s at t = {self.bench.t:.3f} s")

    def on_voltage(self, data):
        self.got_command = self.answered = True
        self.commands += 1
        self.bench.command(0.0 if self.commanders.conflict else decode_float64(data), self.bench.t)
        if self.lockstep and self.started:
            self.step_lockstep()  # the next sample at once (if due) instead of at the next tick

    def close(self):
        self.fast.stop()
        if self.lockstep_timeouts:
            self.get_logger().warning(f"lockstep: {self.lockstep_timeouts} samples got no answer "
                                      f"within {self.lockstep_timeout:g} s")
        facts = {"samples_published": self.published, "commands_received": self.commands,
                 "realtime_factor": self.pacer.realtime_factor, "sim_time_s": self.pacer.sim_t,
                 "slips": self.pacer.slips, "slipped_wall_s": self.pacer.slipped_wall,
                 "late_samples": self.pacer.late, "stale_command_samples": self.bench.timeouts,
                 "lockstep_timeouts": self.lockstep_timeouts, "lockstep": self.lockstep}
        self.get_logger().info(f"plant: {self.published} samples, {self.commands} commands, "
                               f"{self.pacer.describe()}, {self.bench.timeouts} samples with the "
                               f"command older than {self.bench.command_timeout:g} s (0 V)")
        if self.stats_file:
            with open(self.stats_file, "w") as f:
                json.dump(facts, f)
            write_stamps(self.stats_file, self.stamps)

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
            self.pacer.start(time.monotonic())
            self.t0_stamp = 0.0 if self.publish_clock else time.time()
        if self.lockstep:
            self.step_lockstep()
            return
        for _ in range(self.pacer.due(time.monotonic())):  # a bounded catch-up, then a slower clock
            self.publish(self.bench.advance())

    def step_lockstep(self):
        """At most one sample per tick, once the previous one was answered (or timed out)."""
        now = time.monotonic()
        if not self.answered:
            if now < self.sent_wall + self.lockstep_timeout:
                return
            self.lockstep_timeouts += 1
            self.window["lockstep"] += 1
            self.get_logger().warning("lockstep: no command answered the last sample in time",
                                      throttle_duration_sec=5.0)
        if not self.pacer.due(now, limit=1):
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
        self.published += 1
        self.stamps.append(stamp)
        self.pub_meas.publish(self.encoder.encode(stamp, s.position, s.velocity))
        self.window["samples"] += 1
        self.window["timeouts"] += self.bench.command_timed_out()
        self.pub_true.publish(self.encoder.encode(stamp, s.true_position, s.true_velocity))
        if (s.limit_left, s.limit_right) != self.limits:
            self.limits = (s.limit_left, s.limit_right)
            self.pub_left.publish(Bool(data=s.limit_left))
            self.pub_right.publish(Bool(data=s.limit_right))

    def on_diagnostics(self):
        with self.fast.lock:
            now, w = time.monotonic(), self.window
            level, message, values = plant_report(w["samples"], now - w["wall"], 1.0 / self.bench.dt,
                                                  self.time_scale, w["timeouts"], w["lockstep"], self.started)
            self.window = {"samples": 0, "timeouts": 0, "lockstep": 0, "wall": now}
        self.diagnostics.publish("simulation", level, message, values, hardware_id=self.bench.plant.rig.name)


def main():
    run(PlantNode)


if __name__ == "__main__":
    main()
