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
)

THETA_HANGING = 0.0
THETA_UPRIGHT = 3.141592653589793


def wrap_upright_error(theta):
    """Angle from upright in (-pi, pi] [rad], CCW positive; 0 when ``theta`` is upright."""
    return math.remainder(theta - THETA_UPRIGHT, 2.0 * math.pi)
