"""``ros2 run ipb_daq bridge``: the serial bridge to the DAQ firmware (or its emulator).

Publishes /ipb/joint_states (firmware-stamped, drift-corrected), /ipb/limit/left|right
and /ipb/daq/diagnostics; subscribes /ipb/motor/voltage and keeps the firmware's
watchdog fed while the voltages are fresh; /ipb/daq/clear_latch releases the
limit latches.  Parameters: port, baud, rig, supply_voltage (0 = the rig's
voltage limit), command_timeout, velocity_cutoff_hz, cart_zero_counts,
cart_sign, pendulum_sign, reconnect_period.
"""
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64
from std_srvs.srv import Trigger

from ipb_daq import protocol as P
from ipb_daq.bridge_core import (CLEAR_LATCH_SERVICE, DIAGNOSTICS_TOPIC, CommandPolicy,
                                 DiagnosticsJudge, TelemetryDecoder)
from ipb_daq.conversions import CountScale
from ipb_daq.serial_link import SerialLink
from ipb_msgs import contract, qos
from ipb_msgs.commanders import CommanderGuard, endpoint_names
from ipb_msgs.convert import make_joint_state
from ipb_msgs.node_main import run
from ipb_msgs.rig import load_rig


class BridgeNode(Node):
    """Wiring of :class:`TelemetryDecoder`, :class:`CommandPolicy` and :class:`SerialLink`."""

    def __init__(self):
        super().__init__("daq_bridge")
        p = {name: self.declare_parameter(name, default).value for name, default in (
            ("port", "/dev/ttyACM0"), ("baud", 1000000), ("rig", "thesis"), ("supply_voltage", 0.0),
            ("command_timeout", 0.1), ("velocity_cutoff_hz", 50.0), ("cart_zero_counts", 0),
            ("cart_sign", 1), ("pendulum_sign", 1), ("reconnect_period", 1.0))}
        rig = load_rig(p["rig"])
        scale = CountScale.from_rig(rig, cart_zero=p["cart_zero_counts"], cart_sign=p["cart_sign"],
                                    pendulum_sign=p["pendulum_sign"])
        self.decoder = TelemetryDecoder(scale, p["velocity_cutoff_hz"])
        self.policy = CommandPolicy(p["supply_voltage"] or rig.voltage_limit, p["command_timeout"])
        self.pub_js = self.create_publisher(JointState, contract.JOINT_STATES, qos.SENSOR)
        self.pub_left = self.create_publisher(Bool, contract.LIMIT_LEFT, qos.LATCHED)
        self.pub_right = self.create_publisher(Bool, contract.LIMIT_RIGHT, qos.LATCHED)
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
        self.create_subscription(Float64, contract.MOTOR_VOLTAGE, self.on_voltage, qos.COMMAND)
        self.create_service(Trigger, CLEAR_LATCH_SERVICE, self.on_clear_latch)
        self.judge = DiagnosticsJudge()
        self.limits = None
        self.on_publish = None  # hook(sample, arrival, publish_time) for benchmarks
        self.link = SerialLink(p["port"], p["baud"], self.on_data, self.now_s, self.get_logger().info,
                               on_connect=self.on_connect, reconnect_period=p["reconnect_period"])
        self.create_timer(self.policy.keepalive / 2, self.on_tick)
        self.create_timer(1.0, self.on_diagnostics)
        self.commanders = CommanderGuard()  # two controllers must not fight: brake and say who
        self.create_timer(0.2, self.check_commanders)
        self.link.start()

    def now_s(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def on_connect(self):
        self.decoder.reset_link()
        self.limits = None

    def on_data(self, data, arrival):
        for s in self.decoder.feed(data, arrival):
            self.pub_js.publish(make_joint_state(s.stamp, s.position, s.velocity))
            if (s.limit_left, s.limit_right) != self.limits:
                self.limits = (s.limit_left, s.limit_right)
                self.pub_left.publish(Bool(data=s.limit_left))
                self.pub_right.publish(Bool(data=s.limit_right))
            if self.on_publish is not None:
                self.on_publish(s, arrival, self.now_s())

    def check_commanders(self):
        text = self.commanders.update(endpoint_names(self.get_publishers_info_by_topic(contract.MOTOR_VOLTAGE)))
        if text and self.commanders.conflict:
            self.get_logger().error(text)
        elif text:
            self.get_logger().info(text)
        if text and self.commanders.conflict:
            self.link.write(self.policy.brake(self.now_s()))

    def on_voltage(self, msg):
        if self.commanders.conflict:
            return  # braked; the firmware watchdog keeps it so
        self.link.write(self.policy.on_voltage(msg.data, self.now_s()))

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
        status = DiagnosticStatus(level=bytes([level]), name="ipb_daq: bridge", message=text,
                                  hardware_id=self.link.port,
                                  values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(msg)

    def close(self):
        self.link.stop()


def main():
    run(BridgeNode)


if __name__ == "__main__":
    main()
