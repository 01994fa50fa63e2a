"""The safety envelope: what stands between any control law and the motor.

Every cycle the law's voltage passes :meth:`SafetyEnvelope.apply`, which in
this order

1. holds 0 V while a **latched trip** is active: a limit switch was pressed
   or the cart was about to leave the soft track limits (the trip lasts until
   :meth:`SafetyEnvelope.reset`, the node's reset service/topic);
2. gives 0 V when the **state is stale** (no JointState for
   ``stale_periods`` control periods, 3 by default);
3. gives 0 V when the law is an upright-only law (``upright_only``) and the
   pendulum is further than ``deviation_cutoff`` from upright (thesis
   app. F.1 brakes beyond 30 deg);
4. replaces a NaN/inf output by 0 V;
5. saturates to the voltage limit.

0 V is the driver's brake: with the terminals shorted the back-EMF current
brakes the cart (thesis app. F.1 uses ``setM2Brake`` the same way).

The soft limits come from calibration (``ipb_control.calibration``).  The
braking margin is the distance the cart coasts under dynamic braking from
its current speed, ``|v| * brake_time``, times ``brake_factor``; the trip
fires as soon as the cart *could not stop* inside the limits.
"""
import math

from .plugin import deviation_from_upright
from ipb_msgs.errors import IpbError

OK = "ok"
SATURATED = "saturated"
NONFINITE = "nonfinite_output"
STALE = "stale_state"
DEVIATION = "deviation_cutoff"
LIMIT_LEFT = "limit_left"
LIMIT_RIGHT = "limit_right"
SOFT_LIMIT = "soft_limit"
#: Reasons that hold 0 V until reset.
LATCHING = (LIMIT_LEFT, LIMIT_RIGHT, SOFT_LIMIT)


class EnvelopeError(IpbError, ValueError):
    """Bad safety-envelope configuration."""


def dynamic_braking_time(rig):
    """Time constant [s] of the cart coasting at 0 V (terminals shorted).

    For a DC motor rig the cart slows as ``v' = -v c / M`` with
    ``M = m_cart + m_pendulum + Jm / r^2`` [kg] and
    ``c = Kt Kb / (R r^2) + Dm / r^2 + b_cart`` [N s/m] (see
    :class:`ipb_sim.terms.DCMotor`), so it coasts ``v M / c`` [m].  Rigs
    without a back-EMF path return ``inf`` (no passive braking).
    """
    act = rig.actuator
    if act is None or act["type"] != "dc_motor":
        return math.inf
    r = act["pulley_radius"]
    mass = rig.cart["mass"] + (rig.pendulum["mass"] if rig.has_pendulum else 0.0) \
        + act["inertia"] / r ** 2
    damping = (act["torque_constant"] * act["back_emf_constant"] / (act["resistance"] * r ** 2)
               + act["damping"] / r ** 2 + rig.cart["viscous_friction"])
    return mass / damping


class SafetyEnvelope:
    """Per-cycle output guard, independent of the control law.

    Parameters
    ----------
    voltage_limit : float
        Saturation [V] (the rig's ``voltage_limit``, or lower).
    period : float
        Control period [s]; staleness is counted in periods.
    stale_periods : float
        State older than this many periods gives 0 V.
    deviation_cutoff : float
        Largest angle from upright [rad] at which an upright-only law may act.
    soft_limits : (float, float) or None
        Allowed cart range ``(x_min, x_max)`` [m]; None disables.
    brake_time : float
        Coasting time constant at 0 V [s] (:func:`dynamic_braking_time`).
    brake_factor : float
        Safety factor on the coasting distance.
    """

    def __init__(self, voltage_limit, period, stale_periods=3.0, deviation_cutoff=math.radians(30.0),
                 soft_limits=None, brake_time=0.1, brake_factor=1.5):
        for label, value in (("voltage_limit", voltage_limit), ("period", period),
                             ("stale_periods", stale_periods), ("deviation_cutoff", deviation_cutoff),
                             ("brake_factor", brake_factor)):
            if not (isinstance(value, (int, float)) and value > 0 and not math.isnan(value)):
                raise EnvelopeError(f"{label} must be a positive number, got {value!r}")
        if not (brake_time >= 0):
            raise EnvelopeError(f"brake_time must not be negative, got {brake_time!r}")
        self.voltage_limit = float(voltage_limit)
        self.period = float(period)
        self.stale_periods = float(stale_periods)
        self.deviation_cutoff = float(deviation_cutoff)
        self.brake_time = float(brake_time)
        self.brake_factor = float(brake_factor)
        self.set_soft_limits(soft_limits)
        self.latched = None

    def set_soft_limits(self, soft_limits):
        """Set (or with None clear) the allowed cart range ``(x_min, x_max)`` [m]."""
        if soft_limits is not None:
            lo, hi = (float(v) for v in soft_limits)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise EnvelopeError(f"soft limits must be finite with min < max, got {soft_limits!r}")
            soft_limits = (lo, hi)
        self.soft_limits = soft_limits

    def reset(self):
        """Clear a latched trip (the operator's explicit reset)."""
        self.latched = None

    def stopping_position(self, x, v):
        """Where the cart would come to rest [m] if braked now from ``x`` [m], ``v`` [m/s]."""
        if not math.isfinite(self.brake_time):
            return math.copysign(math.inf, v) if v else x
        return x + v * self.brake_time * self.brake_factor

    def check_trips(self, state, left=False, right=False):
        """Latch a trip for a pressed switch or a soft-limit breach; returns the latched reason."""
        if self.latched is None:
            if left:
                self.latched = LIMIT_LEFT
            elif right:
                self.latched = LIMIT_RIGHT
            elif self.soft_limits is not None and state is not None:
                x, v = float(state[0]), float(state[2])
                lo, hi = self.soft_limits
                stop = self.stopping_position(x, v if math.isfinite(v) else 0.0)
                if not (lo <= x <= hi) or not (lo <= stop <= hi):
                    self.latched = SOFT_LIMIT
        return self.latched

    def apply(self, u, state, state_age, upright_only=False, left=False, right=False):
        """Return ``(volts, reason)`` for the law's output ``u`` [V].

        ``state`` is the latest [x, theta, x_dot, theta_dot] (None if none
        yet), ``state_age`` [s] how long ago it arrived, ``left``/``right``
        the limit switches.  ``reason`` is one of the module's constants.
        """
        latched = self.check_trips(state, left, right)
        if latched is not None:
            return 0.0, latched
        if state is None or not (state_age <= self.stale_periods * self.period):
            return 0.0, STALE
        if upright_only and abs(deviation_from_upright(float(state[1]))) > self.deviation_cutoff:
            return 0.0, DEVIATION
        try:
            u = float(u)
        except (TypeError, ValueError):
            return 0.0, NONFINITE
        if not math.isfinite(u):
            return 0.0, NONFINITE
        if abs(u) > self.voltage_limit:
            return math.copysign(self.voltage_limit, u), SATURATED
        return u, OK
