"""Closed-loop replay: a recording's own control law run against a model.

Open loop, a balancing pendulum diverges within a second whatever the
physics (the plant is unstable), so "sim vs real" for a controlled run means:
start the model at the recording's initial state, close the loop with the law
that ran (:mod:`ipb_control.law_record`: name, parameters, design rig, rate,
envelope, calibration, set-point steps and dither), sense as the bench did
(the model rig's encoder quantisation, the plant's filtered-difference
velocity, or the controller's own velocity estimate when the recorded
JointStates carried none), apply each command after the recorded number of
samples, and compare what comes out with the recording.

The command delay is measured, not assumed: the law is first run on the
*recorded* measurements (open loop, :func:`law_on_recording`) and its output
compared with the recorded commands at 0 .. ``max_delay`` samples of lag, the
commands paired with samples by receive time
(:meth:`LoopRecording.applied_command`); the best lag is the delay.  The RMS difference (``law_match_rms``; with one
command per sample, the smaller of that and the difference with the commands
paired by sequence, which no arrival race disturbs) says whether
the law is the one that ran (near 0 V when it is; a wrong law or gain shows
as volts).

:func:`closed_loop_replay` is what ``ipb simulate --closed-loop`` and the
diagnose report call; :mod:`ipb_control.cli_simulate` and
:mod:`ipb_control.cli_diagnose` pass it to ``ipb_sim``'s tools (``ipb_sim``
never imports ``ipb_control``).
"""
import math
from dataclasses import dataclass, field

import numpy as np

from ipb_sim.bench import SimulatedBench

from .excitation import Excitation
from .law_record import LawRecordError, LawSpec, law_timeline


#: Stamps below this [s] are sim time (the plant's own clock from 0); above, wall-clock time.
SIM_TIME_LIMIT = 1e6


class NoLawError(LawRecordError):
    """The recording carries no law record and none was given."""


@dataclass
class ClosedLoopTraces:
    """One closed-loop replay, sampled at the recording's stamps (SI units).

    Attributes
    ----------
    t : ndarray (n,)
        Recorded stamps [s].
    q_rec, q_sim : ndarray (n, 2)
        Recorded and simulated measurement ``[x, theta]`` (simulated: through the encoders).
    state_sim : ndarray (n, 4)
        Simulated true state.
    u_rec, u_sim : ndarray (n,)
        Recorded command (:meth:`LoopRecording.applied_command`) and the simulated loop's [V].
    x_ref, dither : ndarray (n,)
        The exogenous input the simulated law got [m], [V].
    rms : dict
        RMS of ``q_sim - q_rec`` per signal (``x`` [m], ``theta`` [rad]).
    command_delay : int
        Samples between a state and the command answering it.
    law_match_rms : float
        RMS [V] of the law on the recorded measurements minus the recorded commands.
    trip : tuple or None
        ``(t, reason)`` of the simulated envelope's first latched trip.
    """

    t: np.ndarray
    q_rec: np.ndarray
    q_sim: np.ndarray
    state_sim: np.ndarray
    u_rec: np.ndarray
    u_sim: np.ndarray
    x_ref: np.ndarray
    dither: np.ndarray
    rms: dict
    command_delay: int
    law_match_rms: float
    trip: tuple = None
    law: str = ""
    law_source: str = "recorded"
    initial_state_source: str = ""
    notes: list = field(default_factory=list)

    def summary(self):
        """JSON-able summary (no arrays)."""
        return {"rms": dict(self.rms), "command_delay": self.command_delay,
                "law_match_rms": self.law_match_rms, "trip": list(self.trip) if self.trip else None,
                "law": self.law, "law_source": self.law_source,
                "initial_state": self.initial_state_source, "notes": list(self.notes)}


def resolve_laws(recording, law=None):
    """``[LawSpec, ...]`` to replay: ``law`` or the recording's records.

    ``law`` is a :class:`LawSpec`, a list of them, or ``{"controller": NAME,
    "params": {...}}`` (a law named on the command line, :func:`command_line_law`).
    """
    if isinstance(law, dict):
        return command_line_law(recording, law["controller"], law.get("params"))
    if law is not None:
        return list(law) if isinstance(law, (list, tuple)) else [law]
    laws = law_timeline(recording.statuses)
    if not laws:
        raise NoLawError(f"{recording.name} has no law record on /ipb/control/status (recorded by "
                         "another controller or an older controller node); give the law with "
                         "--controller NAME [--law-param KEY=VALUE ...]")
    return laws


