"""The lab panel's ROS side: what a request does on the graph, through interfaces any client has.

* the law, its gains, the set point (``<law>.x_ref``) and arm/disarm (``armed``) are the
  controller node's declared parameters, set with rcl_interfaces ``SetParameters`` (what
  ``ros2 param set`` calls) through rclpy's ``AsyncParameterClient``; the node's own refusal
  (a range, a read-only parameter, the law's reason) comes back unchanged;
* the parameter table (names, values, descriptors: description with unit, ranges, read-only)
  comes from ``ListParameters``/``DescribeParameters``/``GetParameters``, cached; a changed value
  is taken from the node's ``/parameter_events`` message itself, and only a change of the set of
  parameters (a law swap) reads the table again (the page's polling costs the controller nothing);
* a tap on the rod is an std_msgs/Float64 on the plant's ``/ipb/sim/tap``, a voltage pulse an
  std_msgs/Float64MultiArray ``[volts, seconds]`` on its ``/ipb/sim/voltage_pulse``.

Requests arrive on the HTTP server's threads and wait for the service answer there.  The
clients live on a node of their own (``viewer_lab``) with its own executor thread: on the viewer
node, an answer waited in the executor's queue behind the 500 Hz joint states and scenes (a
click took 0.5 s median to reach the controller at load 22; see docs/viewer.md).
"""
import threading
import time

from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterEvent, ParameterType, ParameterValue
from rclpy.parameter import parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from std_msgs.msg import Float64, Float64MultiArray

from ipb_control.plugin import ControllerError, law_namespace, registered_names

from .lab_jobs import LabJobError
from .lab_kpi import StepWindow
from .lab_requests import LabRequestError

CONTROLLER = "/ipb/ipb_controller"
TAP_TOPIC = "/ipb/sim/tap"
PULSE_TOPIC = "/ipb/sim/voltage_pulse"
#: Longest wait for the controller's answer [s].
SERVICE_TIMEOUT = 5.0
_TYPE_NAMES = {ParameterType.PARAMETER_BOOL: "bool", ParameterType.PARAMETER_INTEGER: "integer",
               ParameterType.PARAMETER_DOUBLE: "double", ParameterType.PARAMETER_STRING: "string",
               ParameterType.PARAMETER_DOUBLE_ARRAY: "double_array",
               ParameterType.PARAMETER_INTEGER_ARRAY: "integer_array",
               ParameterType.PARAMETER_STRING_ARRAY: "string_array", ParameterType.PARAMETER_BOOL_ARRAY: "bool_array"}


def _describe(desc, value):
    out = {"name": desc.name, "value": value, "type": _TYPE_NAMES.get(desc.type, "unset"),
           "description": desc.description, "read_only": desc.read_only, "range": None}
    if desc.floating_point_range:
        r = desc.floating_point_range[0]
        out["range"] = [r.from_value, r.to_value]
    elif desc.integer_range:
        r = desc.integer_range[0]
        out["range"] = [r.from_value, r.to_value]
    return out


def to_parameter_value(value, current_type):
    """The ParameterValue of a validated panel value for a parameter now of ``current_type``.

    Raises :class:`LabRequestError` when the kind does not fit (a string for a number, ...).
    """
    v = ParameterValue()
    if current_type == "bool" or isinstance(value, bool):
        if not isinstance(value, bool) or current_type != "bool":
            raise LabRequestError(f"a {current_type} parameter cannot take {value!r}")
        v.type, v.bool_value = ParameterType.PARAMETER_BOOL, value
    elif current_type in ("double", "integer"):
        if not isinstance(value, (int, float)):
            raise LabRequestError(f"a number is needed here, got {value!r}"[:200])
        if current_type == "integer" and isinstance(value, int):
            v.type, v.integer_value = ParameterType.PARAMETER_INTEGER, value
        else:
            v.type, v.double_value = ParameterType.PARAMETER_DOUBLE, float(value)
    elif current_type == "string":
        if not isinstance(value, str):
            raise LabRequestError(f"a string is needed here, got {value!r}"[:200])
        v.type, v.string_value = ParameterType.PARAMETER_STRING, value
    elif current_type in ("double_array", "integer_array", "unset"):  # unset: an empty list (lqr.K)
        if not isinstance(value, list):
            raise LabRequestError(f"a list of numbers is needed here, got {value!r}"[:200])
        v.type, v.double_array_value = ParameterType.PARAMETER_DOUBLE_ARRAY, [float(x) for x in value]
    else:
        raise LabRequestError(f"the panel does not edit {current_type} parameters")
    return v


