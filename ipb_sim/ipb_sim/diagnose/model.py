"""The model being fitted: a rig's plant with named, free parameters.

A :class:`FitModel` holds the plant's terms (nominal ones, the rig's own
effects, candidate effects) and exposes the parameters a fit may move as a
flat dictionary ``{"pendulum.viscous_friction": value, ...}``.  Each free
parameter maps to one place: an entry of the terms' parameter array, of the
``core`` array (moving mass, pivot inertia), the pendulum encoder offset, or
a parameter of an input/measurement-transform term.  Evaluating never
rebuilds the plant, so one numba compile serves a whole fit.
"""
import math
from dataclasses import dataclass

import numpy as np

from ..dynamics import CART_AND_PENDULUM, CART_FIXED, CART_ONLY
from ..plant import Plant
from ..terms import nominal_terms
from .errors import DiagnoseError


@dataclass
class FreeParam:
    """One fittable parameter.

    ``where`` is ``("param", index)``, ``("core", index)``, ``("offset", 0)``
    or ``("transform", term_index, key)``; ``scale`` sets the fit's unit step
    and the finite-difference step; ``lower``/``upper`` bound it.
    """

    name: str
    unit: str
    where: tuple
    nominal: float
    scale: float
    lower: float = -math.inf
    upper: float = math.inf


