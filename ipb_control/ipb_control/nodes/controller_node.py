"""``ros2 run ipb_control controller``: the swappable control law at a fixed rate.

Subscribes ``joint_states``, ``limit/left|right`` and the latched
calibration result (names relative to the node's namespace, ``/ipb`` by
default); publishes ``motor/voltage`` every ``1/rate`` s and, typed for
plotting (:mod:`ipb_msgs.contract`), ``control/law_demand`` (the law's
output before the envelope), ``control/envelope_reason`` (a code) and
``control/state_estimate`` every ``internals_every`` cycles, ``control/safety`` (a latched
DiagnosticStatus) and the latched JSON ``control/status`` (with the law record a closed-loop
replay needs, :mod:`ipb_control.law_record`) whenever the safety reason changes, and its health on
``/diagnostics`` once a second.  A latched trip is cleared by the
``control/reset`` service (std_srvs/Trigger) or an std_msgs/Empty on the
topic of the same name.

Every parameter is declared with a description (``ros2 param describe``);
those read only at start are read-only.  The active law's parameters are
declared as ``<law>.<key>`` with the law's defaults, descriptions and ranges
(``ros2 param list`` shows them); ``-p lqr.Q:="[1.0, 100.0, 1.0, 1.0]"`` sets
them at start.  Setting ``controller`` at run time swaps the law bumplessly
(its parameters are then declared, the old law's undeclared); setting a
``<law>.<key>`` re-tunes it; a value the law refuses is rejected with the
law's reason, which ``ros2 param set`` prints.  ``trigger:=state``
computes and publishes on each JointState arrival instead of on the timer
(lower latency when the DAQ's sample clock is the loop's clock); the timer
then only publishes the 0 V of a stale input, and the law's time is the
state's stamp (the sample clock), so a PID's dt is the sampling interval; that timer is a
watchdog each arrival re-arms (:class:`ipb_msgs.fast_loop.Watchdog`: real-time, a kernel timer
that re-arming does not wake; otherwise a ROS timer of the loop): its first tick comes 1.5
periods after a state, then one per period, so the input is stale half a period later than with
a free-running timer.  ``realtime_priority``
(default 0, off) puts the loop thread and its DDS threads under ``SCHED_FIFO``
(:mod:`ipb_msgs.realtime`; docs/control.md).
The JointState subscription is taken raw (CDR bytes) by an :class:`ipb_msgs.fast_loop.FastLoop`
(issue 11: the executor and message objects cost most of a core at 1 kHz): with
``realtime_priority`` > 0 it is answered in the DDS thread that received it (a direct
subscription: one thread wake-up per sample) and the watchdog is a kernel timer; at normal
priority both run in the loop's thread (see the comment in ``__init__``).  The executor serves
the rest under the loop's lock.  No DDS entity may be created after the loop started (see
``FastLoop.start``).
``estimator`` selects the state estimator (``filtered_difference`` or ``kalman``,
:mod:`ipb_control.estimators`); it and its ``estimator_*`` noises may be set at run time: a
setting whose design fails is refused with the reason and the running estimator kept.
``excitation.levels`` / ``.hold`` / ``.dither`` / ``.dither_hold`` / ``.seed``
(given at start) add set-point steps and a dither (:mod:`ipb_control.excitation`).
"""
import json
import time

from diagnostic_msgs.msg import DiagnosticStatus
from rcl_interfaces.msg import SetParametersResult
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from std_msgs.msg import Bool, Empty, Float64, String, UInt8
from std_srvs.srv import Trigger
from sensor_msgs.msg import JointState

from ipb_msgs import contract, qos, realtime
from ipb_msgs.contract import relative
from ipb_msgs.cdr import CdrError, JointStateDecoder, JointStateEncoder, encode_float64, encode_uint8
from ipb_msgs.diagnostics import DiagnosticsPublisher, status
from ipb_msgs.fast_loop import FastLoop
from ipb_msgs.node_main import run
from ipb_msgs.ros_params import descriptor
from ipb_msgs.rig import load_rig

