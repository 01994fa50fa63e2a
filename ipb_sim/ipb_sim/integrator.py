"""Fixed-step RK4 integration of the plant, compiled with numba when available.

The integrator is written once, as closures built by :func:`build`, and the
same source runs either compiled (``jit=numba.njit``) or as plain Python
(``jit=identity``, the reference path used in tests and when numba is absent
or ``IPB_NO_NUMBA=1``).  The sum of the terms' forces is composed from the
terms' own ``force`` functions, so adding a term never edits this file.

``core`` (float array) carries the structural parameters that are refit
without recompiling: ``[M, m, l, J, g, mode, x_stop]`` with ``M`` the mass
moving with the cart excluding the pendulum [kg], ``J`` the pendulum inertia
about the pivot [kg m^2] and ``x_stop`` the end-stop position [m] (|x| is
clamped there; ``inf`` for no stop), then ``m_cart`` the mass that translates
with the cart (``cart.mass``, no reflected inertia; for gravity along a tilted
track) and ``M_motor`` the motor-side mass of a compliant drive [kg] (0 for
a rigid drive).

Terms with ``uses_core = True`` get ``core`` as an eighth argument of their
``force``.  A term with ``compliant_drive = True`` (the ``belt_compliance``
effect, parameters ``[stiffness, damping]``) switches to the 6-state model
``[x, theta, x_dot, theta_dot, x_motor, x_motor_dot]``: the belt is a
spring-damper between the motor-side mass ``M_motor`` (the actuator terms'
reflected inertia, position ``x_motor`` = pulley angle times radius) and the
cart, the actuator terms (``acts_on_motor_side``, default for ``dc_motor`` and
``force_actuator``) push the motor side at the motor-side speed, every other
force acts on the cart, and ``core[0]`` then excludes the motor inertia::

    M_motor x_motor'' = F_act(x_motor') - F_belt
    F_belt = k (x_motor - x) + c (x_motor' - x')   (added to the cart's F)

Rigs without such a term integrate the 4-state model exactly as before.
"""
import math
import os

import numpy as np

from . import dynamics

_CACHE = {}


def _identity(fn):
    return fn


def jit_decorator():
    """numba.njit, or identity when numba is missing or IPB_NO_NUMBA=1."""
    if os.environ.get("IPB_NO_NUMBA", "") == "1":
        return _identity
    try:
        import numba
    except ImportError:
        return _identity
    return numba.njit(cache=False)


#: Terms that drive the motor side of a compliant drive unless they set ``acts_on_motor_side``.
MOTOR_SIDE_TERMS = ("dc_motor", "force_actuator")


def acts_on_motor_side(term_cls):
    """True when the term's force drives the motor side (through the belt) rather than the cart."""
    return bool(getattr(term_cls, "acts_on_motor_side", term_cls.name in MOTOR_SIDE_TERMS))


def _leaf(kernel, offset, uses_core, jit):
    if uses_core:
        @jit
        def force(x, th, xd, thd, u, p, core):
            return kernel(x, th, xd, thd, u, p, offset, core)
    else:
        @jit
        def force(x, th, xd, thd, u, p, core):
            return kernel(x, th, xd, thd, u, p, offset)
    return force


def _pair(first, second, jit):
    @jit
    def force(x, th, xd, thd, u, p, core):
        f1, t1 = first(x, th, xd, thd, u, p, core)
        f2, t2 = second(x, th, xd, thd, u, p, core)
        return f1 + f2, t1 + t2
    return force


def _zero(jit):
    @jit
    def force(x, th, xd, thd, u, p, core):
        return 0.0, 0.0
    return force


def _compose(kernels, jit):
    force = None
    for kernel, offset, uses_core in kernels:
        leaf = _leaf(kernel, offset, uses_core, jit)
        force = leaf if force is None else _pair(force, leaf, jit)
    return force if force is not None else _zero(jit)


def _rigid_rhs(total_force, jit):
    accel = jit(dynamics.accelerations)

    @jit
    def rhs(s, u, p, core):
        f, tau = total_force(s[0], s[1], s[2], s[3], u, p, core)
        xdd, thdd = accel(s[1], s[3], f, tau, core[0], core[1], core[2], core[3], core[4],
                          int(core[5]))
        return np.array([s[2], s[3], xdd, thdd])
    return rhs


