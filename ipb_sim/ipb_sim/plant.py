"""The nonlinear cart-pendulum plant: a pure model, no ROS.

State ``s = [x, theta, x_dot, theta_dot]``:

* ``x`` [m] cart position, 0 at the track centre, +x to the right seen from
  the camera; ``x_dot`` [m/s].
* ``theta`` [rad] pendulum angle, 0 hanging straight down, ``pi`` upright,
  counter-clockwise positive seen from the camera (bob at
  ``(x + l sin theta, -l cos theta)``); ``theta_dot`` [rad/s].

Input ``u``: armature voltage [V] for a ``dc_motor`` rig (positive drives
+x), the actuator's input unit for a ``force`` rig; saturated to the rig's
limit.  The equations are derived in ``docs/plant-model.md`` and implemented
in :mod:`ipb_sim.dynamics`; the forces come from a list of
:mod:`ipb_sim.terms` (nominal friction and actuator, then the rig's effects).

A rig with the ``belt_compliance`` effect has two more states,
``[..., x_motor, x_motor_dot]`` (motor-side belt position [m] and speed
[m/s], see :mod:`ipb_sim.integrator`).  Its methods accept a 4-state (the
belt then starts relaxed: ``x_motor = x``, ``x_motor_dot = x_dot``) or the
6-state, and return states of the length they were given; ``linearize``
returns the full 6-state Jacobians.  Rigs without it behave exactly as the
4-state model.
"""
import math

import numpy as np

from . import dynamics, integrator
from ipb_msgs.rig import load_rig
from .terms import nominal_terms
from ipb_msgs.errors import IpbError

STATE_NAMES = ("x", "theta", "x_dot", "theta_dot")
#: Extra states of a compliant (belt) drive.
BELT_STATE_NAMES = ("x_motor", "x_motor_dot")


#: Longer simulations compile the numba integrator; shorter ones run in Python.
COMPILE_THRESHOLD = 20_000


class PlantError(IpbError, ValueError):
    """Bad input to the plant (wrong shapes, non-finite or unsorted times)."""


