"""A closed-loop recording as a replay needs it, and where the replay is found.

:class:`LoopRecording` keeps what ``ipb simulate --closed-loop`` and the
diagnose report use to run a recording's own control law against a model:
the JointStates with their stamps (sample clock) *and* the recorder's
receive times, the commands with their receive times, the controller's
status messages (its law record, see :mod:`ipb_control.law_record`) and the
first ground-truth state of a simulated run.

The command answering sample ``k`` is taken as the first command the
recorder received after sample ``k`` (:meth:`LoopRecording.applied_command`):
a command is caused by a sample, so it reaches the recorder after it, while
the next sample and the command race (in a lock-step run the plant sends
sample ``k + 1`` the moment command ``k`` arrives; 16 % of a lock-step
run's commands reached the recorder after the next sample).  When there is
one command per sample, the ``k``-th command answers the ``k``-th sample
(``order="sequence"``) regardless of that race.  Receive times are
compared with receive times only: a lock-step run stamps its samples in sim
time while the recorder logs wall-clock time.

The replay itself lives in ``ipb_control`` (it needs the control laws), which
depends on ``ipb_sim``; to keep the dependency one way, the tools that replay
(``ipb simulate --closed-loop``, ``ipb diagnose``) take it as an argument:
``ipb_control``'s command modules (:mod:`ipb_control.cli_simulate`,
:mod:`ipb_control.cli_diagnose`) pass :func:`ipb_control.replay.closed_loop_replay`.
"""
from dataclasses import dataclass, field

import numpy as np

from ipb_msgs import contract
from ipb_msgs.errors import IpbError

STATUS_TOPIC = "/ipb/control/status"


class LoopRecordingError(IpbError, ValueError):
    """The bag cannot be used for a closed-loop replay."""


