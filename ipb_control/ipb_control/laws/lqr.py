"""LQR about upright on the rig's voltage-input model, and the thesis's force design.

Voltage design (the ``lqr`` law)
--------------------------------
The rig's nominal plant (:class:`ipb_sim.plant.Plant`, rig effects removed:
they are "reality" the design does not know) is linearised at upright at rest
with the armature voltage as input.  The DC motor term puts the back-EMF
damping ``Kt Kb / (R r^2)`` and the reflected inertia ``Jm / r^2`` into
``(A, B)``, so the gain accounts for the motor.  ``K = lqr(A, B, Q, R)``
(python-control) for the plant's state order ``[x, theta, x_dot, theta_dot]``
and ``u = -K (s - s_upright)`` with theta wrapped to the deviation from
upright.

Thesis force design (table 3.11)
--------------------------------
The thesis designed on a force-input model without the motor, state
``[theta, theta_dot, x, x_dot]`` with theta measured from upright.  Its
angle is counter-clockwise positive like ours (a positive force tips the
pendulum to positive theta in its eq. 3.50, as in ours), so its gains map to
our order as ``K_ours = [K3, K1, K4, K2]`` acting on
``[x, theta - pi, x_dot, theta_dot]``, output in newtons.  The thesis gives
no Q, R; :func:`thesis_force_gains` uses weights recovered by inverse LQR
(see :data:`THESIS_Q`).  To drive our motor the force is turned into a voltage
with the static motor map :func:`force_to_voltage` (which ignores the
reflected inertia: the reason that design asks for far more than 12 V).
"""
import math

import numpy as np

from ..plugin import Controller, ControllerError, upright_error_state

#: Table 3.11 of the thesis, state [theta, theta_dot, x, x_dot], u = -K s in N.
THESIS_TABLE_3_11 = (16.0464, 2.8593, -0.0100, -0.1346)

#: Weights on [theta, theta_dot, x, x_dot] (R = 1) that reproduce table 3.11.
#: Not in the thesis: recovered by solving lqr(A, B, Q, 1) = table 3.11 for a
#: diagonal Q on the force model of :func:`thesis_force_model`.  Q_x is exact:
#: x is a pure integrator state, so K_x = -sqrt(Q_x / R) and K3 = -0.0100
#: gives Q_x = 1e-4.
THESIS_Q = (0.0259387, 3.07719, 1.0e-4, 0.00100759)


#: LQR weights for shipped rig presets: rig name -> parameters.  The law uses them on a rig of
#: that name instead of :attr:`LQRController.defaults`; parameters the user gives win.
#: ``upgraded`` (37D at 6.25:1, 12 V): Bryson x_max = 0.2 m, theta_max = 0.05 rad, u_max = 12 V,
#: ``K = [-60, 338, -75, 52]``, the set of the motor search's grid
#: (:mod:`ipb_control.feasibility_search`) with the smallest gains among those meeting the 1, 3, 5
#: and 10 deg cases with the command on time and 2 samples late (10 deg: cart 0.193 / 0.199 m).
#: The search itself picks theta_max = 0.02 rad (``Q = diag(100, 2500, 0, 0)``, K about twice as
#: large, 0.192 / 0.198 m): that set kept oscillating through the serial link (``ipb bringup
#: hil``, 3.0-4.1 deg in the last second of 5 s runs from 5 deg) where the law's defaults
#: settled (0.45-0.52 deg) but need 0.203 m of cart from 10 deg.
PRESET_WEIGHTS = {"upgraded": {"Q": [25.0, 400.0, 0.0, 0.0], "R": 1.0 / 144.0}}


class LQRDesignError(ControllerError):
    """The LQR design failed (uncontrollable model, bad weights)."""


