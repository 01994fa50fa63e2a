"""Open-loop replay: drive the plant with a recorded voltage, as the bench was driven.

The recorded voltage is held (zero-order hold) between its logged times; the
simulation starts from the first recorded state (position from the first
JointState, velocity from it when present, else from a short difference) and
is sampled at the recorded JointState stamps.
"""
import numpy as np

from .plant import Plant
from .sensors import Encoders
from ipb_msgs.errors import IpbError


class ReplayError(IpbError, ValueError):
    """The recording cannot be replayed (too short, no overlap of input and states)."""


def zoh(t_cmd, u_cmd, t):
    """Value of a command held from each ``t_cmd[k]`` on, sampled at ``t`` (0 before the first)."""
    idx = np.searchsorted(t_cmd, t, side="right") - 1
    out = np.where(idx >= 0, u_cmd[np.clip(idx, 0, None)], 0.0)
    return out


def initial_state(t, pos, vel, n_diff=5):
    """``[x, theta, x_dot, theta_dot]`` at ``t[0]`` from recorded samples."""
    v0 = vel[0] if np.all(np.isfinite(vel[0])) else None
    if v0 is None:
        k = min(n_diff, len(t) - 1)
        if k < 1:
            raise ReplayError("need at least two samples to estimate the initial velocity")
        v0 = (pos[k] - pos[0]) / (t[k] - t[0])
    return np.array([pos[0, 0], pos[0, 1], v0[0], v0[1]])


def replay(rig, t, pos, vel, t_cmd, u_cmd, quantize=True, compiled=True):
    """Simulated measurement at the recorded stamps: ``(t, pos, q_sim, states_sim)``.

    ``t`` and ``pos`` are the recording with duplicate stamps dropped.

    Parameters
    ----------
    rig : Rig or str
    t, pos, vel : arrays
        Recorded JointState stamps [s], positions (n, 2) [m, rad] and velocities.
    t_cmd, u_cmd : arrays
        Recorded command log times [s] and voltages [V].
    quantize : bool
        Report positions through the rig's encoders.
    compiled : bool
        Allow the numba integrator (see :class:`ipb_sim.plant.Plant`).
    """
    if len(t) < 2:
        raise ReplayError("the recording has fewer than two JointState samples")
    t = np.asarray(t, dtype=float)
    keep = np.concatenate([[True], np.diff(t) > 0])  # duplicate stamps: keep the first
    t, pos, vel = t[keep], np.asarray(pos)[keep], np.asarray(vel)[keep]
    plant = Plant(rig, compiled=compiled)
    u = zoh(np.asarray(t_cmd, dtype=float), np.asarray(u_cmd, dtype=float), t) \
        if len(t_cmd) else np.zeros_like(t)
    states = plant.simulate(initial_state(t, pos, vel), t, u)
    q = plant.measure(t, states)
    if quantize:
        q = Encoders(plant.rig).quantize(q)
    return t, pos, q, states
