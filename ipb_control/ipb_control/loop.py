"""The controller node's logic without ROS: law, estimator, envelope, swaps.

:class:`ControlLoop` is what ``nodes/controller_node.py`` wires to topics.
The node feeds it JointStates (:meth:`on_state`), limit switches
(:meth:`on_limits`) and calibration results; its timer calls :meth:`tick`,
which returns the voltage to publish.  :meth:`swap` replaces the law at
run time: the new law is reset, then :meth:`Controller.start` hands it the
current state and the last voltage (bumpless transfer).

Staleness is counted in timer ticks, not wall-clock time: the state is
stale once more than ``stale_periods`` ticks have passed with no new
JointState.  After the controller process itself stalls, its executor runs
the late timer before the JointStates queued meanwhile; a wall-clock age
would then flag a stale input that is not (on a loaded 2-core machine an
8 s LQR run had 320 zero-volt cycles with a wall-clock age; the next run,
counting ticks, had 37).  A real loss of input still gives 0 V after
``stale_periods`` periods.

An :class:`~ipb_control.excitation.Excitation` (set-point steps, dither)
is evaluated at the newest state's stamp: the law sees ``x - x_ref`` and
the dither is added to its output.  :attr:`version` counts the changes of
what a replay needs (law, parameters, calibration, excitation start);
:func:`ipb_control.law_record.loop_record` turns them into the JSON the node
records.

A rig with a drive dead band (``voltage_deadzone``, as ``ipb identify motor``
writes it) gets it compensated between the law and the envelope
(:mod:`ipb_control.deadband`); the estimator and a bumpless start are then
given the voltage the drive delivers, the model's input, not the command.
"""
import math

from . import envelope as env
from .deadband import DeadbandCompensation
from .estimators import make_estimator
from .excitation import Excitation
from .plugin import ControllerError, make_controller

CONTROLLER_ERROR = "controller_error"
#: The reason while the operator has disarmed the loop (:meth:`ControlLoop.set_armed`): 0 V.
DISARMED = "disarmed"


