"""The actuator's identifiable combinations, from a rig or from fitted values.

On the bench the motor enters the cart's equation only through

    b = Kt / (Ra r)                 force per volt [N/V]
    c = (Kt Kb / Ra + Dm) / r^2     velocity damping of the drive [N s/m]
    M_r = Jm / r^2                  reflected inertia [kg]

(:class:`ipb_sim.terms.DCMotor`), plus the dead band u0 [V]; from them the
step response's time constant (the 63 % time, thesis section 3.2)
``t_mech = (m_cart + m_pend + M_r) / (c + B1)`` and the steady speed per
volt ``g = b / (c + B1)`` [m/s/V].
"""
import math


def combinations(rig, deadband=None):
    """``{b, c, M_r, t_mech, g, u0}`` of a dc_motor ``rig`` (u0 from its voltage_deadzone effect)."""
    act = rig.actuator
    kt, kb, ra, jm, dm, r = (act[k] for k in ("torque_constant", "back_emf_constant", "resistance",
                                              "inertia", "damping", "pulley_radius"))
    b = kt / (ra * r)
    c = (kt * kb / ra + dm) / r ** 2
    m_r = jm / r ** 2
    if deadband is None:
        deadband = sum(e.get("threshold", 0.0) for e in rig.effects if e.get("name") == "voltage_deadzone")
    return derived(b, c, m_r, rig, deadband)


def moving_mass(rig, m_r):
    """Mass the drive accelerates: cart, pendulum, reflected inertia [kg]."""
    return rig.cart["mass"] + (rig.pendulum["mass"] if rig.has_pendulum else 0.0) + m_r


def derived(b, c, m_r, rig, deadband=0.0):
    """The combinations dict with ``t_mech`` and ``g`` computed."""
    total = c + rig.cart["viscous_friction"]
    return {"b": b, "c": c, "M_r": m_r, "u0": float(deadband),
            "t_mech": moving_mass(rig, m_r) / total, "g": b / total}


#: name -> (symbol, unit, words) for reports.
LABELS = {"b": ("Kt/(Ra r)", "N/V", "force per volt"),
          "c": ("(Kt Kb/Ra + Dm)/r^2", "N s/m", "velocity damping of the drive"),
          "M_r": ("Jm/r^2", "kg", "reflected motor inertia"),
          "u0": ("u0", "V", "dead band"),
          "t_mech": ("t_mech", "s", "63 % time of a speed step (cart + pendulum + motor)"),
          "g": ("b/(c+B1)", "m/s/V", "steady speed per volt above the dead band")}


def relative_error(value, truth):
    """``value / truth - 1`` (nan if truth is 0)."""
    return value / truth - 1.0 if truth else math.nan