from ..calibration_result import RESULT_TOPIC, CalibrationResult, CalibrationResultError
from ..health import LoopHealth
from ..excitation import Excitation
from ..law_record import loop_record
from ..loop import ControlLoop
from ..estimators import EstimatorError, KALMAN_OPTIONS
from ..plugin import ControllerError, law_namespace, parameter_specs

STATUS_TOPIC = contract.CONTROL_STATUS
RESET_TOPIC = contract.CONTROL_RESET
REASON_CODES = {reason: code for code, reason in enumerate(contract.ENVELOPE_REASONS)}
#: ``trigger:=state``: control periods after a JointState before the watchdog's first tick.
WATCH_PERIODS = 1.5

#: (name, default, description, read_only, range) of the node's own parameters.
PARAMETERS = (
    ("rate", 500.0, "control rate [Hz]", True, (0.1, 1e5)),
    ("controller", "zero", "control law: a built-in name, an ipb.controllers entry point or "
     "package.module:Class; set at run time to swap", False, None),
    ("rig", "thesis", "rig preset name or YAML file the law is designed for", True, None),
    ("voltage_limit", 0.0, "envelope voltage limit [V] (0 = the rig's)", True, (0.0, 1e3)),
    ("deviation_cutoff_deg", 30.0, "upright laws: 0 V beyond this angle from upright [deg] (>= 180: never)", True,
     (0.0, 3600.0)),
    ("stale_periods", 3.0, "input stale after this many control periods without a JointState", True, (0.0, 1e6)),
    ("velocity_cutoff_hz", 80.0, "cut-off of the velocity estimate when JointStates carry none [Hz]", True,
     (0.0, 1e5)),
    ("estimator", "kalman", "state estimator: kalman (steady-state Kalman filter on the upright model, "
     "docs/control.md) or filtered_difference; set at run time to switch", False, None),
    ("estimator_process_noise_v", 0.5, "kalman: input disturbance standard deviation [V]", False, None),
    ("estimator_pivot_noise", 0.1, "kalman: pivot acceleration disturbance standard deviation [rad/s^2]", False,
     None),
    ("estimator_cart_noise_m", 0.0, "kalman: cart encoder noise standard deviation [m] (0: one count / sqrt 12)",
     False, None),
    ("estimator_angle_noise_rad", 0.0, "kalman: pivot encoder noise standard deviation [rad] "
     "(0: one count / sqrt 12)", False, None),
    ("estimator_band_deg", 20.0, "kalman: runs within this angle from upright, the filtered difference "
     "beyond [deg]", False, None),
    ("wait_for_calibration", False, "command nothing until a calibration result arrives", True, None),
    ("trigger", "timer", "timer: law on the timer; state: law on each JointState arrival", True, None),
    ("internals_every", 5, "publish law demand, envelope reason and state estimate every Nth cycle "
     "(0: never; each cycle costs about as much CPU again as the loop itself)", True, (0, 1000000)),
    ("realtime_priority", 0, realtime.PARAMETER_DESCRIPTION, True, (0, realtime.MAX_PRIORITY)),
    ("armed", True, "false: the operator disarmed the loop, 0 V until set true again (the lab panel's "
     "arm/disarm)", False, None),
)


