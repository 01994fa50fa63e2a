"""``ros2 run ipb_daq bridge``: the serial bridge to the DAQ firmware (or its emulator).

Publishes joint_states (firmware-stamped, drift-corrected), limit/left|right
(relative to the node's namespace, /ipb by default) and its parser and link counters on
/diagnostics; subscribes motor/voltage and keeps the firmware's
watchdog fed while the voltages are fresh; /ipb/daq/clear_latch releases the
limit latches.  Parameters: port, baud, rig, supply_voltage (0 = the rig's
voltage limit), command_timeout, velocity_cutoff_hz, cart_zero_counts,
cart_sign, pendulum_sign, reconnect_period, stats_file (counts as JSON at exit).
The voltage subscription and the keep-alive timer run in an
:class:`ipb_msgs.fast_loop.FastLoop` thread on raw CDR bytes, and JointStates
are published as CDR bytes from the serial reader thread (issue 11: a busy
executor delayed the keep-alive past the firmware's 50 ms watchdog).
"""
import json
from array import array

from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64
from std_srvs.srv import Trigger

from ipb_daq import protocol as P
from ipb_daq.bridge_core import CLEAR_LATCH_SERVICE, CommandPolicy, DiagnosticsJudge, TelemetryDecoder
from ipb_daq.conversions import CountScale
from ipb_daq.serial_link import SerialLink
from ipb_msgs import contract, qos, realtime
from ipb_msgs.cdr import JointStateEncoder, decode_float64
from ipb_msgs.commanders import CommanderGuard
from ipb_msgs.contract import relative
from ipb_msgs.diagnostics import DiagnosticsPublisher
from ipb_msgs.fast_loop import FastLoop
from ipb_msgs.stamps import write_stamps
from ipb_msgs.node_main import SOURCE_LINGER_S, run
from ipb_msgs.ros_params import declarer
from ipb_msgs.rig import load_rig


#: Every parameter of the node and what it is (``ros2 param describe``; read-only: read at start).
PARAMETERS = {
    "port": "serial port of the DAQ (or the emulator's pty)",
    "baud": "serial baud rate [bit/s]",
    "rig": "rig preset name or YAML file",
    "supply_voltage": "motor supply [V] (0 = the rig's voltage limit)",
    "command_timeout": "stop feeding the firmware watchdog after this long without a command [s]",
    "velocity_cutoff_hz": "cut-off of the velocity estimate [Hz]",
    "cart_zero_counts": "cart encoder count at x = 0",
    "cart_sign": "+1 or -1: cart encoder direction",
    "pendulum_sign": "+1 or -1: pivot encoder direction",
    "reconnect_period": "retry a lost port this often [s]",
    "stats_file": "write publish/command counts and stamps here at exit ('' = none)",
    "realtime_priority": realtime.PARAMETER_DESCRIPTION + " (here: the command thread and the serial reader)",
}