class FitModel:
    """Plant of ``rig`` plus ``extra_terms`` with a set of free parameters.

    Parameters
    ----------
    rig : Rig
        The rig whose nominal model (and listed effects) is the baseline.
    extra_terms : list of Term
        Candidate effects appended after the rig's terms.
    """

    def __init__(self, rig, extra_terms=()):
        self.rig = rig
        self.base_terms = nominal_terms(rig)
        self.terms = self.base_terms + list(extra_terms)
        self.plant = Plant(rig, terms=self.terms)
        self.mode = self.plant.mode
        self.offsets = []
        i = 0
        for term in self.terms:
            self.offsets.append(i)
            i += len(term.param_names)
        self.free = {}
        self._transform_terms = [k for k, term in enumerate(self.terms)
                                 if type(term).transform_input is not _base_transform_input()
                                 or type(term).transform_measurement is not _base_transform_meas()]

    # --- parameter bookkeeping ------------------------------------------------
    def term_index(self, name):
        """Index in :attr:`terms` of the last term called ``name``."""
        for k in range(len(self.terms) - 1, -1, -1):
            if self.terms[k].name == name:
                return k
        raise DiagnoseError(f"model has no term {name!r}")

    def add_term_param(self, term_name, key, scale, lower=-math.inf, upper=math.inf, label=None):
        """Free the parameter ``key`` of the term ``term_name``."""
        k = self.term_index(term_name)
        term = self.terms[k]
        j = term.param_names.index(key)
        # Always set the parameter array (force terms, the compliant drive read it); a
        # transform term is also rebuilt with the new value.
        where = ("both", k, key, self.offsets[k] + j) if k in self._transform_terms \
            else ("param", self.offsets[k] + j)
        name = label or f"{term_name}.{key}"
        self.free[name] = FreeParam(name, term.units.get(key, ""), where, term.params[key], scale,
                                    lower, upper)

    def add_nominal_params(self):
        """Free the parameters a nominal refit moves for this rig (see module docstring)."""
        rig, core = self.rig, self.plant.core
        if self.mode != CART_FIXED:
            act = rig.actuator
            if act is not None and act["type"] == "dc_motor":
                self.add_term_param("dc_motor", "torque_constant", 0.1 * act["torque_constant"], 1e-9,
                                    label="actuator.torque_constant")
                self.add_term_param("dc_motor", "back_emf_constant", 0.1 * act["back_emf_constant"], 0.0,
                                    label="actuator.back_emf_constant")
            else:
                if act is not None:
                    self.add_term_param("force_actuator", "gain", 0.1 * act["gain"], 1e-9,
                                        label="actuator.gain")
                b = rig.cart["viscous_friction"]
                self.add_term_param("cart_viscous_friction", "coefficient",
                                    max(0.1 * b, 0.01 * core[0]), 0.0, label="cart.viscous_friction")
            # With a compliant drive core[0] is the bare cart; the uncertain reflected motor
            # inertia is the motor-side mass core[8].
            k = 8 if self.plant.compliant else 0
            # h10open: a cart alone (no pendulum) measures only force / mass ratios: scaling the
            # drive gain, the frictions, the mass and any added force together leaves its motion
            # unchanged (their Jacobian columns are parallel), so its mass is held at the rig's value.
            if self.mode != CART_ONLY:
                self.free["cart.moving_mass"] = FreeParam("cart.moving_mass", "kg", ("core", k), core[k],
                                                          0.1 * core[k], 1e-6 * core[k])
        if self.mode != CART_ONLY:
            m, l, J, g = core[1], core[2], core[3], core[4]
            bp = rig.pendulum["viscous_friction"]
            # Viscous scale: the coefficient that halves the swing in ~10 periods.
            b_ref = 2 * J * math.log(2) / (10 * 2 * math.pi * math.sqrt(J / (m * g * l)))
            self.add_term_param("pendulum_viscous_friction", "coefficient", max(0.2 * bp, 0.2 * b_ref), 0.0,
                                label="pendulum.viscous_friction")
            self.free["pendulum.pivot_inertia"] = FreeParam("pendulum.pivot_inertia", "kg m^2", ("core", 3),
                                                            J, 0.01 * J, 1e-6 * J)
            self.free["pendulum.encoder_offset"] = FreeParam("pendulum.encoder_offset", "rad", ("offset", 0),
                                                             0.0, 1e-3)

    def nominal_values(self):
        """``{name: value}`` of the free parameters at the rig's values."""
        return {k: p.nominal for k, p in self.free.items()}

    def set_nominal(self, values):
        """Make ``values`` the new nominal point (e.g. after a refit)."""
        for key, value in values.items():
            if key in self.free:
                self.free[key].nominal = float(value)

    def measurement_only(self, name):
        """True when free parameter ``name`` changes only the measurement, never the motion.

        The encoder offset, and the parameters of a term that reshapes the measurement alone
        (no force, no input transform, no compliant drive: an encoder slip).  A simulation
        at such a parameter's perturbed value repeats the unperturbed one exactly.
        """
        where = self.free[name].where
        if where[0] == "offset":
            return True
        if where[0] != "both":
            return False
        cls = type(self.terms[where[1]])
        return (not cls.has_force and not getattr(cls, "compliant_drive", False)
                and cls.transform_input is _base_transform_input())

    # --- evaluation -------------------------------------------------------------
    def arrays(self, values):
        """``(params, core, offset, terms)`` for parameter ``values`` (dict).

        ``terms`` are the transform terms rebuilt with their current parameters.
        """
        params = self.plant.params.copy()
        core = self.plant.core.copy()
        offset = 0.0
        tparams = {}
        for key, value in values.items():
            spec = self.free[key]
            kind = spec.where[0]
            if kind == "param":
                params[spec.where[1]] = value
            elif kind == "core":
                core[spec.where[1]] = value
            elif kind == "offset":
                offset = value
            else:
                tparams.setdefault(spec.where[1], {})[spec.where[2]] = value
                if kind == "both":
                    params[spec.where[3]] = value
        transforms = []
        for k in self._transform_terms:
            term = self.terms[k]
            if k in tparams:
                term = type(term)(**{**term.params, **tparams[k]})
            transforms.append(term)
        return params, core, offset, transforms

    def input_for(self, t, u, transforms):
        """Input as the plant receives it: transform terms, then saturation."""
        for term in transforms:
            u = np.asarray(term.transform_input(t, u), dtype=float)
        return self.plant.saturate(u)

    def measure(self, t, states, offset, transforms):
        """Measured ``[x, theta]`` of simulated ``states``."""
        q = np.asarray(states[:, :2], dtype=float).copy()
        for term in transforms:
            q = np.asarray(term.transform_measurement(t, q), dtype=float)
        q[:, 1] += offset
        return q

    def signals(self):
        """Indices of the measured signals that carry information (0 = x, 1 = theta)."""
        if self.mode == CART_FIXED:
            return (1,)
        if self.mode == CART_ONLY:
            return (0,)
        return (0, 1)

    def state_dims(self):
        """State components that are free per shooting segment."""
        if self.mode == CART_FIXED:
            return (1, 3)
        belt = (4, 5) if self.plant.compliant else ()
        if self.mode == CART_ONLY:
            return (0, 2) + belt
        return (0, 1, 2, 3) + belt

    def rig_with(self, values, effects=()):
        """A rig (for YAML) carrying fitted ``values`` and ``effects`` (list of dicts)."""
        rig = self.rig
        over = {}
        core = self.plant.core
        added = sum(t.added_cart_inertia() for t in self.base_terms)
        values = dict(values)
        for spec in effects:
            for k, v in spec.items():
                values.pop(f"{spec['name']}.{k}", None)
        for key, value in values.items():
            if key == "actuator.torque_constant":
                over["actuator.torque_constant"] = value
            elif key == "actuator.back_emf_constant":
                over["actuator.back_emf_constant"] = max(value, 1e-9)
            elif key == "actuator.gain":
                over["actuator.gain"] = value
            elif key == "cart.viscous_friction":
                over["cart.viscous_friction"] = max(value, 0.0)
            elif key == "pendulum.viscous_friction":
                over["pendulum.viscous_friction"] = max(value, 0.0)
            elif key == "pendulum.pivot_inertia":
                m, l = core[1], core[2]
                over["pendulum.inertia_com"] = max(value - m * l * l, 0.0)
            elif key == "cart.moving_mass":
                extra = value - core[self.free[key].where[1]]
                act = rig.actuator
                if act is not None and act["type"] == "dc_motor":
                    r = act["pulley_radius"]
                    jm = act["inertia"] + extra * r * r
                    if jm >= 0:
                        over["actuator.inertia"] = jm
                    else:
                        over["actuator.inertia"] = 0.0
                        over["cart.mass"] = max(rig.cart["mass"] + jm / (r * r), 1e-6)
                else:
                    over["cart.mass"] = max(value - added, 1e-6)
        over["effects"] = list(rig.effects) + [dict(e) for e in effects]
        return rig.with_overrides(over)


def _base_transform_input():
    from ..terms import Term
    return Term.transform_input


def _base_transform_meas():
    from ..terms import Term
    return Term.transform_measurement


MODES = {CART_AND_PENDULUM: "cart and pendulum", CART_FIXED: "pendulum only (cart fixed)",
         CART_ONLY: "cart only"}