class _Driver:
    """Feeds samples to a :class:`ControlLoop`, switching laws at their recorded ``since``."""

    def __init__(self, laws, rig, rate, has_velocity):
        self.laws, self.next = laws, 1
        self.loop = laws[0].make_loop(rig, rate)
        self.has_velocity = has_velocity

    def __call__(self, t, position, velocity, left=False, right=False):
        while self.next < len(self.laws) and (self.laws[self.next].since or -math.inf) <= t:
            spec = self.laws[self.next]
            self.next += 1
            self.loop.swap(spec.controller, spec.params, t=t)
            if spec.excitation != self.loop.excitation.to_dict():
                self.loop.set_excitation(Excitation.from_dict(spec.excitation))
            if (spec.x_offset, spec.soft_limits) != (self.loop.x_offset, self.loop.envelope.soft_limits):
                self.loop.set_calibration(spec.x_offset, spec.soft_limits)
        vel = velocity if self.has_velocity else np.full(2, np.nan)
        self.loop.on_state(t, position, vel)
        self.loop.on_limits(left, right)
        return self.loop.tick(t)


def sample_rate(recording):
    """The recording's sample rate [Hz], rounded to 1 mHz.

    The plant node steps ``1 / rate`` with ``rate`` a parameter (500, 150, ...); a rate fitted
    from the stamps is off in its last bits, which the quantised loop amplifies over seconds.
    """
    return round(1.0 / recording.dt, 3)


def law_on_recording(recording, laws, rig):
    """The laws' commands [V] for the recorded measurements, one per sample (open loop)."""
    drive = _Driver(laws, rig, sample_rate(recording), recording.has_velocity)
    return np.array([drive(t, q, v) for t, q, v in zip(recording.t, recording.q, recording.v)])


def estimate_delay(u_law, u_rec, max_delay=10):
    """``(delay, rms)``: the lag [samples] at which ``u_rec[k + d]`` best matches ``u_law[k]``."""
    best = (0, math.inf)
    n = u_law.size
    for d in range(max(0, min(int(max_delay), n - 2)) + 1):
        diff = u_rec[d:] - u_law[:n - d]
        diff = diff[np.isfinite(diff)]
        if diff.size:
            rms = float(np.sqrt(np.mean(diff ** 2)))
            if rms < best[1] - 1e-12:
                best = (d, rms)
    return best


def check_law(recording, laws, rig, command_delay=None, max_delay=10):
    """``(command_delay, law_match_rms)``: the laws on the recorded measurements against its commands."""
    u_law = law_on_recording(recording, laws, rig)
    u_rec = recording.applied_command("receive")
    delay, match = estimate_delay(u_law, u_rec, max_delay)
    if abs(recording.u_cmd.size - recording.t.size) <= 0.02 * recording.t.size:
        # one command per sample: pairing by sequence is immune to the recorder's arrival race
        # (it says whether the law is the one that ran; the lag comes from the receive times)
        match = min(match, estimate_delay(u_law, recording.applied_command("sequence"), max_delay)[1])
    if command_delay is not None:
        delay = int(command_delay)
        diff = u_rec[delay:] - u_law[:u_law.size - delay]
        diff = diff[np.isfinite(diff)]
        match = float(np.sqrt(np.mean(diff ** 2))) if diff.size else math.nan
    return delay, match


