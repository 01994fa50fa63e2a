"""The closed loop in one process, no ROS: simulated bench + the controller node's logic.

Used by ``ipb feasibility``, the motor search and the tests.  It runs the
same :class:`~ipb_control.loop.ControlLoop` as the controller node against
:class:`ipb_sim.bench.SimulatedBench` (quantised encoders, filtered
difference velocity, limit switches, the firmware's command hold), one
control period per bench sample: the command computed from the sample at
``t`` is applied on ``[t, t + 1/rate)``.
"""
import math
from dataclasses import dataclass

import numpy as np

from ipb_sim.bench import SimulatedBench

from .law_record import loop_record
from .loop import ControlLoop


@dataclass
class ClosedLoopRun:
    """Signals of one closed-loop run (arrays over the samples, SI units)."""

    t: np.ndarray            #: [s]
    state: np.ndarray        #: true [x, theta, x_dot, theta_dot], (n, 4)
    measured: np.ndarray     #: measured [x, theta] the law saw, (n, 2)
    velocity: np.ndarray     #: filtered-difference velocity the law saw, (n, 2)
    u_law: np.ndarray        #: the law's demand before the envelope [V] (NaN when it did not run)
    u: np.ndarray            #: voltage commanded to the motor [V]
    reasons: list            #: envelope reason per sample
    law: str = ""            #: the law's :meth:`~ipb_control.plugin.Controller.describe`
    law_record: dict = None  #: :func:`~ipb_control.law_record.loop_record` at the end of the run


def initial_state(theta0_deg, x0=0.0):
    """State at rest ``theta0_deg`` [deg] from upright (CCW positive), cart at ``x0`` [m]."""
    return np.array([x0, math.pi + math.radians(theta0_deg), 0.0, 0.0])


def run_closed_loop(rig, controller="lqr", params=None, theta0_deg=5.0, duration=5.0, rate=500.0,
                    x0=0.0, state0=None, envelope_options=None, compiled=True, stop_on_trip=True,
                    command_delay=0, excitation=None, estimator="filtered_difference", estimator_options=None,
                    actuator=None, plant_rig=None):
    """Simulate ``duration`` [s] of the loop from rest at ``theta0_deg``.

    Parameters
    ----------
    rig : Rig
    controller : str
        Controller name (see :mod:`ipb_control.plugin`).
    params : dict
        The law's parameters.
    state0 : sequence, optional
        Full initial state; overrides ``theta0_deg`` and ``x0``.
    stop_on_trip : bool
        End the run at the first latched trip (the rest would be 0 V anyway).
    command_delay : int
        Extra samples between computing a command and the motor receiving
        it (transport and scheduling latency of the multi-process graph).
    excitation : Excitation, optional
        Set-point steps and dither (:mod:`ipb_control.excitation`).
    estimator, estimator_options
        The loop's state estimator (:mod:`ipb_control.estimators`); ``filtered_difference``
        by default, as :class:`~ipb_control.loop.ControlLoop` (the node defaults to ``kalman``).
    actuator : callable, optional
        ``actuator(volts) -> volts`` called once per sample on the command
        the bench is about to receive (a drive's delay or dead band the
        plant stepped sample by sample does not apply itself, e.g.
        :class:`ipb_control.robustness.Actuator`).
    plant_rig : Rig, optional
        The rig simulated, when it differs from the one the law and the
        estimator are designed on (``rig``): a perturbed plant.
    """
    s0 = initial_state(theta0_deg, x0) if state0 is None else np.asarray(state0, dtype=float)
    bench = SimulatedBench(plant_rig or rig, rate=rate, initial_state=s0, compiled=compiled)
    loop = ControlLoop(rig, controller, params or {}, rate, envelope_options, excitation=excitation,
                       estimator=estimator, estimator_options=estimator_options)
    n = int(round(duration * rate)) + 1
    t = np.empty(n)
    state = np.empty((n, 4))
    measured = np.empty((n, 2))
    velocity = np.empty((n, 2))
    u_law = np.empty(n)
    u = np.empty(n)
    reasons = []
    sample = bench._sample(0.0)
    k_end = n
    pending = [0.0] * int(command_delay)
    for k in range(n):
        t[k], state[k], measured[k], velocity[k] = sample.t, bench.state[:4], sample.position, sample.velocity
        loop.on_state(sample.t, sample.position, sample.velocity)
        loop.on_limits(sample.limit_left, sample.limit_right)
        u[k] = loop.tick(sample.t)
        u_law[k] = loop.u_law
        reasons.append(loop.reason)
        if stop_on_trip and loop.envelope.latched is not None:
            k_end = k + 1
            break
        pending.append(u[k])
        volts = pending.pop(0)
        bench.command(volts if actuator is None else actuator(volts), sample.t)
        sample = bench.advance()
    return ClosedLoopRun(t[:k_end], state[:k_end], measured[:k_end], velocity[:k_end], u_law[:k_end],
                         u[:k_end], reasons, loop.controller.describe(), loop_record(loop))