class BridgeNode(Node):
    """Wiring of :class:`TelemetryDecoder`, :class:`CommandPolicy` and :class:`SerialLink`."""

    #: keep the writers after the last sample, for a recorder that is behind (ipb_msgs.node_main)
    LINGER_S = SOURCE_LINGER_S

    def __init__(self):
        super().__init__("daq_bridge", namespace=contract.NAMESPACE)
        param = declarer(self, PARAMETERS)
        p = {name: param(name, default) for name, default in (
            ("port", "/dev/ttyACM0"), ("baud", 1000000), ("rig", "thesis"), ("supply_voltage", 0.0),
            ("command_timeout", 0.1), ("velocity_cutoff_hz", 50.0), ("cart_zero_counts", 0),
            ("cart_sign", 1), ("pendulum_sign", 1), ("reconnect_period", 1.0), ("stats_file", ""),
            ("realtime_priority", 0))}
        self.stats_file = p["stats_file"]
        rig = load_rig(p["rig"])
        scale = CountScale.from_rig(rig, cart_zero=p["cart_zero_counts"], cart_sign=p["cart_sign"],
                                    pendulum_sign=p["pendulum_sign"])
        self.decoder = TelemetryDecoder(scale, p["velocity_cutoff_hz"])
        self.policy = CommandPolicy(p["supply_voltage"] or rig.voltage_limit, p["command_timeout"])
        self.pub_js = self.create_publisher(JointState, relative(contract.JOINT_STATES), qos.SENSOR)
        self.pub_left = self.create_publisher(Bool, relative(contract.LIMIT_LEFT), qos.LATCHED)
        self.pub_right = self.create_publisher(Bool, relative(contract.LIMIT_RIGHT), qos.LATCHED)
        self.diagnostics = DiagnosticsPublisher(self)
        self.fast = FastLoop(self, "ipb-bridge-commands", p["realtime_priority"])
        self.fast.subscribe(Float64, relative(contract.MOTOR_VOLTAGE), self.on_voltage, qos.COMMAND)
        self.encoder = JointStateEncoder()
        self.published = 0
        self.stamps = array("d")  # of every JointState published: the summary finds them in the bag
        self.create_service(Trigger, relative(CLEAR_LATCH_SERVICE), self.on_clear_latch)
        self.judge = DiagnosticsJudge()
        self.limits = None
        self.on_publish = None  # hook(sample, arrival, publish_time) for benchmarks
        self.link = SerialLink(p["port"], p["baud"], self.on_data, self.now_s, self.get_logger().info,
                               on_connect=self.on_connect, reconnect_period=p["reconnect_period"],
                               realtime_priority=p["realtime_priority"])
        self.fast.timer(self.policy.keepalive / 2, self.on_tick)
        self.create_timer(1.0, self.on_diagnostics)
        self.commanders = CommanderGuard()  # two controllers must not fight: brake and say who
        self.create_timer(0.2, self.check_commanders)  # the graph query outside the loop's lock
        self.fast.start()
        self.link.start()

    def now_s(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def on_connect(self):
        self.decoder.reset_link()
        self.limits = None

    def on_data(self, data, arrival):
        """Serial reader thread: decode and publish (quietly nothing once shutdown began)."""
        try:
            self._publish_samples(data, arrival)
        except Exception:
            if self.context.ok():
                raise
            # SIGINT shut the context down under the reader thread: "publisher's context is
            # invalid" is the end of the run, not an error (issue 11)

    def _publish_samples(self, data, arrival):
        if not self.context.ok():
            return
        for s in self.decoder.feed(data, arrival):
            self.pub_js.publish(self.encoder.encode(s.stamp, s.position, s.velocity))
            self.published += 1
            self.stamps.append(s.stamp)
            if (s.limit_left, s.limit_right) != self.limits:
                self.limits = (s.limit_left, s.limit_right)
                self.pub_left.publish(Bool(data=s.limit_left))
                self.pub_right.publish(Bool(data=s.limit_right))
            if self.on_publish is not None:
                self.on_publish(s, arrival, self.now_s())

    def check_commanders(self):
        if self.commanders.check(self) and self.commanders.conflict:
            with self.fast.lock:
                self.link.write(self.policy.brake(self.now_s()))

    def on_voltage(self, data):
        if self.commanders.conflict:
            return  # braked; the firmware watchdog keeps it so
        self.link.write(self.policy.on_voltage(decode_float64(data), self.now_s()))

    def on_tick(self):
        frame = self.policy.on_tick(self.now_s())
        if frame is not None:
            self.link.write(frame)

    def on_clear_latch(self, request, response):
        response.success = self.link.write(P.pack_command(P.clear_latch()))
        response.message = "CLEAR_LATCH sent" if response.success else "DAQ not connected"
        return response

    def on_diagnostics(self):
        values = self.decoder.diagnostics()
        values.update(connected=self.link.connected.is_set(), commands_stale=self.policy.stale,
                      commands_sent=self.policy.sent_commands, port_lost=self.link.lost_count,
                      commanders=self.commanders.message())
        level, text = self.judge.judge(values, self.now_s())
        self.diagnostics.publish("serial link", level, text, values, hardware_id=self.link.port)

    def on_stop(self):
        """A stop (or the launcher's death): forward no more voltages and brake the motor now."""
        self.fast.stop()
        self.link.write(self.policy.brake(self.now_s()))

    def close(self):
        self.fast.stop()
        self.link.stop()
        values = self.decoder.diagnostics()
        facts = {"joint_states_published": self.published, "commands_received": self.policy.received_commands,
                 "commands_sent": self.policy.sent_commands, "frames_ok": values.get("parser_frames_ok", 0),
                 "frames_lost": values.get("parser_frames_lost", 0), "port_lost": self.link.lost_count,
                 "watchdog_trips_while_commanding": self.judge.watchdog_trips}
        self.get_logger().info("bridge: " + ", ".join(f"{k} {v}" for k, v in facts.items()))
        if self.stats_file:
            with open(self.stats_file, "w") as f:
                json.dump(facts, f)
            write_stamps(self.stats_file, self.stamps)


def main():
    run(BridgeNode)


if __name__ == "__main__":
    main()
