"""``ros2 run ipb_control controller``: the swappable control law at a fixed rate.

Subscribes ``/ipb/joint_states``, ``/ipb/limit/left|right`` and the latched
calibration result; publishes ``/ipb/motor/voltage`` every ``1/rate`` s and a
latched JSON status on ``/ipb/control/status`` whenever the safety reason
changes.  A latched trip is cleared by the ``/ipb/control/reset`` service
(std_srvs/Trigger) or an std_msgs/Empty on the topic of the same name.
The law's parameters are the node parameters under its name, e.g.
``-p controller:=lqr -p lqr.Q:="[1.0, 100.0, 1.0, 1.0]"`` (undeclared names
are accepted for this).  Setting ``controller`` or a ``<law>.<key>`` at run
time swaps (or re-tunes) the law bumplessly.  ``trigger:=state`` computes
and publishes on each JointState arrival instead of on the timer (lower
latency when the DAQ's sample clock is the loop's clock); the timer then
only publishes the 0 V of a stale input, and the law's time is the state's
stamp (the sample clock), so a PID's dt is the sampling interval.
``excitation.levels`` / ``.hold`` / ``.dither`` / ``.dither_hold`` / ``.seed``
add set-point steps and a dither (:mod:`ipb_control.excitation`).  The status
carries the law record (:mod:`ipb_control.law_record`) a closed-loop replay
needs, republished when it changes.
"""
import json

from rcl_interfaces.msg import SetParametersResult
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from std_msgs.msg import Bool, Empty, Float64, String
from std_srvs.srv import Trigger
from sensor_msgs.msg import JointState

from ipb_msgs import contract, qos
from ipb_msgs.convert import ContractError, joint_state_to_arrays
from ipb_msgs.node_main import run
from ipb_msgs.rig import load_rig

from ..calibration_result import RESULT_TOPIC, CalibrationResult, CalibrationResultError
from ..excitation import Excitation
from ..law_record import loop_record
from ..loop import ControlLoop
from ..plugin import ControllerError, law_namespace

STATUS_TOPIC = "/ipb/control/status"
RESET_TOPIC = "/ipb/control/reset"


