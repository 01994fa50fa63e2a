"""From the identifiable combinations to the motor's constants, with the measurements that split them.

The bench's encoders see ``b = Kt/(Ra r)``, ``c = (Kt Kb/Ra + Dm)/r^2`` and
``M_r = Jm/r^2``: three numbers for five constants (r is the rig's pulley).
``Jm = M_r r^2`` always follows.  The rest needs, as in the thesis (section
3.2):

* ``Ra`` from a multimeter across the motor leads: then ``Kt = b Ra r``;
* the no-load current ``I0`` [A] at a steady speed (an ammeter in series while
  the cart runs at ``V0``): then ``Kb = (V0 - u0 - I0 Ra) / w0`` with
  ``w0 = g (V0 - u0) / r`` the steady shaft speed, and ``Dm`` from the torque
  balance ``Kt I0 = (Dm + B1 r^2) w0``.

Without ``I0`` we take ``Kb = Kt`` (SI units, an ideal motor; the thesis's
table 3.4 has ``Kt1 = Kb``) and ``Dm = c r^2 - Kt Kb / Ra``.  Without ``Ra``
the rig file's ``Ra`` is kept.  Any split reproduces the same cart motion
(the plant depends on the combinations only); the split matters for
currents and for comparing with a datasheet.
"""
import math

from .errors import IdentifyError


def split(q, rig, resistance=None, no_load_current=None, no_load_voltage=None):
    """``(constants, notes)``: the actuator's keys and sentences on what was measured or assumed.

    Parameters
    ----------
    q : dict
        ``{b, c, M_r, u0, g}`` (:func:`.model_quantities.derived`).
    rig : Rig
        Pulley radius, cart viscous friction, and the fallback ``Ra``.
    resistance : float, optional
        Measured armature resistance [ohm].
    no_load_current, no_load_voltage : float, optional
        Current [A] at a steady run at ``no_load_voltage`` [V] (default: the supply).
    """
    act = rig.actuator
    r = act["pulley_radius"]
    notes = []
    if resistance is not None and not resistance > 0:
        raise IdentifyError(f"--resistance must be > 0 ohm, got {resistance!r}")
    ra = float(resistance) if resistance is not None else act["resistance"]
    notes.append(f"Ra = {ra:.4g} ohm " + ("measured (multimeter)" if resistance is not None else
                 "from the rig file: not separable from Kt by the encoders; measure it across the motor "
                 "leads (--resistance) to split Kt from Ra"))
    kt = q["b"] * ra * r
    jm = q["M_r"] * r * r
    if no_load_current is not None:
        v0 = float(no_load_voltage if no_load_voltage is not None else rig.voltage_limit)
        if not (no_load_current > 0 and v0 > q["u0"]):
            raise IdentifyError("--no-load-current must be > 0 A at a voltage above the dead band")
        w0 = q["g"] * (v0 - q["u0"]) / r
        kb = (v0 - q["u0"] - no_load_current * ra) / w0
        dm = kt * no_load_current / w0 - rig.cart["viscous_friction"] * r * r
        notes.append(f"Kb from the no-load current {no_load_current:g} A at {v0:g} V (w0 = {w0:.4g} rad/s)")
        if kb <= 0 or dm < 0:
            raise IdentifyError(f"the no-load current {no_load_current:g} A at {v0:g} V gives Kb = {kb:.3g}, "
                                f"Dm = {dm:.3g}: inconsistent with the fit (check Ra and the current)")
    else:
        kb = kt
        dm = q["c"] * r * r - kt * kb / ra
        notes.append("Kb = Kt assumed (SI units); give --no-load-current to measure Kb and split Dm")
        if dm < 0:
            notes.append(f"with Kb = Kt the damping leaves Dm = {dm:.3g} < 0: Kb is smaller than Kt "
                         f"(Ra too large?); Dm set to 0 and Kb = c r^2 Ra / Kt")
            dm = 0.0
            kb = q["c"] * r * r * ra / kt
    consts = {"torque_constant": kt, "back_emf_constant": kb, "resistance": ra, "inertia": jm,
              "damping": dm, "pulley_radius": r, "voltage_limit": act["voltage_limit"]}
    if not all(math.isfinite(v) for v in consts.values()):
        raise IdentifyError("the fitted combinations give non-finite motor constants")
    return consts, notes


def scale_without_pendulum(q, rig, resistance, no_load_current, no_load_voltage=None):
    """Factor that turns a cart-only fit (mass held at the rig's) into absolute units.

    With the pendulum removed the fit knows ``b/M`` and ``c/M`` only.  ``Ra``
    and the no-load current fix ``Kb`` (as in :func:`split`), ``Kt = Kb``
    then gives ``b`` in newtons: the factor is ``b_true / b_fit``.
    """
    if resistance is None or no_load_current is None:
        return None
    v0 = float(no_load_voltage if no_load_voltage is not None else rig.voltage_limit)
    r = rig.actuator["pulley_radius"]
    w0 = q["g"] * (v0 - q["u0"]) / r
    kb = (v0 - q["u0"] - no_load_current * resistance) / w0
    if kb <= 0:
        raise IdentifyError("the no-load current and Ra give Kb <= 0: check both")
    return (kb / (resistance * r)) / q["b"]
