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
clamped there; ``inf`` for no stop).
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


def _leaf(kernel, offset, jit):
    @jit
    def force(x, th, xd, thd, u, p):
        return kernel(x, th, xd, thd, u, p, offset)
    return force


def _pair(first, second, jit):
    @jit
    def force(x, th, xd, thd, u, p):
        f1, t1 = first(x, th, xd, thd, u, p)
        f2, t2 = second(x, th, xd, thd, u, p)
        return f1 + f2, t1 + t2
    return force


def _zero(jit):
    @jit
    def force(x, th, xd, thd, u, p):
        return 0.0, 0.0
    return force


def _compose(kernels_offsets, jit):
    force = None
    for kernel, offset in kernels_offsets:
        leaf = _leaf(kernel, offset, jit)
        force = leaf if force is None else _pair(force, leaf, jit)
    return force if force is not None else _zero(jit)


def _make_functions(total_force, jit):
    accel = jit(dynamics.accelerations)
    impact = jit(dynamics.end_stop_impact)

    @jit
    def rhs(s, u, p, core):
        f, tau = total_force(s[0], s[1], s[2], s[3], u, p)
        xdd, thdd = accel(s[1], s[3], f, tau, core[0], core[1], core[2], core[3], core[4],
                          int(core[5]))
        return np.array([s[2], s[3], xdd, thdd])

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
        out = np.empty((n, 4))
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
    trajectory at times ``t`` with ``u[k]`` held on ``[t[k], t[k+1])``.
    Compiled builds are cached by the terms' classes (compiling takes ~1 s).
    """
    jit = jit_decorator() if compiled else _identity
    offsets, i = [], 0
    for term in terms:
        if term.has_force:
            offsets.append((type(term), i))
        i += len(term.param_names)
    key = (jit is not _identity, tuple(offsets))
    if key not in _CACHE:
        kernels = [(jit(cls.force), off) for cls, off in offsets]
        _CACHE[key] = _make_functions(_compose(kernels, jit), jit)
    return _CACHE[key]