def _compliant_rhs(cart_force, motor_force, belt_offset, jit):
    accel = jit(dynamics.accelerations)
    b = belt_offset

    @jit
    def rhs(s, u, p, core):
        f, tau = cart_force(s[0], s[1], s[2], s[3], u, p, core)
        f_act, tau_act = motor_force(s[4], s[1], s[5], s[3], u, p, core)
        f_belt = p[b] * (s[4] - s[0]) + p[b + 1] * (s[5] - s[2])
        xdd, thdd = accel(s[1], s[3], f + f_belt, tau + tau_act, core[0], core[1], core[2],
                          core[3], core[4], int(core[5]))
        return np.array([s[2], s[3], xdd, thdd, s[5], (f_act - f_belt) / core[8]])
    return rhs


def _make_functions(rhs, jit):
    impact = jit(dynamics.end_stop_impact)

    @jit
    def rk4(s, u, h, p, core):
        k1 = rhs(s, u, p, core)
        k2 = rhs(s + 0.5 * h * k1, u, p, core)
        k3 = rhs(s + 0.5 * h * k2, u, p, core)
        k4 = rhs(s + h * k3, u, p, core)
        out = s + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        mode = int(core[5])
        x_stop = core[6]
        if mode != 1 and abs(out[0]) > x_stop:
            out[0] = math.copysign(x_stop, out[0])
            if out[2] * out[0] > 0.0:  # moving into the stop: stopped dead
                out[3] = impact(out[1], out[3], out[2], core[1], core[2], core[3], mode)
                out[2] = 0.0
        if mode == 1:
            out[0] = s[0]
            out[2] = 0.0
        elif mode == 2:
            out[1] = s[1]
            out[3] = 0.0
        return out

    @jit
    def run(s0, t, u, p, core, max_step):
        n = t.shape[0]
        out = np.empty((n, s0.shape[0]))
        s = s0.copy()
        out[0] = s
        for k in range(n - 1):
            dt = t[k + 1] - t[k]
            nsub = max(1, int(math.ceil(dt / max_step - 1e-9)))
            h = dt / nsub
            for _ in range(nsub):
                s = rk4(s, u[k], h, p, core)
            out[k + 1] = s
        return out

    return rhs, rk4, run


def build(terms, compiled=True):
    """Return ``(rhs, rk4, run)`` for a list of terms.

    ``rhs(s, u, p, core)`` -> state derivative; ``rk4(s, u, h, p, core)`` one
    step of ``h`` [s] with end stops; ``run(s0, t, u, p, core, max_step)`` the
    trajectory at times ``t`` with ``u[k]`` held on ``[t[k], t[k+1])``.  The
    state has 6 entries when a term has ``compliant_drive`` (module docstring),
    else 4.  Compiled builds are cached by the terms' classes (compiling takes
    ~1 s).
    """
    jit = jit_decorator() if compiled else _identity
    forces, belt, i = [], None, 0
    for term in terms:
        cls = type(term)
        if getattr(cls, "compliant_drive", False):
            if belt is not None:
                raise ValueError("only one compliant_drive term (belt_compliance) per plant")
            belt = i
        if term.has_force:
            forces.append((cls, i, bool(getattr(cls, "uses_core", False))))
        i += len(term.param_names)
    key = (jit is not _identity, tuple(forces), belt)
    if key not in _CACHE:
        def kernels(select):
            return [(jit(cls.force), off, uc) for cls, off, uc in forces if select(cls)]
        if belt is None:
            rhs = _rigid_rhs(_compose(kernels(lambda c: True), jit), jit)
        else:
            cart = _compose(kernels(lambda c: not acts_on_motor_side(c)), jit)
            motor = _compose(kernels(acts_on_motor_side), jit)
            rhs = _compliant_rhs(cart, motor, belt, jit)
        _CACHE[key] = _make_functions(rhs, jit)
    return _CACHE[key]
