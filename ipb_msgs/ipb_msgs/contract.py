"""The ipb interface contract: topic names, joint names and sign conventions.

This module is the single source of truth; the README's contract table is
generated from the same constants (see ``tests/test_contract.py``).

Conventions
-----------
* ``x`` [m]: cart position, 0 at the track centre, +x to the right as seen
  from the camera.
* ``theta`` [rad]: pendulum angle, 0 hanging straight down (where the pivot
  encoder zeroes at power-on), ``pi`` upright, counter-clockwise positive as
  seen from the camera.  The bob is at ``(x + l sin(theta), -l cos(theta))``.
* Voltage [V]: commanded armature voltage, positive drives the cart to +x.
"""
import math

NAMESPACE = "/ipb"

#: Encoder measurement, sensor_msgs/JointState, names JOINT_NAMES.
JOINT_STATES = "/ipb/joint_states"
#: Commanded armature voltage, std_msgs/Float64 [V], positive drives +x.
MOTOR_VOLTAGE = "/ipb/motor/voltage"
#: Limit switches, std_msgs/Bool, True while pressed.
LIMIT_LEFT = "/ipb/limit/left"
LIMIT_RIGHT = "/ipb/limit/right"
#: Simulator ground truth (unquantised), sensor_msgs/JointState.
SIM_TRUE_JOINT_STATES = "/ipb/sim/true_joint_states"
#: Camera estimate stamped with the capture time, sensor_msgs/JointState.
VISION_JOINT_STATES = "/ipb/vision/joint_states"

#: Camera frames (sensor_msgs/Image, stamped with capture time) and the tracker's outputs.
CAMERA_IMAGE = "/ipb/camera/image_raw"
VISION_LATENCY = "/ipb/vision/latency"
VISION_OVERLAY = "/ipb/vision/overlay"

#: std_srvs/Trigger of the DAQ bridge: release the firmware's limit-switch latch.
DAQ_CLEAR_LATCH = "/ipb/daq/clear_latch"

#: Controller internals (typed, plottable; published by ``ipb_control controller``).
#: Safety state on change, latched, diagnostic_msgs/DiagnosticStatus: ``message`` = envelope
#: reason, ``values`` controller / reason / latched / error.
CONTROL_SAFETY = "/ipb/control/safety"
#: Status on change, latched, std_msgs/String JSON: controller, reason, latched, error and the
#: law record a closed-loop replay needs (``law``, :mod:`ipb_control.law_record`).
CONTROL_STATUS = "/ipb/control/status"
#: The law's own output before the safety envelope, std_msgs/Float64 [V] (NaN: the law did not run).
CONTROL_LAW_DEMAND = "/ipb/control/law_demand"
#: The envelope's reason each cycle, std_msgs/UInt8, index into :data:`ENVELOPE_REASONS`.
CONTROL_ENVELOPE_REASON = "/ipb/control/envelope_reason"
#: The state the law used, sensor_msgs/JointState: position [x m (calibrated), theta rad],
#: velocity [x_dot m/s, theta_dot rad/s] (estimated when the input carries none).
CONTROL_STATE_ESTIMATE = "/ipb/control/state_estimate"
#: std_srvs/Trigger (and std_msgs/Empty topic) of the controller: clear a latched trip.
CONTROL_RESET = "/ipb/control/reset"
#: diagnostic_msgs/DiagnosticArray from every node (absolute: what rqt_robot_monitor and
#: Foxglove's diagnostics panel read); each status is named ``<node fully qualified name>: ...``.
DIAGNOSTICS = "/diagnostics"

#: Codes of :data:`CONTROL_ENVELOPE_REASON` (the index), the reasons of
#: :mod:`ipb_control.envelope` plus ``controller_error`` (the law raised) and ``disarmed`` (the
#: operator's ``armed:=false``, :data:`ipb_control.loop.DISARMED`); new reasons go at the end so
#: that recorded codes keep their meaning.
ENVELOPE_REASONS = ("ok", "saturated", "stale_state", "deviation_cutoff", "limit_left",
                    "limit_right", "soft_limit", "nonfinite_output", "controller_error", "disarmed")

CART = "cart"
PENDULUM = "pendulum"
#: Order of ``JointState.name``, ``position`` and ``velocity``.
JOINT_NAMES = (CART, PENDULUM)

#: (topic, message type, meaning) rows; the README table is checked against it.
TOPICS = (
    (JOINT_STATES, "sensor_msgs/msg/JointState",
     "encoder measurement: position [x m, theta rad], velocity same units (may be empty), stamp = sample time"),
    (MOTOR_VOLTAGE, "std_msgs/msg/Float64",
     "commanded armature voltage [V]; positive drives +x"),
    (LIMIT_LEFT, "std_msgs/msg/Bool", "left limit switch pressed"),
    (LIMIT_RIGHT, "std_msgs/msg/Bool", "right limit switch pressed"),
    (SIM_TRUE_JOINT_STATES, "sensor_msgs/msg/JointState",
     "simulator ground truth (unquantised), same layout as /ipb/joint_states"),
    (VISION_JOINT_STATES, "sensor_msgs/msg/JointState",
     "camera estimate, stamped with the frame's capture time"),
    (CAMERA_IMAGE, "sensor_msgs/msg/Image", "camera frame (left image), stamped with capture time"),
    (VISION_LATENCY, "std_msgs/msg/Float64", "tracker processing latency, capture stamp to publish [s]"),
    (CONTROL_SAFETY, "diagnostic_msgs/msg/DiagnosticStatus",
     "controller safety state on change (latched): message = envelope reason; values controller, reason, latched, error"),
    (CONTROL_STATUS, "std_msgs/msg/String",
     "controller status on change (latched), JSON: controller, reason, latched, error, law record for replay"),
    (CONTROL_LAW_DEMAND, "std_msgs/msg/Float64", "the law's output before the safety envelope [V] (NaN: law not run)"),
    (CONTROL_ENVELOPE_REASON, "std_msgs/msg/UInt8", "envelope reason each cycle, index into contract.ENVELOPE_REASONS"),
    (CONTROL_STATE_ESTIMATE, "sensor_msgs/msg/JointState",
     "state the law used: position [x m calibrated, theta rad], velocity [m/s, rad/s]"),
)



def relative(topic):
    """A contract name relative to the node's namespace: ``/ipb/joint_states`` -> ``joint_states``.

    Nodes are created in :data:`NAMESPACE` and use these relative names, so
    ``--ros-args -r __ns:=/bench2`` moves a whole bench (``/bench2/joint_states``,
    ...) while the default graph keeps the absolute names of :data:`TOPICS`.
    Names outside the namespace (``/diagnostics``, ``/clock``) stay absolute.
    """
    prefix = NAMESPACE + "/"
    return topic[len(prefix):] if topic.startswith(prefix) else topic


THETA_HANGING = 0.0
THETA_UPRIGHT = 3.141592653589793


def wrap_upright_error(theta):
    """Angle from upright in (-pi, pi] [rad], CCW positive; 0 when ``theta`` is upright."""
    return math.remainder(theta - THETA_UPRIGHT, 2.0 * math.pi)