@dataclass
class LoopRecording:
    """Arrays of one closed-loop recording (SI units, contract order).

    Attributes
    ----------
    t : ndarray (n,)
        JointState stamps [s], increasing.
    q : ndarray (n, 2)
        Measured ``[x m, theta rad]``.
    v : ndarray (n, 2)
        Velocities in the JointStates (NaN when they carry none).
    t_log : ndarray (n,)
        Receive time of each JointState [s] (recorder clock).
    t_cmd_log, u_cmd : ndarray (m,)
        Receive times [s] and values [V] of the commands.
    statuses : list of (float, str)
        ``/ipb/control/status`` receive times and JSON texts.
    true_state0 : ndarray (4,) or None
        Ground truth ``[x, theta, x_dot, theta_dot]`` at ``t[0]`` (simulated runs).
    name : str
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    t_log: np.ndarray
    t_cmd_log: np.ndarray = field(default_factory=lambda: np.zeros(0))
    u_cmd: np.ndarray = field(default_factory=lambda: np.zeros(0))
    statuses: list = field(default_factory=list)
    true_state0: np.ndarray = None
    name: str = "recording"

    def __post_init__(self):
        self.t = np.asarray(self.t, dtype=float).reshape(-1)
        self.q = np.asarray(self.q, dtype=float).reshape(-1, 2)
        self.v = np.asarray(self.v, dtype=float).reshape(-1, 2)
        self.t_log = np.asarray(self.t_log, dtype=float).reshape(-1)
        self.t_cmd_log = np.asarray(self.t_cmd_log, dtype=float).reshape(-1)
        self.u_cmd = np.asarray(self.u_cmd, dtype=float).reshape(-1)
        n = self.t.size
        if n < 2:
            raise LoopRecordingError(f"{self.name}: fewer than two JointState samples")
        if not (self.q.shape[0] == self.v.shape[0] == self.t_log.size == n):
            raise LoopRecordingError(f"{self.name}: stamps, positions and velocities differ in length")
        if self.t_cmd_log.size != self.u_cmd.size:
            raise LoopRecordingError(f"{self.name}: command times and values differ in length")
        if np.any(np.diff(self.t) <= 0):
            raise LoopRecordingError(f"{self.name}: JointState stamps are not increasing")

    @property
    def dt(self):
        """Sample interval [s]: the span over the number of median intervals in it.

        Epoch stamps are quantised to 0.24 us, so single intervals (and their
        median) are off by up to 1e-4 of a 2 ms sample; the span is not.
        """
        span = float(self.t[-1] - self.t[0])
        return span / max(1, int(round(span / float(np.median(np.diff(self.t))))))

    @property
    def has_velocity(self):
        """True when the JointStates carried velocities."""
        return bool(np.all(np.isfinite(self.v[0])))

    def initial_state(self):
        """``(state, source)``: ground truth when recorded, else the first measured state."""
        if self.true_state0 is not None:
            return np.asarray(self.true_state0, dtype=float), "recorded ground truth"
        if self.has_velocity:
            v0 = self.v[0]
        else:
            k = min(5, self.t.size - 1)
            v0 = (self.q[k] - self.q[0]) / (self.t[k] - self.t[0])
        return np.array([self.q[0, 0], self.q[0, 1], v0[0], v0[1]]), "first measured sample"

    def applied_command(self, order="receive"):
        """Command [V] answering sample ``k`` (NaN if none).

        ``order="receive"``: the first command received after sample ``k``;
        ``"sequence"``: the ``k``-th command received (meaningful with one
        command per sample).  A controller that answers later shows as a lag
        of this sequence against its law (``ipb_control.replay.estimate_delay``).
        """
        out = np.full(self.t.size, np.nan)
        if not self.u_cmd.size:
            return out
        sort = np.argsort(self.t_cmd_log, kind="stable")
        tc, uc = self.t_cmd_log[sort], self.u_cmd[sort]
        if order == "sequence":
            n = min(uc.size, out.size)
            out[:n] = uc[:n]
            return out
        idx = np.searchsorted(tc, self.t_log, side="right")
        ok = idx < tc.size
        out[ok] = uc[idx[ok]]
        return out


def from_bag_data(data, name="recording"):
    """A :class:`LoopRecording` from :func:`ipb_msgs.bag.read_bag` output."""
    from ipb_msgs.bag import joint_state_arrays

    states = data.get(contract.JOINT_STATES) or []
    if not states:
        raise LoopRecordingError(f"{name}: no {contract.JOINT_STATES} messages")
    t, pos, vel = joint_state_arrays(states)
    t_log = np.array([m[0] for m in states], dtype=float)
    order = np.argsort(t, kind="stable")
    t, pos, vel, t_log = t[order], pos[order], vel[order], t_log[order]
    keep = np.concatenate([[True], np.diff(t) > 0])
    t, pos, vel, t_log = t[keep], pos[keep], vel[keep], t_log[keep]
    pos = pos.copy()
    pos[:, 1] = np.unwrap(pos[:, 1])
    volts = data.get(contract.MOTOR_VOLTAGE) or []
    statuses = [(m[0], m[1].data) for m in data.get(STATUS_TOPIC) or []]
    truth = data.get(contract.SIM_TRUE_JOINT_STATES) or []
    true0 = None
    if truth:
        tt, tp, tv = joint_state_arrays(truth)
        hit = np.flatnonzero(np.abs(tt - t[0]) < 1e-6)
        if hit.size and np.all(np.isfinite(tv[hit[0]])):
            true0 = np.concatenate([tp[hit[0]], tv[hit[0]]])
    return LoopRecording(t, pos, vel, t_log, [m[0] for m in volts], [m[1].data for m in volts],
                         statuses, true0, name)


#: Topics :func:`load_loop_recording` reads.
TOPICS = (contract.JOINT_STATES, contract.MOTOR_VOLTAGE, STATUS_TOPIC, contract.SIM_TRUE_JOINT_STATES)


def load_loop_recording(path):
    """Read a bag (MCAP) into a :class:`LoopRecording`; raises :class:`LoopRecordingError`."""
    from pathlib import Path

    from ipb_msgs.bag import BagError, read_bag

    if not Path(path).is_file():
        raise LoopRecordingError(f"{path}: no such file")
    try:
        data = read_bag(str(path), list(TOPICS))
    except BagError as exc:
        raise LoopRecordingError(str(exc).splitlines()[0]) from None
    return from_bag_data(data, Path(path).name)


def save_loop_recording(rec, path):
    """Write ``rec`` as a bag that :func:`load_loop_recording` reads back (receive times kept)."""
    from ipb_msgs.bag import BagWriter

    with BagWriter(str(path)) as out:
        for k in range(rec.t.size):
            vel = rec.v[k] if np.all(np.isfinite(rec.v[k])) else None
            out.write_joint_state(contract.JOINT_STATES, rec.t[k], rec.q[k], vel,
                                  log_time_ns=int(round(rec.t_log[k] * 1e9)))
            if k == 0 and rec.true_state0 is not None:
                out.write_joint_state(contract.SIM_TRUE_JOINT_STATES, rec.t[0], rec.true_state0[:2],
                                      rec.true_state0[2:], log_time_ns=int(round(rec.t_log[0] * 1e9)))
        for tc, uc in zip(rec.t_cmd_log, rec.u_cmd):
            out.write_float64(contract.MOTOR_VOLTAGE, tc, uc)
        for ts, text in rec.statuses:
            out.write(STATUS_TOPIC, "std_msgs/msg/String", {"data": text}, int(round(ts * 1e9)))