def closed_loop_replay(recording, rig, law=None, command_delay=None, max_delay=10, compiled=True,
                       law_check=None):
    """Run the recording's law against ``rig`` from its initial state; see the module docstring.

    Parameters
    ----------
    recording : ipb_sim.loop_recording.LoopRecording
    rig : Rig or str
        The model (plant) to simulate.
    law : LawSpec, list of LawSpec or dict, optional
        The law(s) (see :func:`resolve_laws`); the recording's own records by default.
    command_delay : int, optional
        Samples between a state and its command; measured (:func:`estimate_delay`) by default.
    compiled : bool
        Use the numba integrator.
    law_check : tuple, optional
        ``(command_delay, law_match_rms)`` of an earlier replay of the same recording and law
        (another model): skips re-running the law on the recording.

    Raises
    ------
    NoLawError
        No law given and none recorded.
    """
    from ipb_msgs.rig import load_rig

    rig = load_rig(rig)
    laws = resolve_laws(recording, law)
    rate = sample_rate(recording)
    u_rec = recording.applied_command("receive")
    if law_check is not None:
        delay, match = int(law_check[0]), float(law_check[1])
    else:
        delay, match = check_law(recording, laws, rig, command_delay, max_delay)
    s0, source = recording.initial_state()
    t0 = float(recording.t[0])
    n = int(round((recording.t[-1] - t0) * rate)) + 1
    # Time as the plant node keeps it: its own clock accumulates whole samples from 0 and a stamp
    # is its start (0 on sim time, the wall clock otherwise) plus that clock.  A closed loop with
    # quantised feedback amplifies a last-bit difference in a velocity interval into encoder
    # counts over tens of seconds, so the replay steps the same way.
    offset = 0.0 if abs(t0) < SIM_TIME_LIMIT else t0
    bench = SimulatedBench(rig, rate=rate, initial_state=s0, compiled=compiled)
    bench.t = t0 - offset
    drive = _Driver(laws, rig, rate, recording.has_velocity)
    t = np.empty(n)
    q = np.empty((n, 2))
    state = np.empty((n, 4))
    u = np.empty(n)
    x_ref = np.empty(n)
    dither = np.empty(n)
    trip = None
    pending = [0.0] * delay
    sample = bench._sample(0.0)
    for k in range(n):
        stamp = offset + sample.t
        t[k], q[k], state[k] = stamp, sample.position, bench.state[:4]
        u[k] = drive(stamp, sample.position, sample.velocity, sample.limit_left, sample.limit_right)
        x_ref[k], dither[k] = drive.loop.x_ref, drive.loop.dither
        if trip is None and drive.loop.envelope.latched is not None:
            trip = (float(stamp), str(drive.loop.envelope.latched))
        pending.append(u[k])
        bench.command(pending.pop(0), sample.t)
        sample = bench.advance()
    at = recording.t

    def resample(a):
        a = a.reshape(n, -1)
        return np.stack([np.interp(at, t, a[:, j]) for j in range(a.shape[1])], axis=1)

    q_sim = resample(q)
    err = q_sim - recording.q
    notes = []
    if not recording.u_cmd.size:
        notes.append("the recording has no commands: the law could not be checked against them")
    spec = laws[0]
    return ClosedLoopTraces(
        t=at, q_rec=recording.q, q_sim=q_sim, state_sim=resample(state),
        u_rec=u_rec, u_sim=resample(u)[:, 0], x_ref=resample(x_ref)[:, 0], dither=resample(dither)[:, 0],
        rms={"x": float(np.sqrt(np.mean(err[:, 0] ** 2))), "theta": float(np.sqrt(np.mean(err[:, 1] ** 2)))},
        command_delay=delay, law_match_rms=match, trip=trip,
        law=drive.loop.controller.describe() if len(laws) == 1 else
        "; ".join(f"{s.controller} from {s.since}" for s in laws),
        law_source=spec.source, initial_state_source=source, notes=notes)


def command_line_law(recording, controller, params=None):
    """The law given on the command line, with the recording's other loop settings if it has them."""
    try:
        base = law_timeline(recording.statuses)
    except LawRecordError:
        base = []
    if base:
        return [base[0].with_law(controller, params)]
    return [LawSpec(controller=str(controller), params=dict(params or {}), source="command line")]


def recording_from_run(run, name="in-process run"):
    """A :class:`~ipb_sim.loop_recording.LoopRecording` of a :func:`~ipb_control.closed_loop.run_closed_loop` run.

    As the graph would record it: each command received just after its
    state (1 us), the law record on the status topic, the first true state.
    """
    import json

    from ipb_sim.loop_recording import LoopRecording

    statuses = [(float(run.t[0]), json.dumps({"law": run.law_record}))] if run.law_record else []
    return LoopRecording(run.t, run.measured, run.velocity, run.t, run.t + 1e-6, run.u, statuses,
                         run.state[0].copy(), name)