class ControlLoop:
    """One controller with its safety envelope.

    Parameters
    ----------
    rig : Rig
        The rig the law is designed for.
    controller : str
        Controller name (see :mod:`ipb_control.plugin`).
    params : dict
        The law's parameters.
    rate : float
        Control rate [Hz].
    envelope_options : dict
        Extra :class:`~ipb_control.envelope.SafetyEnvelope` keyword arguments.
    velocity_cutoff_hz : float
        Cut-off of the velocity estimate when JointStates carry no velocity.
    estimator : str
        ``filtered_difference`` or ``kalman`` (:mod:`ipb_control.estimators`).
        The node's default is ``kalman``; this class keeps ``filtered_difference``,
        what a law record without an ``estimator`` field means, so that the
        closed-loop suites and replays of older recordings stay what they were.
    estimator_options : dict, optional
        The Kalman filter's noises and band (:data:`~ipb_control.estimators.KALMAN_OPTIONS`).
    excitation : Excitation, optional
        Set-point steps and dither (none by default).
    """

    def __init__(self, rig, controller="zero", params=None, rate=500.0, envelope_options=None,
                 velocity_cutoff_hz=80.0, excitation=None, estimator="filtered_difference",
                 estimator_options=None):
        if not (rate > 0 and math.isfinite(rate)):
            raise ControllerError(f"rate must be a positive number of Hz, got {rate!r}")
        self.rig = rig
        self.rate = float(rate)
        options = {"brake_time": min(env.dynamic_braking_time(rig), 10.0)}
        options.update(envelope_options or {})
        options.setdefault("voltage_limit", rig.voltage_limit)
        self.envelope = env.SafetyEnvelope(period=1.0 / self.rate, **options)
        #: Counts changes of the recorded law information (see the module docstring).
        self.version = 0
        self.velocity_cutoff_hz = float(velocity_cutoff_hz)
        self.set_estimator(estimator, estimator_options)
        self.x_offset = 0.0
        self.state = None
        self._ticks_since_state = math.inf
        self.left = self.right = False
        self.u_last = 0.0
        #: The drive's dead band, compensated between the law and the envelope.
        self.deadband = DeadbandCompensation.from_rig(rig)
        #: The law's own output last cycle, before the envelope [V] (NaN if it did not run).
        self.u_law = math.nan
        self.reason = env.STALE
        self.last_error = ""
        self.controller_name = None
        self.controller = None
        self._started = False
        self.t_state = None
        self.excitation = excitation or Excitation()
        #: Set point [m] and dither [V] of the last tick.
        self.x_ref = self.dither = 0.0
        #: Newest state stamp [s] when the current law took over (None: before any state).
        self.law_since = None
        #: False: the operator disarmed the loop; it commands 0 V until armed again.
        self.armed = True
        self.swap(controller, params, t=None)

    # --- inputs --------------------------------------------------------------
    def on_state(self, stamp, position, velocity):
        """A JointState sampled at ``stamp`` [s] arrived."""
        s = self.estimator.update(stamp, position, velocity, self.deadband.delivered(self.u_last))
        s[0] += self.x_offset
        self.state = s
        self._ticks_since_state = 0
        self.t_state = stamp
        if self.excitation.t0 is None:
            self.excitation.start(stamp)
            self.version += 1

    def on_limits(self, left=None, right=None):
        """Limit switch levels (None leaves one unchanged)."""
        if left is not None:
            self.left = bool(left)
        if right is not None:
            self.right = bool(right)

    def set_estimator(self, name, options=None):
        """Select the state estimator (raises :class:`EstimatorError`, keeping the old one, on failure).

        The new estimator starts from the next JointState (the Kalman filter from
        its filtered difference, see :mod:`ipb_control.estimators.kalman`).
        """
        self.estimator = make_estimator(name, self.rig, self.rate, self.velocity_cutoff_hz, options)
        self.estimator_name, self.estimator_options = str(name), dict(options or {})
        self.version += 1

    def set_calibration(self, x_offset, soft_limits):
        """Apply a calibration: ``x_offset`` [m] added to raw x, ``soft_limits`` (min, max) [m]."""
        self.x_offset = float(x_offset)
        self.envelope.set_soft_limits(soft_limits)
        self.version += 1

    def set_excitation(self, excitation):
        """Replace the excitation; its ``t0`` (if None) becomes the next state's stamp."""
        self.excitation = excitation
        self.version += 1

    def reset_safety(self):
        """Clear a latched trip; the law restarts bumplessly from 0 V."""
        self.envelope.reset()
        self._started = False

    def set_armed(self, armed):
        """Arm (True) or disarm (False); armed again, the law restarts bumplessly from 0 V."""
        self.armed = bool(armed)
        self._started = False

    # --- law ------------------------------------------------------------------
    def swap(self, controller, params=None, t=None):
        """Replace the law (raises :class:`ControllerError`, keeping the old one, on failure)."""
        new = make_controller(controller, self.rig, params or {})
        self.controller, self.controller_name = new, str(controller)
        self.params = dict(params or {})
        self._started = False
        self.law_since = self.t_state
        self.version += 1
        if t is not None and self.state is not None:
            self._start(t)

    def _start(self, t):
        driven = self.reason in (env.OK, env.SATURATED)
        self.controller.start(t, self.state.copy(), self.deadband.delivered(self.u_last) if driven else None)
        self._started = True

    def timer_tick(self):
        """Count one control period (the node's timer)."""
        self._ticks_since_state += 1

    def fresh(self):
        """True while no more than ``stale_periods`` ticks passed since the newest state."""
        return self._ticks_since_state <= self.envelope.stale_periods

    def tick(self, t, timer=True):
        """Voltage [V] to publish at controller time ``t`` [s].

        ``timer`` counts this call as a control period (:meth:`timer_tick`);
        pass False when the call answers a JointState arrival instead.
        Sets :attr:`reason` to the envelope's reason (``ok``, ``saturated``,
        ``stale_state``, ...) or ``controller_error`` when the law raised.
        The law runs only on a fresh state with no trip latched; after a
        pause it restarts bumplessly (:meth:`Controller.start`).
        """
        if timer:
            self.timer_tick()
        age = self._ticks_since_state * self.envelope.period
        fresh = self.fresh()
        u = 0.0
        self.u_law = math.nan
        if self.armed and fresh and self.envelope.check_trips(self.state, self.left, self.right) is None:
            try:
                if not self._started:
                    self._start(t)
                seen = self.state.copy()
                self.x_ref = self.excitation.reference(self.t_state)
                self.dither = self.excitation.dither_at(self.t_state)
                seen[0] -= self.x_ref
                u = self.controller.update(t, seen) + self.dither
                self.u_law = u
                u = self.deadband.command(u)
                self.last_error = ""  # recovered: the status must not keep an old error
            except Exception as exc:  # a user's plug-in must not take the node down
                self.last_error = f"{type(exc).__name__}: {exc}"
                self.u_last, self.reason = 0.0, CONTROLLER_ERROR
                self._started = False
                return 0.0
        else:
            self._started = False
        volts, reason = self.envelope.apply(u, self.state, age,
                                            upright_only=getattr(self.controller, "upright_only", False),
                                            left=self.left, right=self.right)
        if not self.armed and reason in (env.OK, env.SATURATED):
            reason = DISARMED
        self.u_last, self.reason = volts, reason
        return volts