class ControllerNode(Node):
    def __init__(self):
        super().__init__("ipb_controller", allow_undeclared_parameters=True,
                         automatically_declare_parameters_from_overrides=True)
        p = {k: self._declare(k, v) for k, v in (
            ("rate", 500.0), ("controller", "zero"), ("rig", "thesis"),
            ("voltage_limit", 0.0), ("deviation_cutoff_deg", 30.0), ("stale_periods", 3.0),
            ("velocity_cutoff_hz", 80.0), ("wait_for_calibration", False), ("trigger", "timer"))}
        if p["trigger"] not in ("timer", "state"):
            raise ValueError(f"trigger must be timer or state, got {p['trigger']!r}")
        self.on_arrival = p["trigger"] == "state"
        options = {"stale_periods": p["stale_periods"],
                   "deviation_cutoff": p["deviation_cutoff_deg"] * 3.141592653589793 / 180.0}
        rig = load_rig(p["rig"])
        if p["voltage_limit"] > 0:
            options["voltage_limit"] = min(p["voltage_limit"], rig.voltage_limit)
        self.loop = ControlLoop(rig, p["controller"], self.law_params(p["controller"]), p["rate"], options,
                                p["velocity_cutoff_hz"], Excitation.from_dict(self.excitation_params()))
        self.calibrated = not p["wait_for_calibration"]
        self.t_state = None
        # No QoS event handlers: each one is rebuilt into the wait set on every executor
        # iteration, which at 500-1000 Hz is most of this node's CPU time.
        quiet_pub = {"event_callbacks": PublisherEventCallbacks(use_default_callbacks=False)}
        quiet_sub = {"event_callbacks": SubscriptionEventCallbacks(use_default_callbacks=False)}
        self.pub = self.create_publisher(Float64, contract.MOTOR_VOLTAGE, qos.COMMAND, **quiet_pub)
        self.status_pub = self.create_publisher(String, STATUS_TOPIC, qos.LATCHED, **quiet_pub)
        self.create_subscription(JointState, contract.JOINT_STATES, self.on_state, qos.SENSOR, **quiet_sub)
        self.create_subscription(Bool, contract.LIMIT_LEFT, lambda m: self.loop.on_limits(left=m.data),
                                 qos.LATCHED, **quiet_sub)
        self.create_subscription(Bool, contract.LIMIT_RIGHT, lambda m: self.loop.on_limits(right=m.data),
                                 qos.LATCHED, **quiet_sub)
        self.create_subscription(String, RESULT_TOPIC, self.on_calibration, qos.LATCHED, **quiet_sub)
        self.create_subscription(Empty, RESET_TOPIC, lambda _m: self.reset(), 10, **quiet_sub)
        self.create_service(Trigger, RESET_TOPIC, self.on_reset_service)
        self.add_on_set_parameters_callback(self.on_parameters)
        self.last_status = None
        self.create_timer(1.0 / p["rate"], self.on_timer)
        self.get_logger().info(f"controller {p['controller']} on rig {rig.name} at {p['rate']:g} Hz: "
                               f"{self.loop.controller.describe()}")

    def _declare(self, name, default):
        if not self.has_parameter(name):
            return self.declare_parameter(name, default).value
        value = self.get_parameter(name).value
        return float(value) if isinstance(default, float) and isinstance(value, int) else value

    def law_params(self, controller, changed=()):
        """The node parameters under the law's name, with ``changed`` ones applied."""
        prefix = law_namespace(controller) + "."
        out = {k: v.value for k, v in self.get_parameters_by_prefix(prefix[:-1]).items()}
        out.update({p.name[len(prefix):]: p.value for p in changed if p.name.startswith(prefix)})
        return out

    def excitation_params(self, changed=()):
        """The ``excitation.*`` node parameters, with ``changed`` ones applied."""
        out = {k: v.value for k, v in self.get_parameters_by_prefix("excitation").items()}
        out.update({p.name[len("excitation."):]: p.value for p in changed
                    if p.name.startswith("excitation.")})
        return out

    def now(self):
        """The law's time [s]: the newest state's stamp with ``trigger:=state``, else the node clock."""
        if self.on_arrival and self.t_state is not None:
            return self.t_state
        return self.get_clock().now().nanoseconds * 1e-9

    def on_state(self, msg):
        try:
            t, pos, vel = joint_state_to_arrays(msg)
        except ContractError as exc:
            self.get_logger().warning(str(exc), throttle_duration_sec=5.0)
            return
        self.loop.on_state(t, pos, vel)
        self.t_state = t
        if self.on_arrival:
            self.publish_command(timer=False)

    def on_calibration(self, msg):
        try:
            result = CalibrationResult.from_json(msg.data)
        except CalibrationResultError as exc:
            self.get_logger().error(str(exc))
            return
        self.loop.set_calibration(result.x_offset_m, result.soft_limits_m)
        self.calibrated = True
        self.get_logger().info(f"calibration applied: offset {result.x_offset_m:+.4f} m, "
                               f"soft limits {result.soft_limits_m}")

    def on_timer(self):
        if self.on_arrival:
            self.loop.timer_tick()
            if self.loop.fresh() or self.t_state is None:
                # Commands go out as states arrive; the timer only covers an input that went
                # stale (before the first state a 0 V would only be taken as an answer to it).
                return
        self.publish_command(timer=not self.on_arrival)

    def publish_command(self, timer=True):
        if not self.calibrated:
            return
        self.pub.publish(Float64(data=float(self.loop.tick(self.now(), timer=timer))))
        # Saturation comes and goes every few cycles; the status reports safety states only.
        reason = "ok" if self.loop.reason == "saturated" else self.loop.reason
        status = (self.loop.controller_name, reason, self.loop.envelope.latched, self.loop.version)
        if status != self.last_status:
            self.last_status = status
            self.status_pub.publish(String(data=json.dumps(
                {"controller": status[0], "reason": status[1], "latched": status[2],
                 "error": self.loop.last_error,
                 "law": loop_record(self.loop, "state" if self.on_arrival else "timer")})))

    def reset(self):
        self.loop.reset_safety()
        self.get_logger().info("safety trip reset")

    def on_reset_service(self, _request, response):
        was = self.loop.envelope.latched
        self.reset()
        response.success, response.message = True, f"cleared {was or 'nothing'}"
        return response

    def on_parameters(self, params):
        new = {p.name: p.value for p in params}
        if "rate" in new or "rig" in new:
            return SetParametersResult(successful=False, reason="rate and rig are fixed at start")
        name = new.get("controller", self.loop.controller_name)
        try:
            law_changed = "controller" in new or any(
                n.startswith(law_namespace(name) + ".") for n in new)
            if law_changed:
                self.loop.swap(name, self.law_params(name, params), t=self.now())
                self.get_logger().info(f"controller {name} (re)started: {self.loop.controller.describe()}")
            if any(n.startswith("excitation.") for n in new):
                self.loop.set_excitation(Excitation.from_dict(self.excitation_params(params)))
        except ControllerError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)


def main():
    run(ControllerNode)
