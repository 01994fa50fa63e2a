"""RK4 stepping of a plant, the part every generated integrator module shares (:mod:`.integrator`).

:func:`ipb_sim.integrator.build` writes one module per combination of terms:
its own force sum and ``deriv`` (the state derivative as six scalars), then
the text of this file below the marker line, so numba can cache the whole
module on disk (closures cannot be cached).  This file is never run as the
integrator itself; importing it only checks that it is valid Python.

Functions (all of ``deriv(x, th, xd, thd, xm, xmd, u, p, core)`` of the module
they are written into; ``xm, xmd`` the motor side of a compliant drive, 0 in a
rigid one): ``step`` one RK4 step with end stops and the ``mode`` constraints;
``rhs``/``rk4`` the same on a state array; ``advance`` a stretch of samples
into an output array; ``run`` one trajectory; ``run_segments`` one trajectory
per shooting segment in a single call.
"""
import math

import numpy as np


def _jit(fn):  # replaced by numba.njit(cache=True) in the generated modules
    return fn


def deriv(x, th, xd, thd, xm, xmd, u, p, core):  # written by ipb_sim.integrator per plant
    raise NotImplementedError("rk4_template.deriv is a placeholder; use ipb_sim.integrator.build")


def _impact(th, thd, xd_before, m, l, J, mode):  # _jit(dynamics.end_stop_impact) there
    raise NotImplementedError("rk4_template._impact is a placeholder; use ipb_sim.integrator.build")


# ---- generated modules copy everything below this line ----
# The state travels as six scalars (the motor side is 0 in a rigid drive): numba then keeps
# it in registers, where small arrays cost a heap allocation per RK4 stage (3x slower).

@_jit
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
            nthd = _impact(nth, nthd, nxd, core[1], core[2], core[3], mode)
            nxd = 0.0
    if mode == 1:
        nx = x
        nxd = 0.0
    elif mode == 2:
        nth = th
        nthd = 0.0
    return nx, nth, nxd, nthd, nxm, nxmd

@_jit
def rhs(s, u, p, core):
    six = s.shape[0] > 4
    r = deriv(s[0], s[1], s[2], s[3], s[4] if six else 0.0, s[5] if six else 0.0, u, p, core)
    out = np.empty(s.shape[0])
    for i in range(s.shape[0]):
        out[i] = r[i]
    return out

@_jit
def rk4(s, u, h, p, core):
    six = s.shape[0] > 4
    r = step(s[0], s[1], s[2], s[3], s[4] if six else 0.0, s[5] if six else 0.0, u, h, p, core)
    out = np.empty(s.shape[0])
    for i in range(s.shape[0]):
        out[i] = r[i]
    return out

@_jit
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

@_jit
def run(s0, t, u, p, core, max_step):
    out = np.empty((t.shape[0], s0.shape[0]))
    out[0] = s0
    advance(out, 0, s0, t, u, 0, t.shape[0] - 1, p, core, max_step)
    return out

@_jit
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