def _weights(Q, R, n=4):
    Q = np.asarray(Q, dtype=float)
    if Q.ndim == 1:
        Q = np.diag(Q)
    if Q.shape != (n, n) or not np.all(np.isfinite(Q)) or np.any(np.linalg.eigvalsh((Q + Q.T) / 2) < -1e-12):
        raise LQRDesignError(f"Q must be {n} non-negative weights or a PSD {n}x{n} matrix")
    R = np.atleast_2d(np.asarray(R, dtype=float))
    if R.shape != (1, 1) or not (R[0, 0] > 0):
        raise LQRDesignError("R must be one positive number")
    return Q, R


def lqr_gain(A, B, Q, R):
    """``K`` (1, n) of python-control's continuous ``lqr`` with validated weights."""
    import control

    Q, R = _weights(Q, R, A.shape[0])
    try:
        K, _, _ = control.lqr(A, B, Q, R)
    except Exception as exc:  # python-control raises several types for an unsolvable Riccati
        raise LQRDesignError(f"lqr failed: {exc}") from None
    return np.asarray(K, dtype=float).reshape(1, -1)


def design_model(rig):
    """``(A, B)`` of the rig's nominal plant at upright, voltage input, state [x, th, xd, thd]."""
    from ipb_sim.plant import Plant

    nominal = rig.with_overrides({"effects": []}) if rig.effects else rig
    A, B = Plant(nominal).linearize(np.array([0.0, math.pi, 0.0, 0.0]), 0.0)
    return A[:4, :4], B[:4]


def voltage_gains(rig, Q, R):
    """LQR gain (1, 4) on [x, theta - pi, x_dot, theta_dot] [V/m, V/rad, V s/m, V s/rad]."""
    A, B = design_model(rig)
    return lqr_gain(A, B, Q, R)


def thesis_force_model(M=0.7087, m=0.085, l=0.2585, J=0.005, b_cart=0.001, b_pend=0.0008, g=9.81):
    """Force-input model at upright, state [theta, theta_dot, x, x_dot] as in the thesis.

    Newton-Euler at upright (thesis eqs. 3.47-3.48 with friction opposing
    motion): ``(M+m) x'' - m l th'' = F - b_c x'``,
    ``J th'' - m l x'' - m g l th = -b_p th'``.  Defaults: table 3.9 / 4.1;
    ``J`` is the "system inertia" 0.005 kg m^2 of table 3.9 read as the
    inertia about the pivot (the reading under which table 3.11 is an LQR
    gain with a diagonal Q).
    """
    mass = np.array([[M + m, -m * l], [-m * l, J]])
    inv = np.linalg.inv(mass)
    stiff = np.array([[0.0, 0.0], [0.0, -m * g * l]])  # generalised force = -stiff @ [x, th]
    damp = np.diag([b_cart, b_pend])
    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1.0
    A[2:, :2] = -inv @ stiff
    A[2:, 2:] = -inv @ damp
    B = np.zeros((4, 1))
    B[2:, 0] = inv @ np.array([1.0, 0.0])
    order = [1, 3, 0, 2]  # [x, th, xd, thd] -> [th, thd, x, xd]
    return A[np.ix_(order, order)], B[order]


def thesis_force_gains(Q=THESIS_Q, R=1.0, **model):
    """Table-3.11-style gain (1, 4) on [theta, theta_dot, x, x_dot] [N/rad, N s/rad, N/m, N s/m]."""
    A, B = thesis_force_model(**model)
    return lqr_gain(A, B, Q, R)


def thesis_to_plant_order(K):
    """Gain on [theta, theta_dot, x, x_dot] -> gain on [x, theta, x_dot, theta_dot]."""
    K = np.asarray(K, dtype=float).reshape(-1)
    return np.array([K[2], K[0], K[3], K[1]])