class ControllerNode(Node):
    def __init__(self):
        super().__init__("ipb_controller", namespace=contract.NAMESPACE,
                         automatically_declare_parameters_from_overrides=True)
        # The overrides (-p ...) came in declared but undescribed: keep the laws' ones and
        # re-declare everything with descriptors (declare_parameter applies the override again).
        overrides = {n: self.get_parameter(n).value for n in self.list_parameters([], 0).names
                     if n != "use_sim_time" and not self.describe_parameter(n).read_only}
        for name in overrides:
            self.undeclare_parameter(name)
        self.law_overrides = {n: v for n, v in overrides.items() if "." in n}
        p = {name: self._declare(name, default, descriptor(text, read_only, value_range))
             for name, default, text, read_only, value_range in PARAMETERS}
        if p["trigger"] not in ("timer", "state"):
            raise ValueError(f"trigger must be timer or state, got {p['trigger']!r}")
        self.on_arrival = p["trigger"] == "state"
        options = {"stale_periods": p["stale_periods"],
                   "deviation_cutoff": p["deviation_cutoff_deg"] * 3.141592653589793 / 180.0}
        rig = load_rig(p["rig"])
        if p["voltage_limit"] > 0:
            options["voltage_limit"] = min(p["voltage_limit"], rig.voltage_limit)
        self.loop = ControlLoop(rig, p["controller"], self.law_values(p["controller"]), p["rate"], options,
                                p["velocity_cutoff_hz"], Excitation.from_dict(self.excitation_params()),
                                p["estimator"], {k: p["estimator_" + k] for k in KALMAN_OPTIONS})
        self.loop.set_armed(p["armed"])
        self.law_declared, self._declaring, self._redeclare_timer = [], False, None
        self.declare_law()
        self.internals, self.cycle = int(p["internals_every"]), 0
        self.health = LoopHealth(1.0 / p["rate"])
        self.calibrated = not p["wait_for_calibration"]
        self.t_state = None
        # No QoS event handlers: each one is rebuilt into the wait set on every executor
        # iteration, which at 500-1000 Hz is most of this node's CPU time.
        quiet_pub = {"event_callbacks": PublisherEventCallbacks(use_default_callbacks=False)}
        quiet_sub = {"event_callbacks": SubscriptionEventCallbacks(use_default_callbacks=False)}
        self.pub = self.create_publisher(Float64, relative(contract.MOTOR_VOLTAGE), qos.COMMAND, **quiet_pub)
        self.status_pub = self.create_publisher(String, relative(STATUS_TOPIC), qos.LATCHED, **quiet_pub)
        self.safety_pub = self.create_publisher(DiagnosticStatus, relative(contract.CONTROL_SAFETY), qos.LATCHED,
                                                **quiet_pub)
        if self.internals:
            self.demand_pub = self.create_publisher(Float64, relative(contract.CONTROL_LAW_DEMAND), qos.SENSOR,
                                                    **quiet_pub)
            self.reason_pub = self.create_publisher(UInt8, relative(contract.CONTROL_ENVELOPE_REASON),
                                                    qos.SENSOR, **quiet_pub)
            self.estimate_pub = self.create_publisher(JointState, relative(contract.CONTROL_STATE_ESTIMATE),
                                                      qos.SENSOR, **quiet_pub)
        self.diagnostics = DiagnosticsPublisher(self)
        self.fast = FastLoop(self, "ipb-controller-loop", int(p["realtime_priority"]))
        self.decoder, self.encoder = JointStateDecoder(), JointStateEncoder()
        # Real-time: each JointState is taken and answered in the DDS thread that received it (one
        # wake-up per sample) and the watchdog is a kernel timer in its own thread.  At normal
        # priority on a loaded machine those threads get the CPU independently, so the watchdog
        # can tick while a state that arrived is not yet delivered; with that path the pendulum
        # fell in a 5-min HIL run (load 3-8: 0 V stale-input commands in bursts) and in a 5 s HIL
        # test.  There, states and watchdog share the loop thread (a ROS timer), so a starved
        # loop takes its queued state before its tick, as before 2026-12-16 evening.
        self.one_thread_per_sample = int(p["realtime_priority"]) > 0
        self.fast.subscribe(JointState, relative(contract.JOINT_STATES), self.on_state, qos.SENSOR,
                            drain=False, direct=self.one_thread_per_sample)
        locked = self.fast.locked  # executor-side callbacks share the loop's state
        self.create_subscription(Bool, relative(contract.LIMIT_LEFT),
                                 locked(lambda m: self.loop.on_limits(left=m.data)), qos.LATCHED, **quiet_sub)
        self.create_subscription(Bool, relative(contract.LIMIT_RIGHT),
                                 locked(lambda m: self.loop.on_limits(right=m.data)), qos.LATCHED, **quiet_sub)
        self.create_subscription(String, relative(RESULT_TOPIC), locked(self.on_calibration), qos.LATCHED,
                                 **quiet_sub)
        self.create_subscription(Empty, relative(RESET_TOPIC), locked(lambda _m: self.reset()), 10, **quiet_sub)
        self.create_service(Trigger, relative(RESET_TOPIC), locked(self.on_reset_service))
        self.add_on_set_parameters_callback(locked(self.on_parameters))
        self.last_status = None
        # trigger:=state: the timer is a watchdog each arrival re-arms (ipb_msgs.fast_loop.Watchdog:
        # real-time a kernel timer that re-arming does not wake; else a ROS timer of the loop whose
        # reset wakes it once), not a free-running timer that woke the loop a second time per period.
        # Its first tick comes WATCH_PERIODS after a state (a state a little late is no tick),
        # then one every period as before; each fire is one tick, also when sim time jumped.
        if self.on_arrival:
            self.watchdog = self.fast.watchdog(WATCH_PERIODS / p["rate"], 1.0 / p["rate"], self.on_timer,
                                               kernel=self.one_thread_per_sample)
        else:
            self.timer = self.fast.timer(1.0 / p["rate"], self.on_timer)
        # not under the loop's lock as a whole: only the report's snapshot is (on_diagnostics)
        self.create_timer(1.0, self.on_diagnostics)
        self.get_logger().info(f"controller {p['controller']} on rig {rig.name} at {p['rate']:g} Hz: "
                               f"{self.loop.controller.describe()}")
        self.fast.start()

    def _declare(self, name, default, desc):
        desc.dynamic_typing = isinstance(default, float)  # "-p rate:=1000" is an integer literal
        value = self.declare_parameter(name, default, desc).value
        return float(value) if isinstance(default, float) and isinstance(value, int) else value

    def law_values(self, controller):
        """The law's parameters given at start (``-p <law>.<key>:=...``)."""
        prefix = law_namespace(controller) + "."
        return {n[len(prefix):]: v for n, v in self.law_overrides.items() if n.startswith(prefix)}

    def declare_law(self):
        """Declare the active law's parameters (undeclaring the previous law's)."""
        if self._redeclare_timer is not None:
            self.destroy_timer(self._redeclare_timer)
            self._redeclare_timer = None
        self._declaring = True
        try:
            for name in self.law_declared:
                self.undeclare_parameter(name)
            prefix = law_namespace(self.loop.controller_name) + "."
            self.law_declared = []
            for key, _default, text, value_range in parameter_specs(self.loop.controller_name):
                value = self.loop.controller.params[key]
                value = list(value) if isinstance(value, tuple) else value
                self.declare_parameter(prefix + key, value, descriptor(
                    text, read_only=False, value_range=value_range, dynamic_typing=True))
                self.law_declared.append(prefix + key)
        finally:
            self._declaring = False

    def excitation_params(self, changed=()):
        """The ``excitation.*`` parameters given at start, with ``changed`` ones applied."""
        out = {n[len("excitation."):]: v for n, v in self.law_overrides.items() if n.startswith("excitation.")}
        out.update({p.name[len("excitation."):]: p.value for p in changed
                    if p.name.startswith("excitation.")})
        return out

    def now(self):
        """The law's time [s]: the newest state's stamp with ``trigger:=state``, else the node clock."""
        if self.on_arrival and self.t_state is not None:
            return self.t_state
        return self.get_clock().now().nanoseconds * 1e-9

    def on_state(self, data):
        try:
            t, pos, vel = self.decoder.decode(data)
        except CdrError as exc:
            self.get_logger().warning(str(exc), throttle_duration_sec=5.0)
            return
        self.loop.on_state(t, pos, vel)
        self.t_state = t
        if self.on_arrival:
            self.watchdog.feed()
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
        loop = self.loop
        self.pub.publish(encode_float64(float(loop.tick(self.now(), timer=timer))))
        self.health.cycle(time.monotonic(), loop.reason, loop.envelope.latched, loop.last_error)
        self.cycle += 1
        if self.internals and self.cycle % self.internals == 0:
            self.demand_pub.publish(encode_float64(float(loop.u_law)))
            self.reason_pub.publish(encode_uint8(REASON_CODES.get(loop.reason, 255)))
            if loop.state is not None and self.t_state is not None:
                self.estimate_pub.publish(self.encoder.encode(self.t_state, loop.state[:2], loop.state[2:]))
        # Saturation comes and goes every few cycles; the status reports safety states only.
        reason = "ok" if loop.reason == "saturated" else loop.reason
        key = (loop.controller_name, reason, loop.envelope.latched, loop.version)
        if key != self.last_status:
            self.last_status = key
            level = 0 if reason == "ok" else (1 if reason == "stale_state" else 2)
            self.safety_pub.publish(status(
                self.get_fully_qualified_name() + ": safety", level, reason,
                {"controller": key[0], "reason": reason, "latched": key[2] or "", "error": loop.last_error}))
            self.status_pub.publish(String(data=json.dumps(
                {"controller": key[0], "reason": reason, "latched": key[2], "error": loop.last_error,
                 "armed": loop.armed, "law": loop_record(loop, "state" if self.on_arrival else "timer")})))

    def on_diagnostics(self):
        # Building and publishing the DiagnosticArray takes a while in this (normal priority)
        # thread; holding the loop's lock meanwhile delayed the loop once a second.
        with self.fast.lock:
            level, message, values = self.health.report(self.loop.controller_name,
                                                        self.loop.controller.diagnostics())
        self.diagnostics.publish("control loop", level, message, values)

    def reset(self):
        self.loop.reset_safety()
        self.get_logger().info("safety trip reset")

    def on_reset_service(self, _request, response):
        was = self.loop.envelope.latched
        self.reset()
        response.success, response.message = True, f"cleared {was or 'nothing'}"
        return response

    def on_parameters(self, params):
        if self._declaring:  # declare_law() itself: the values are the running law's
            return SetParametersResult(successful=True)
        new = {p.name: p.value for p in params}
        try:
            if any(n.startswith("excitation.") for n in new):
                return SetParametersResult(successful=False, reason="excitation.* is read at start only")
            armed = new.pop("armed", None)
            if armed is not None and not new:  # arm/disarm alone: no law restarted
                self.loop.set_armed(armed)
                self.get_logger().info("armed" if armed else "disarmed: 0 V")
                return SetParametersResult(successful=True)
            if armed is not None:
                return SetParametersResult(successful=False, reason="set armed on its own, not with other parameters")
            if any(n == "estimator" or n.startswith("estimator_") for n in new):
                values = {n: new.get(n, self.get_parameter(n).value)
                          for n in ["estimator"] + ["estimator_" + k for k in KALMAN_OPTIONS]}
                self.loop.set_estimator(values["estimator"], {k: values["estimator_" + k] for k in KALMAN_OPTIONS})
                self.get_logger().info(f"estimator: {self.loop.estimator.describe()}")
                if set(new) <= set(values):
                    return SetParametersResult(successful=True)
            if "controller" in new:
                name = new["controller"]
                self.loop.swap(name, self.law_values(name), t=self.now())
                # Parameters cannot be (un)declared inside this callback: right after it.
                if self._redeclare_timer is not None:
                    self.destroy_timer(self._redeclare_timer)
                self._redeclare_timer = self.create_timer(0.0, self.fast.locked(self.declare_law))
            else:
                name = self.loop.controller_name
                prefix = law_namespace(name) + "."
                tuned = {n[len(prefix):]: v for n, v in new.items() if n.startswith(prefix)}
                if not tuned:
                    return SetParametersResult(successful=True)
                values = {n[len(prefix):]: self.get_parameter(n).value for n in self.law_declared}
                self.loop.swap(name, {**values, **tuned}, t=self.now())
            self.get_logger().info(f"controller {name} (re)started: {self.loop.controller.describe()}")
        except (ControllerError, EstimatorError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def on_stop(self):
        """A stop (or the launcher's death): no law any more, and 0 V while the context is up."""
        self.fast.stop()
        self.pub.publish(encode_float64(0.0))

    def close(self):
        """Stop the loop thread before the node's handles go (``ipb_msgs.node_main``)."""
        self.fast.stop()


def main():
    run(ControllerNode)
