"""Effect catalogue: physics the nominal plant model leaves out, as plug-in terms.

Every effect is a :class:`ipb_sim.terms.Term` named in the built-in table
:data:`ipb_sim.terms.BUILTIN`, so a rig file can list it under ``effects:``
(nothing registers on import).  Names, parameters and units are part of the
diagnoser's JSON contract:

=============================  ==========================================  ==========================
effect                         model                                       parameters
=============================  ==========================================  ==========================
``pendulum_coulomb_friction``  ``tau = -T tanh(theta'/0.01)``              ``torque`` N m
``cart_coulomb_friction``      ``F = -F_c tanh(x'/0.005)``                 ``force`` N
``pendulum_air_drag``          ``tau = -c theta' |theta'|``                ``coefficient`` N m s^2
``input_delay``                ``u(t - d)`` (interval mean of the hold)    ``delay`` s
``voltage_deadzone``           ``sign(u) max(|u| - u0, 0)``                ``threshold`` V
``pendulum_encoder_slip``      angle jumps: ``size_k`` at ``time_k``       ``time_k`` s, ``size_k`` rad
                               (k <= 24, sparse) + ``offset/events`` at     (k = 1 .. 24), ``events``
                               each of the first ``events`` reversals       count, ``offset`` rad
``belt_compliance``            spring-damper belt, 2 extra states          ``stiffness`` N/m, ``damping`` N s/m
``track_tilt``                 gravity along the track                     ``angle`` rad
=============================  ==========================================  ==========================

Besides the catalogue, the generic ``term`` effect (:mod:`.expression_term`) adds
``coefficient * expression`` to the cart force or the pivot torque; ``ipb diagnose``
writes the terms it discovers in that form.

Each module's docstring derives its model.  To add your own effect, follow the
recipe in :mod:`ipb_sim.terms` (subclass ``Term``; name it in the rig as
``my_pkg.my_module:MyTerm`` or give it a short name in the ``ipb.effects``
entry-point group) - the same idiom as control laws' ``ipb.controllers``.
"""
from .air_drag import PendulumAirDrag
from .belt_compliance import BeltCompliance
from .coulomb import CartCoulombFriction, PendulumCoulombFriction
from .deadzone import VoltageDeadzone
from .encoder_slip import PendulumEncoderSlip, cart_reversal_times
from .expression_term import ExpressionTerm
from .input_delay import InputDelay
from .track_tilt import TrackTilt

#: Effect names in the catalogue (JSON contract), in the issue's order.
CATALOGUE = ("pendulum_coulomb_friction", "cart_coulomb_friction", "pendulum_air_drag",
             "input_delay", "voltage_deadzone", "pendulum_encoder_slip", "belt_compliance",
             "track_tilt")

__all__ = ["CATALOGUE", "BeltCompliance", "CartCoulombFriction", "ExpressionTerm", "InputDelay", "PendulumAirDrag",
           "PendulumCoulombFriction", "PendulumEncoderSlip", "TrackTilt", "VoltageDeadzone",
           "cart_reversal_times"]
