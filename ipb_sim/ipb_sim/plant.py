"""The nonlinear cart-pendulum plant: a pure model, no ROS.

State ``s = [x, theta, x_dot, theta_dot]``:

* ``x`` [m] cart position, 0 at the track centre, +x to the right seen from
  the camera; ``x_dot`` [m/s].
* ``theta`` [rad] pendulum angle, 0 hanging straight down, ``pi`` upright,
  counter-clockwise positive seen from the camera (bob at
  ``(x + l sin theta, -l cos theta)``); ``theta_dot`` [rad/s].

Input ``u``: armature voltage [V] for a ``dc_motor`` rig (positive drives
+x), the actuator's input unit for a ``force`` rig; saturated to the rig's
limit.  The equations are derived in ``docs/plant_model.md`` and implemented
in :mod:`ipb_sim.dynamics`; the forces come from a list of
:mod:`ipb_sim.terms` (nominal friction and actuator, then the rig's effects).
"""
import math

import numpy as np

from . import dynamics, integrator
from .rig import load_rig
from .terms import nominal_terms

STATE_NAMES = ("x", "theta", "x_dot", "theta_dot")


class PlantError(ValueError):
    """Bad input to the plant (wrong shapes, non-finite or unsorted times)."""


class Plant:
    """Cart-pendulum plant built from a rig.

    Parameters
    ----------
    rig : Rig or str
        A :class:`ipb_sim.rig.Rig`, a preset name or a rig YAML path.
    terms : list of Term, optional
        Replaces the rig's nominal terms and effects (advanced use: fitting).
    compiled : bool
        Use the numba-compiled integrator when available (default True).
    max_step : float
        Largest RK4 step [s]; samples further apart are sub-stepped.
    """

    def __init__(self, rig="thesis", terms=None, compiled=True, max_step=0.002):
        self.rig = load_rig(rig)
        self.terms = list(nominal_terms(self.rig) if terms is None else terms)
        self.max_step = float(max_step)
        self.compiled = compiled
        rig_ = self.rig
        if rig_.cart_fixed:
            mode = dynamics.CART_FIXED
        elif not rig_.has_pendulum:
            mode = dynamics.CART_ONLY
        else:
            mode = dynamics.CART_AND_PENDULUM
        self.mode = mode
        m = rig_.pendulum["mass"] if rig_.has_pendulum else 0.0
        l = rig_.pendulum["com_distance"] if rig_.has_pendulum else 0.0
        J = rig_.pendulum["inertia_com"] + m * l * l if rig_.has_pendulum else 1.0
        M = rig_.cart["mass"] + sum(t.added_cart_inertia() for t in self.terms)
        x_stop = rig_.track["length"] / 2 + rig_.track["end_stop_margin"]
        self.core = np.array([M, m, l, J, rig_.gravity, float(mode), x_stop])
        self.params = np.array([v for t in self.terms for v in t.param_values()], dtype=float)
        self._rhs, self._rk4, self._run = integrator.build(self.terms, compiled=compiled)
        self.u_limit = rig_.voltage_limit

    # --- physical quantities -------------------------------------------------
    @property
    def cart_mass_total(self):
        """Mass moving with the cart excluding the pendulum, reflected inertia included [kg]."""
        return self.core[0]

    @property
    def pivot_inertia(self):
        """Pendulum inertia about the pivot ``I_com + m l^2`` [kg m^2]."""
        return self.core[3]

    def saturate(self, u):
        """Input clipped to the rig's limit; NaN becomes 0."""
        u = np.nan_to_num(np.asarray(u, dtype=float), nan=0.0)
        return np.clip(u, -self.u_limit, self.u_limit)

    def derivatives(self, state, u, t=0.0):
        """``ds/dt`` at ``state`` under input ``u`` (saturated) [SI]."""
        s = self._state(state)
        return np.asarray(self._rhs(s, float(self.saturate(u)), self.params, self.core))

    def generalized_forces(self, state, u):
        """``(F [N], tau [N m])`` summed over the terms at ``state`` and ``u``."""
        s = self._state(state)
        u = float(self.saturate(u))
        F = tau = 0.0
        i = 0
        for term in self.terms:
            if term.has_force:
                f, t_ = term.force(s[0], s[1], s[2], s[3], u, self.params, i)
                F, tau = F + f, tau + t_
            i += len(term.param_names)
        return F, tau

    def energy(self, state):
        """Mechanical energy [J] (kinetic incl. reflected motor inertia + potential)."""
        s = np.atleast_2d(np.asarray(state, dtype=float))
        M, m, l, J, g = self.core[:5]
        e = [dynamics.energy(*row, M, m, l, J, g, self.mode) for row in s]
        return e[0] if np.ndim(state) == 1 else np.array(e)

    def small_angle_period(self):
        """Period [s] of small swings about hanging with the cart held."""
        m, l, J, g = self.core[1], self.core[2], self.core[3], self.core[4]
        return 2 * math.pi * math.sqrt(J / (m * g * l))

    # --- integration ----------------------------------------------------------
    def step(self, state, u, dt):
        """State after ``dt`` [s] with ``u`` held (sub-stepped to ``max_step``)."""
        t = np.array([0.0, float(dt)])
        uu = np.array([float(self.saturate(u)), 0.0])
        return self._run(self._state(state), t, uu, self.params, self.core, self.max_step)[1]

    def simulate(self, state0, t, u):
        """Trajectory ``(len(t), 4)`` with ``u[k]`` held on ``[t[k], t[k+1])``.

        The terms' ``transform_input`` (delays, dead zones) apply first, then
        saturation.  ``t`` [s] must be increasing; ``u`` a scalar or one value
        per time.
        """
        t = np.asarray(t, dtype=float)
        if t.ndim != 1 or t.size < 1 or not np.all(np.isfinite(t)):
            raise PlantError("t must be a non-empty 1-D array of finite times")
        if np.any(np.diff(t) <= 0):
            raise PlantError("t must be strictly increasing")
        u = np.broadcast_to(np.asarray(u, dtype=float), t.shape).copy()
        for term in self.terms:
            u = np.asarray(term.transform_input(t, u), dtype=float)
        u = self.saturate(u)
        return np.asarray(self._run(self._state(state0), t, u, self.params, self.core,
                                    self.max_step))

    def measure(self, t, states):
        """Measured ``[x, theta]`` (n, 2) after the terms' measurement effects (unquantised)."""
        q = np.asarray(states, dtype=float)[:, :2].copy()
        for term in self.terms:
            q = np.asarray(term.transform_measurement(np.asarray(t, dtype=float), q), dtype=float)
        return q

    def linearize(self, state=None, u=0.0, eps=1e-6):
        """Jacobians ``(A, B)`` of ``ds/dt`` at ``state`` (default upright, at rest).

        Central differences of :meth:`derivatives`; the analytic form at
        upright is in ``docs/plant_model.md`` and checked against this.
        """
        s0 = np.array([0.0, math.pi, 0.0, 0.0]) if state is None else self._state(state)
        A = np.empty((4, 4))
        for j in range(4):
            d = np.zeros(4)
            d[j] = eps
            A[:, j] = (self.derivatives(s0 + d, u) - self.derivatives(s0 - d, u)) / (2 * eps)
        B = ((self.derivatives(s0, u + eps) - self.derivatives(s0, u - eps)) / (2 * eps))
        return A, B.reshape(4, 1)

    @staticmethod
    def _state(state):
        s = np.asarray(state, dtype=float).reshape(-1)
        if s.shape != (4,) or not np.all(np.isfinite(s)):
            raise PlantError(f"state must be 4 finite numbers [x, theta, x_dot, theta_dot], got {state!r}")
        return s.copy()
