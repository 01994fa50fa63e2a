"""Energy-based swing-up (Astrom & Furuta, Automatica 36, 2000) with a switch to LQR.

The pendulum's energy with the cart held, ``E = J theta'^2 / 2 - m g l cos theta``
[J] (0 at the pivot height, ``m g l`` upright at rest), changes under a cart
acceleration ``a`` as ``dE/dt = -m l a theta' cos theta`` (from the plant's
equations, :mod:`ipb_sim.dynamics`).  The law

    a = sat(k (E - E_up) sign(theta' cos theta), accel_limit) - kx x - kv x'

therefore drives ``E`` to ``E_up = m g l`` monotonically, while the PD term
(outside the pump's saturation, so it can always brake the cart; the sum is
limited to ``3 accel_limit``) keeps the cart near the centre.  The
acceleration is turned into the actuator input by the rig's static model
(:func:`accel_to_input`).  Within ``catch_deg`` of upright the law hands
over to :class:`~ipb_control.laws.lqr.LQRController`; it returns to
pumping beyond ``release_deg``.
"""
import math

from ..plugin import Controller, ControllerError, deviation_from_upright
from .lqr import LQRController


def accel_to_input(rig, accel, x_dot):
    """Actuator input (V for a DC motor) that gives cart acceleration ``accel`` [m/s^2].

    Static inverse of the cart's equation with the pendulum's coupling
    neglected: ``F = (M + m) a + c x'`` with ``M`` the cart plus reflected
    motor inertia [kg] and ``c`` the back-EMF, motor and cart damping
    [N s/m]; then ``V = R r / Kt (F + ...)`` as in
    :func:`ipb_control.laws.lqr.force_to_voltage`.
    """
    act = rig.actuator
    m = rig.pendulum["mass"] if rig.has_pendulum else 0.0
    b = rig.cart["viscous_friction"]
    if act is None:
        raise ControllerError("swing-up needs an actuator")
    if act["type"] == "dc_motor":
        kt, kb, res, jm, dm, r = (act[k] for k in ("torque_constant", "back_emf_constant", "resistance",
                                                   "inertia", "damping", "pulley_radius"))
        mass = rig.cart["mass"] + m + jm / r ** 2
        force = mass * accel + (b + dm / r ** 2) * x_dot
        return res * r / kt * (force + kt * kb / (res * r * r) * x_dot)
    return ((rig.cart["mass"] + m) * accel + b * x_dot) / act["gain"]


class SwingUpController(Controller):
    """Swing the pendulum up from hanging and balance it (see module docstring).

    Parameters
    ----------
    energy_gain : float
        ``k`` [m/s^2 per J].
    accel_limit : float
        Largest commanded cart acceleration [m/s^2].
    kx, kv : float
        Cart centring [1/s^2, 1/s].
    catch_deg, release_deg : float
        Hand-over to / back from LQR [deg from upright].
    lqr_Q, lqr_R : list, float
        Weights of the balancing LQR (see :class:`LQRController`).
    """

    name = "swingup"
    upright_only = False
    defaults = {"energy_gain": 100.0, "accel_limit": 2.0, "kx": 2.0, "kv": 2.0, "catch_deg": 20.0,
                "release_deg": 40.0, "lqr_Q": LQRController.defaults["Q"],
                "lqr_R": LQRController.defaults["R"]}
    descriptions = {"energy_gain": "energy pump gain k [m/s^2 per J]",
                    "accel_limit": "largest commanded cart acceleration [m/s^2]",
                    "kx": "cart centring on position [1/s^2]", "kv": "cart centring on velocity [1/s]",
                    "catch_deg": "hand over to LQR within this angle of upright [deg]",
                    "release_deg": "back to pumping beyond this angle [deg]",
                    "lqr_Q": "balancing LQR state weights (4 numbers)", "lqr_R": "balancing LQR input weight"}
    ranges = {"accel_limit": (0.0, 100.0), "catch_deg": (0.0, 180.0), "release_deg": (0.0, 180.0)}

    def reset(self, rig, params):
        super().reset(rig, params)
        p = self.params
        if not rig.has_pendulum:
            raise ControllerError("swingup: the rig has no pendulum")
        for key in ("energy_gain", "accel_limit", "kx", "kv", "catch_deg", "release_deg"):
            if not (isinstance(p[key], (int, float)) and p[key] >= 0 and math.isfinite(p[key])):
                raise ControllerError(f"swingup: {key} must be a non-negative number, got {p[key]!r}")
        if not p["catch_deg"] < p["release_deg"]:
            raise ControllerError("swingup: catch_deg must be smaller than release_deg")
        pend = rig.pendulum
        self.m, self.l = pend["mass"], pend["com_distance"]
        self.J = pend["inertia_com"] + self.m * self.l ** 2
        self.g = rig.gravity
        self.lqr = LQRController()
        self.lqr.reset(rig, {"Q": p["lqr_Q"], "R": p["lqr_R"]})
        self.balancing = False

    def energy(self, state):
        """Pendulum energy with the cart held [J] (``m g l`` upright at rest)."""
        return 0.5 * self.J * state[3] ** 2 - self.m * self.g * self.l * math.cos(state[1])

    def start(self, t, state, u_previous):
        self.balancing = abs(deviation_from_upright(state[1])) < math.radians(self.params["catch_deg"])

    def update(self, t, state):
        p = self.params
        dev = abs(deviation_from_upright(state[1]))
        if self.balancing and dev > math.radians(p["release_deg"]):
            self.balancing = False
        elif not self.balancing and dev < math.radians(p["catch_deg"]):
            self.balancing = True
        if self.balancing:
            return self.lqr.update(t, state)
        x, th, xd, thd = (float(v) for v in state)
        error = self.energy(state) - self.m * self.g * self.l
        direction = thd * math.cos(th)
        # At rest hanging the pump has no direction: kick in +x to start the swing.
        sign = math.copysign(1.0, direction) if abs(direction) > 1e-3 else 1.0
        limit = p["accel_limit"]
        pump = max(-limit, min(limit, p["energy_gain"] * error * sign))
        accel = max(-3 * limit, min(3 * limit, pump - p["kx"] * x - p["kv"] * xd))
        return accel_to_input(self.rig, accel, xd)