def _wait(future, timeout=SERVICE_TIMEOUT):
    done = threading.Event()
    future.add_done_callback(lambda _f: done.set())
    if not done.wait(timeout):
        future.cancel()
        raise LabJobError(f"the controller {CONTROLLER} did not answer within {timeout:g} s (is it running?)")
    return future.result()


class LabBackend:
    """The panel's actions on the graph (``node``: the viewer node; ``jobs``: its LabJobs)."""

    def __init__(self, viewer, jobs, resistance_ohm):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.jobs, self.resistance = jobs, float(resistance_ohm)
        self.node = node = rclpy.create_node("viewer_lab", context=viewer.context)
        self.client = AsyncParameterClient(node, CONTROLLER)
        self.tap_pub = node.create_publisher(Float64, TAP_TOPIC, 10)
        self.pulse_pub = node.create_publisher(Float64MultiArray, PULSE_TOPIC, 10)
        node.create_subscription(ParameterEvent, "/parameter_events", self._on_event, 50)
        node.create_timer(1.0, self.refresh)
        self.table, self.dirty, self.refreshing = {}, True, None
        self.lock = threading.Lock()
        self.step, self.kpis, self.t_state = None, None, None
        self.laws = sorted(registered_names())
        self.executor = SingleThreadedExecutor(context=viewer.context)
        self.executor.add_node(node)
        self._thread = threading.Thread(target=self._spin, name="viewer-lab-ros", daemon=True)
        self._thread.start()

    def _spin(self):
        from rclpy.executors import ExternalShutdownException

        try:
            self.executor.spin()
        except (ExternalShutdownException, RuntimeError):  # the context went down with the viewer
            pass

    def close(self):
        self.executor.shutdown(timeout_sec=2.0)
        self._thread.join(timeout=5.0)
        self.node.destroy_node()

    # --- the parameter table (executor thread) ----------------------------------
    def _on_event(self, msg):
        """A changed value updates the table from the event itself (no service call on the
        controller); parameters declared or undeclared (a law swap) re-read the table."""
        if msg.node != CONTROLLER:
            return
        with self.lock:
            known = all(p.name in self.table for p in msg.changed_parameters)
            if known and not (msg.new_parameters or msg.deleted_parameters):
                for p in msg.changed_parameters:
                    self.table[p.name] = dict(self.table[p.name], value=parameter_value_to_python(p.value),
                                              type=_TYPE_NAMES.get(p.value.type, "unset"))
                return
        self.dirty = True
        self.refresh()

    def refresh(self):
        """Fetch the controller's parameters again if they changed (non-blocking; the node's timer)."""
        now = time.monotonic()
        if not self.client.services_are_ready():
            with self.lock:
                self.table = {}  # the controller is gone: the panel shows it unreachable
            self.dirty, self.refreshing = True, None
            return
        if not self.dirty or (self.refreshing and now - self.refreshing < SERVICE_TIMEOUT):
            return
        self.refreshing, self.dirty = now, False  # the start time of the refresh in flight
        self.client.list_parameters(callback=self._listed)

    def _listed(self, future):
        names = sorted(future.result().result.names)
        self.client.describe_parameters(names, callback=lambda f: self._described(names, f))

    def _described(self, names, future):
        descs = future.result().descriptors
        self.client.get_parameters(names, callback=lambda f: self._got(descs, f))

    def _got(self, descs, future):
        values = [parameter_value_to_python(v) for v in future.result().values]
        with self.lock:
            self.table = {d.name: _describe(d, v) for d, v in zip(descs, values)}
        self.refreshing = None
        if self.dirty:
            self.refresh()

    # --- the graph's state for the page ----------------------------------------
    def law_parameters(self, table):
        law = table.get("controller", {}).get("value")
        try:
            prefix = law_namespace(law) + "." if law else None
        except ControllerError:
            prefix = None
        return [p for n, p in sorted(table.items()) if prefix and n.startswith(prefix)], prefix

    def state(self):
        with self.lock:
            table = dict(self.table)
        gains, prefix = self.law_parameters(table)
        return {"laws": self.laws, "reachable": bool(table), "law": table.get("controller", {}).get("value"),
                "armed": table.get("armed", {}).get("value"), "gains": gains,
                "setpoint": table.get(prefix + "x_ref") if prefix else None,
                "step": None if self.step is None else {"tap_rad_s": self.step.tap, "disturbance": self.step.disturbance,
                                                        "window_s": self.step.window_s,
                                                        "samples": len(self.step.states)},
                "kpis": self.kpis}

    # --- observations (executor thread) ------------------------------------------
    def on_state(self, t, x, theta):
        self.t_state = t
        step = self.step
        if step is None:
            return
        step.add_state(t, x, theta)
        if step.done(t):
            self.kpis = dict(step.kpis(self.resistance) or {"error": "too few samples in the window"},
                             tap_rad_s=step.tap, disturbance=step.disturbance)
            self.step = None

    def on_voltage(self, volts):
        if self.step is not None and self.t_state is not None:
            self.step.add_voltage(self.t_state, volts)

    # --- actions (HTTP threads) ------------------------------------------------------
    def set_parameter(self, name, value):
        """Set one controller parameter; returns the node's answer ``(successful, reason)``."""
        with self.lock:
            known = self.table.get(name)
        if known is None:
            raise LabRequestError(f"{CONTROLLER} has no parameter {name!r}")
        msg = ParameterMsg(name=name, value=to_parameter_value(value, known["type"]))
        result = _wait(self.client.set_parameters([msg])).results[0]
        return result.successful, result.reason

    def act(self, request):
        """Do a validated :class:`~.lab_requests.Request`; returns ``(ok, message)``."""
        a, args = request.action, request.args
        if a == "claim":
            return True, f"control held by {request.name}"
        if a == "law":
            return self._answer(*self.set_parameter("controller", args["law"]), f"law {args['law']}")
        if a == "param":
            return self._answer(*self.set_parameter(args["param"], args["value"]),
                                f"{args['param']} = {args['value']}")
        if a == "arm":
            return self._answer(*self.set_parameter("armed", args["armed"]),
                                "armed" if args["armed"] else "disarmed: 0 V")
        if a == "setpoint":
            _, prefix = self.law_parameters(dict(self.table))
            if not prefix or prefix + "x_ref" not in self.table:
                raise LabRequestError("the active law has no cart set point (x_ref)")
            return self._answer(*self.set_parameter(prefix + "x_ref", args["x"]), f"set point {args['x']:g} m")
        if a in ("tap", "pulse", "step"):
            pulse = "volts" in args
            what = (f"voltage pulse of {args['volts']:+g} V for {args['seconds']:g} s" if pulse
                    else f"tap of {args['rad_s']:+g} rad/s")
            if a == "step":
                if self.t_state is None:
                    raise LabJobError("no joint states yet: is the graph running?")
                self.kpis = None
                self.step = StepWindow(self.t_state, args["window_s"], 0.0 if pulse else args["rad_s"], what)
            if pulse:
                self.pulse_pub.publish(Float64MultiArray(data=[args["volts"], args["seconds"]]))
            else:
                self.tap_pub.publish(Float64(data=args["rad_s"]))
            return True, what + (f", KPIs after {args['window_s']:g} s" if a == "step" else "")
        if a == "record_start":
            return True, self.jobs.start_recording(args["recording"])
        if a == "record_stop":
            return True, self.jobs.stop_recording()
        if a == "diagnose":
            return True, self.jobs.diagnose(args["recording"], args["effects"])
        raise LabRequestError(f"unknown action {a!r}")

    @staticmethod
    def _answer(successful, reason, done):
        return (True, done) if successful else (False, f"refused by the controller: {reason}")
