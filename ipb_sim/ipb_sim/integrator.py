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


def _rigid_deriv(total_force, jit):
    accel = jit(dynamics.accelerations)

    @jit
    def deriv(x, th, xd, thd, xm, xmd, u, p, core):
        f, tau = total_force(x, th, xd, thd, u, p, core)
        xdd, thdd = accel(th, thd, f, tau, core[0], core[1], core[2], core[3], core[4], int(core[5]))
        return xd, thd, xdd, thdd, 0.0, 0.0
    return deriv


def _compliant_deriv(cart_force, motor_force, belt_offset, jit):
    accel = jit(dynamics.accelerations)
    b = belt_offset

    @jit
    def deriv(x, th, xd, thd, xm, xmd, u, p, core):
        f, tau = cart_force(x, th, xd, thd, u, p, core)
        f_act, tau_act = motor_force(xm, th, xmd, thd, u, p, core)
        f_belt = p[b] * (xm - x) + p[b + 1] * (xmd - xd)
        xdd, thdd = accel(th, thd, f + f_belt, tau + tau_act, core[0], core[1], core[2],
                          core[3], core[4], int(core[5]))
        return xd, thd, xdd, thdd, xmd, (f_act - f_belt) / core[8]
    return deriv


def _make_functions(deriv, jit):
    # The state travels as six scalars (the motor side is 0 in a rigid drive): numba then keeps
    # it in registers, where small arrays cost a heap allocation per RK4 stage (3x slower).
    impact = jit(dynamics.end_stop_impact)

    @jit
    def step(x, th, xd, thd, xm, xmd, u, h, p, core):
        hh = 0.5 * h
        a1, b1, c1, d1, e1, f1 = deriv(x, th, xd, thd, xm, xmd, u, p, core)
        a2, b2, c2, d2, e2, f2 = deriv(x + hh * a1, th + hh * b1, xd + hh * c1, thd + hh * d1,
                                       xm + hh * e1, xmd + hh * f1, u, p, core)
        a3, b3, c3, d3, e3, f3 = deriv(x + hh * a2, th + hh * b2, xd + hh * c2, thd + hh * d2,
                                       xm + hh * e2, xmd + hh * f2, u, p, core)
        a4, b4, c4, d4, e4, f4 = deriv(x + h * a3, th + h * b3, xd + h * c3, thd + h * d3,
                                       xm + h * e3, xmd + h * f3, u, p, core)
        w = h / 6.0
        nx = x + w * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        nth = th + w * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
        nxd = xd + w * (c1 + 2.0 * c2 + 2.0 * c3 + c4)
        nthd = thd + w * (d1 + 2.0 * d2 + 2.0 * d3 + d4)
        nxm = xm + w * (e1 + 2.0 * e2 + 2.0 * e3 + e4)
        nxmd = xmd + w * (f1 + 2.0 * f2 + 2.0 * f3 + f4)
        mode = int(core[5])
        x_stop = core[6]
        if mode != 1 and abs(nx) > x_stop:
            nx = math.copysign(x_stop, nx)
            if nxd * nx > 0.0:  # moving into the stop: stopped dead
                nthd = impact(nth, nthd, nxd, core[1], core[2], core[3], mode)
                nxd = 0.0
        if mode == 1:
            nx = x
            nxd = 0.0
        elif mode == 2:
            nth = th
            nthd = 0.0
        return nx, nth, nxd, nthd, nxm, nxmd

    @jit
    def rhs(s, u, p, core):
        six = s.shape[0] > 4
        r = deriv(s[0], s[1], s[2], s[3], s[4] if six else 0.0, s[5] if six else 0.0, u, p, core)
        out = np.empty(s.shape[0])
        for i in range(s.shape[0]):
            out[i] = r[i]
        return out

    @jit
    def rk4(s, u, h, p, core):
        six = s.shape[0] > 4
        r = step(s[0], s[1], s[2], s[3], s[4] if six else 0.0, s[5] if six else 0.0, u, h, p, core)
        out = np.empty(s.shape[0])
        for i in range(s.shape[0]):
            out[i] = r[i]
        return out

    @jit
    def advance(out, row, s0, t, u, first, last, p, core, max_step):
        """Integrate from ``s0`` at ``t[first]`` to ``t[last]``, writing rows ``row + 1 ..``; the end state."""
        six = s0.shape[0] > 4
        x, th, xd, thd = s0[0], s0[1], s0[2], s0[3]
        xm = s0[4] if six else 0.0
        xmd = s0[5] if six else 0.0
        for k in range(first, last):
            dt = t[k + 1] - t[k]
            nsub = max(1, int(math.ceil(dt / max_step - 1e-9)))
            h = dt / nsub
            for _ in range(nsub):
                x, th, xd, thd, xm, xmd = step(x, th, xd, thd, xm, xmd, u[k], h, p, core)
            r = row + 1 + k - first
            if r < out.shape[0]:
                out[r, 0], out[r, 1], out[r, 2], out[r, 3] = x, th, xd, thd
                if six:
                    out[r, 4], out[r, 5] = xm, xmd
        end = np.empty(s0.shape[0])
        end[0], end[1], end[2], end[3] = x, th, xd, thd
        if six:
            end[4], end[5] = xm, xmd
        return end

    @jit
    def run(s0, t, u, p, core, max_step):
        out = np.empty((t.shape[0], s0.shape[0]))
        out[0] = s0
        advance(out, 0, s0, t, u, 0, t.shape[0] - 1, p, core, max_step)
        return out

    @jit
    def run_segments(states, t, u, bounds, p, core, max_step):
        # One call for every shooting segment (the diagnoser calls this ~10^4 times per
        # diagnosis; one call per segment cost a Python round trip each).
        n = t.shape[0]
        nseg = bounds.shape[0] - 1
        traj = np.empty((n, states.shape[1]))
        ends = np.empty((nseg, states.shape[1]))
        for j in range(nseg):
            a, b = bounds[j], bounds[j + 1]
            traj[a] = states[j]
            # rows a+1 .. b-1 belong to this segment; row b is the next segment's start
            seg = traj[:b]
            ends[j] = advance(seg, a, states[j], t, u, a, b, p, core, max_step)
        traj[n - 1] = ends[nseg - 1]
        return traj, ends

    return rhs, rk4, run, run_segments


def build(terms, compiled=True):
    """Return ``(rhs, rk4, run)`` for a list of terms.

    ``rhs(s, u, p, core)`` -> state derivative; ``rk4(s, u, h, p, core)`` one
    step of ``h`` [s] with end stops; ``run(s0, t, u, p, core, max_step)`` the
    trajectory at times ``t`` with ``u[k]`` held on ``[t[k], t[k+1])``;
    ``run_segments(states, t, u, bounds, p, core, max_step)`` restarts that
    integration at each ``t[bounds[j]]`` from ``states[j]`` and returns the
    stitched trajectory ``(n, n_states)`` (``bounds[-1] == n - 1``) and each
    segment's end state ``(n_seg, n_states)``, as multiple shooting needs.  The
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
            deriv = _rigid_deriv(_compose(kernels(lambda c: True), jit), jit)
        else:
            cart = _compose(kernels(lambda c: not acts_on_motor_side(c)), jit)
            motor = _compose(kernels(acts_on_motor_side), jit)
            deriv = _compliant_deriv(cart, motor, belt, jit)
        _CACHE[key] = _make_functions(deriv, jit)
    return _CACHE[key]