def force_to_voltage(rig, force, x_dot):
    """Armature voltage [V] for belt force ``force`` [N] at cart speed ``x_dot`` [m/s].

    Inverse of :class:`ipb_sim.terms.DCMotor`'s force at steady current:
    ``V = R r / Kt (F + (Kt Kb / (R r^2) + Dm / r^2) x_dot)``.
    """
    act = rig.actuator
    if act is None or act["type"] != "dc_motor":
        raise ControllerError("force_to_voltage needs a dc_motor rig")
    kt, kb, res, dm, r = (act[k] for k in ("torque_constant", "back_emf_constant", "resistance",
                                           "damping", "pulley_radius"))
    return res * r / kt * (force + (kt * kb / (res * r * r) + dm / (r * r)) * x_dot)


class LQRController(Controller):
    """State feedback about upright.

    Parameters
    ----------
    design : str
        ``voltage`` (default): LQR on the rig's voltage-input model with
        ``Q`` (4 weights on [x, theta, x_dot, theta_dot]) and ``R``;
        ``thesis_force``: table 3.11's force design turned into volts.
    K : list
        Explicit gain on [x, theta - pi, x_dot, theta_dot] [V per SI unit];
        overrides the design when given.
    x_ref : float
        Cart set point [m].

    The default weights follow Bryson's rule: ``Q = diag(1/x_max^2,
    1/theta_max^2, 0, 0)`` with ``x_max = 0.1 m`` (the small-disturbance cart
    target) and ``theta_max = 0.05 rad``, ``R = 1/u_max^2`` with 12 V; on
    a rig named in :data:`PRESET_WEIGHTS` its tuned ``Q`` and ``R``.
    """

    name = "lqr"
    upright_only = True
    defaults = {"design": "voltage", "Q": [100.0, 400.0, 0.0, 0.0], "R": 1.0 / 144.0, "K": [], "x_ref": 0.0}
    descriptions = {"design": "voltage (LQR on the rig's voltage model) or thesis_force (table 3.11)",
                    "Q": "state weights on [x, theta, x_dot, theta_dot] (4 numbers)",
                    "R": "input weight [1/V^2]",
                    "K": "explicit gain on [x - x_ref, theta - pi, x_dot, theta_dot] [V/SI]; [] = design it",
                    "x_ref": "cart set point [m]"}
    ranges = {"R": (0.0, 1e6), "x_ref": (-1.0, 1.0)}

    def reset(self, rig, params):
        params = dict(params or {})
        preset = {k: v for k, v in PRESET_WEIGHTS.get(rig.name, {}).items() if k not in params}
        super().reset(rig, {**preset, **params})
        self.preset_weights = sorted(preset)
        p = self.params
        self.force_design = False
        if p["K"]:
            K = np.asarray(p["K"], dtype=float).reshape(-1)
            if K.shape != (4,) or not np.all(np.isfinite(K)):
                raise ControllerError("lqr: K must be 4 finite numbers")
        elif p["design"] == "voltage":
            K = voltage_gains(rig, p["Q"], p["R"]).reshape(-1)
        elif p["design"] == "thesis_force":
            K = thesis_to_plant_order(thesis_force_gains())
            self.force_design = True
        else:
            raise ControllerError(f"lqr: design must be voltage or thesis_force, got {p['design']!r}")
        self.K = K
        self.x_ref = float(p["x_ref"])

    def describe(self):
        """The gain (what ``ipb feasibility`` and the node's log report)."""
        design = "K given" if self.params["K"] else f"design {self.params['design']}"
        if self.preset_weights and not self.params["K"] and self.params["design"] == "voltage":
            design += f", {' and '.join(self.preset_weights)} tuned for rig {self.rig.name}"
        return (f"lqr ({design}): u = -K [x - x_ref, theta - pi, x_dot, theta_dot], "
                f"K = [{', '.join(f'{k:.4g}' for k in self.K)}]"
                + (" N per SI unit, then the motor map to volts" if self.force_design
                   else " V per SI unit"))

    def update(self, t, state):
        e = upright_error_state(state)
        e[0] -= self.x_ref
        u = -float(self.K @ e)
        if self.force_design:
            return force_to_voltage(self.rig, u, e[2])
        return u