class Plant:
    """Cart-pendulum plant built from a rig.

    Parameters
    ----------
    rig : Rig or str
        A :class:`ipb_msgs.rig.Rig`, a preset name or a rig YAML path.
    terms : list of Term, optional
        Replaces the rig's nominal terms and effects (advanced use: fitting).
    compiled : bool
        Allow the numba-compiled integrator (default True).  It is compiled
        lazily (~5 s, once per set of term classes and process): only for a
        :meth:`simulate` longer than ``COMPILE_THRESHOLD`` samples or when
        :attr:`_run` is asked for; everything else runs the same equations in
        plain Python (0.1 ms a step), so nodes and short jobs start at once.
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
        self.compliant = any(getattr(t, "compliant_drive", False) for t in self.terms)
        motor_side = [self.compliant and integrator.acts_on_motor_side(type(t)) for t in self.terms]
        M = rig_.cart["mass"] + sum(t.added_cart_inertia()
                                    for t, ms in zip(self.terms, motor_side) if not ms)
        M_motor = sum(t.added_cart_inertia() for t, ms in zip(self.terms, motor_side) if ms)
        if self.compliant and M_motor <= 0:
            raise PlantError("belt_compliance needs an actuator with inertia > 0 on the motor side "
                             "(a dc_motor with inertia)")
        x_stop = rig_.track["length"] / 2 + rig_.track["end_stop_margin"]
        self.core = np.array([M, m, l, J, rig_.gravity, float(mode), x_stop, rig_.cart["mass"],
                              M_motor])
        self.params = np.array([v for t in self.terms for v in t.param_values()], dtype=float)
        self.n_states = 6 if self.compliant else 4
        self.state_names = STATE_NAMES + (BELT_STATE_NAMES if self.compliant else ())
        self._py = integrator.build(self.terms, compiled=False)
        self._fast = None
        self.u_limit = rig_.voltage_limit

    @property
    def _rhs(self):
        return (self._fast or self._py)[0]

    @property
    def _run(self):
        """The trajectory integrator: compiled (built on first use) unless ``compiled=False``."""
        if self.compiled and self._fast is None:
            self._fast = integrator.build(self.terms, compiled=True)
        return (self._fast or self._py)[2]

    @property
    def _run_segments(self):
        """:func:`ipb_sim.integrator.build`'s ``run_segments``, compiled like :attr:`_run`."""
        self._run  # noqa: B018 - the property builds it
        return (self._fast or self._py)[3]

    def compile(self):
        """Build the numba integrator now (else on first long use); returns self."""
        self._run  # noqa: B018 - the property builds it
        return self

    def _integrator_for(self, n_samples):
        if self._fast is None and (not self.compiled or n_samples <= COMPILE_THRESHOLD):
            return self._py[2]
        return self._run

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
        ds = np.asarray(self._rhs(s, float(self.saturate(u)), self.params, self.core))
        return ds[:np.size(state)]

    def generalized_forces(self, state, u):
        """``(F [N], tau [N m])`` summed over the terms at ``state`` and ``u``.

        With a compliant drive the actuator terms are evaluated at the
        motor-side speed and the belt force is not included.
        """
        s = self._state(state)
        u = float(self.saturate(u))
        F = tau = 0.0
        i = 0
        for term in self.terms:
            if term.has_force:
                args = (s[0], s[1], s[2], s[3], u, self.params, i)
                if self.compliant and integrator.acts_on_motor_side(type(term)):
                    args = (s[4], s[1], s[5], s[3], u, self.params, i)
                if getattr(term, "uses_core", False):
                    args = args + (self.core,)
                f, t_ = term.force(*args)
                F, tau = F + f, tau + t_
            i += len(term.param_names)
        return F, tau

    def energy(self, state):
        """Mechanical energy [J] (kinetic incl. reflected motor inertia + potential).

        Includes the terms' ``potential_energy(x, theta, core)`` (e.g. a
        tilted track) and, for a compliant drive, the motor side's kinetic
        energy and the belt's spring energy.
        """
        s = np.atleast_2d(np.asarray(state, dtype=float))
        M, m, l, J, g = self.core[:5]
        extra = [t for t in self.terms if hasattr(t, "potential_energy")]
        e = []
        for row in s:
            row = self._state(row)
            value = dynamics.energy(*row[:4], M, m, l, J, g, self.mode)
            value += sum(t.potential_energy(row[0], row[1], self.core) for t in extra)
            if self.compliant:
                k = self.params[self._belt_offset()]
                value += 0.5 * self.core[8] * row[5] ** 2 + 0.5 * k * (row[4] - row[0]) ** 2
            e.append(value)
        return e[0] if np.ndim(state) == 1 else np.array(e)

    def _belt_offset(self):
        i = 0
        for term in self.terms:
            if getattr(term, "compliant_drive", False):
                return i
            i += len(term.param_names)
        raise PlantError("this plant has no compliant drive")

    def small_angle_period(self):
        """Period [s] of small swings about hanging with the cart held."""
        m, l, J, g = self.core[1], self.core[2], self.core[3], self.core[4]
        return 2 * math.pi * math.sqrt(J / (m * g * l))

    # --- integration ----------------------------------------------------------
    def step(self, state, u, dt):
        """State after ``dt`` [s] with ``u`` held (sub-stepped to ``max_step``)."""
        t = np.array([0.0, float(dt)])
        uu = np.array([float(self.saturate(u)), 0.0])
        out = self._integrator_for(2)(self._state(state), t, uu, self.params, self.core,
                                      self.max_step)[1]
        return out[:np.size(state)]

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
        out = np.asarray(self._integrator_for(t.size)(self._state(state0), t, u, self.params,
                                                      self.core, self.max_step))
        return out[:, :np.size(state0)]

    def measure(self, t, states):
        """Measured ``[x, theta]`` (n, 2) after the terms' measurement effects (unquantised)."""
        q = np.asarray(states, dtype=float)[:, :2].copy()
        for term in self.terms:
            q = np.asarray(term.transform_measurement(np.asarray(t, dtype=float), q), dtype=float)
        return q

    def linearize(self, state=None, u=0.0, eps=1e-6):
        """Jacobians ``(A, B)`` of ``ds/dt`` at ``state`` (default upright, at rest).

        Central differences of :meth:`derivatives`; the analytic form at
        upright is in ``docs/plant-model.md`` and checked against this.
        """
        s0 = self._state([0.0, math.pi, 0.0, 0.0] if state is None else state)
        n = self.n_states
        A = np.empty((n, n))
        for j in range(n):
            d = np.zeros(n)
            d[j] = eps
            A[:, j] = (self.derivatives(s0 + d, u) - self.derivatives(s0 - d, u)) / (2 * eps)
        B = ((self.derivatives(s0, u + eps) - self.derivatives(s0, u - eps)) / (2 * eps))
        return A, B.reshape(n, 1)

    def _state(self, state):
        s = np.asarray(state, dtype=float).reshape(-1)
        if s.shape not in ((4,), (self.n_states,)) or not np.all(np.isfinite(s)):
            raise PlantError(f"state must be 4 finite numbers [x, theta, x_dot, theta_dot]"
                             f"{' (or 6 with x_motor, x_motor_dot)' if self.compliant else ''}, "
                             f"got {state!r}")
        if s.shape == (4,) and self.compliant:
            s = np.concatenate([s, [s[0], s[2]]])  # belt relaxed
        return s.copy()
