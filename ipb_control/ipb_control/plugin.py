"""The controller plug-in interface and how a law is found by name.

A control law is a small pure-Python class, no ROS::

    class MyController(Controller):
        name = "mine"
        defaults = {"gain": 2.0}          # every parameter the law accepts

        def reset(self, rig, params):      # params = defaults updated by the user's
            super().reset(rig, params)     # sets self.rig, self.params
            ...

        def update(self, t, state):        # t [s]; state = [x, theta, x_dot, theta_dot]
            return -self.params["gain"] * state[0]   # armature voltage [V]

Optional ``descriptions = {"gain": "cart feedback [V/m]"}`` and ``ranges =
{"gain": (0.0, 100.0)}`` describe the parameters: the controller node declares
each as ``<name>.<key>`` with that description and range (``ros2 param
describe``), and ``ros2 param set`` outside the range is refused.
A law with counters of its own (the ``mpc`` law's solver fallbacks) returns them
from ``diagnostics()``; the controller node adds them to its ``/diagnostics`` status.

``state`` follows the plant's order and :mod:`ipb_msgs.contract`: ``x`` [m]
(0 at the track centre), ``theta`` [rad] (0 hanging, pi upright, CCW
positive), their rates.  The returned voltage goes through the safety
envelope (:mod:`ipb_control.envelope`) before it reaches the motor, so a law
never has to saturate or check for NaN itself.

A law is named by

* a built-in name (``zero``, ``profile``, ``lqr``, ``pid``, ``pid_thesis``,
  ``swingup``),
* a name registered by an installed package in the entry-point group
  ``ipb.controllers`` (``mine = my_pkg.my_module:MyController``; ipb_control's own
  ``setup.py`` registers ``mpc`` this way), or
* ``my_pkg.my_module:MyController`` directly.
"""
import numpy as np

from ipb_msgs.contract import wrap_upright_error
from ipb_msgs.errors import IpbError
from ipb_msgs.plugins import plugin_names, resolve

#: Entry-point group through which installed packages add controller names.
ENTRY_POINT_GROUP = "ipb.controllers"

BUILTIN = {
    "zero": "ipb_control.laws.basic:ZeroController",
    "profile": "ipb_control.laws.basic:ProfileController",
    "lqr": "ipb_control.laws.lqr:LQRController",
    "pid": "ipb_control.laws.pid:PIDController",
    "pid_thesis": "ipb_control.laws.pid:ThesisPIDController",
    "swingup": "ipb_control.laws.swingup:SwingUpController",
}


class ControllerError(IpbError, ValueError):
    """A controller name cannot be resolved or its parameters are bad."""


class Controller:
    """Base class of every control law (see the module docstring).

    Attributes
    ----------
    name : str
        Short name used in logs.
    defaults : dict
        Every parameter the law accepts with its default; :meth:`reset`
        rejects unknown keys.
    upright_only : bool
        True for laws that only make sense near upright; the safety envelope
        then applies its deviation cutoff.
    """

    name = "controller"
    defaults = {}
    #: ``{key: "what it is [unit]"}`` for ``ros2 param describe`` (optional).
    descriptions = {}
    #: ``{key: (lo, hi)}`` accepted range of a numeric parameter (optional).
    ranges = {}
    upright_only = False

    def reset(self, rig, params):
        """Prepare the law for ``rig`` (:class:`ipb_msgs.rig.Rig`) with ``params``.

        Called once before the first :meth:`update` and again whenever the
        rig or the parameters change.  Stores ``self.rig`` and the merged
        ``self.params``.
        """
        self.rig = rig
        self.params = merge_params(self.name, self.defaults, params)

    def start(self, t, state, u_previous):
        """Hook for bumpless transfer: the law takes over at ``t`` [s] from ``state``.

        ``u_previous`` [V] is what the motor received last cycle from the law
        being replaced, or None when no law was driving it (first start,
        after a safety trip or a stale state).  The default does nothing;
        laws with internal state (integrators, filters, modes) initialise it
        here.
        """

    def update(self, t, state):
        """Armature voltage [V] for ``state`` = [x, theta, x_dot, theta_dot] at ``t`` [s]."""
        raise NotImplementedError

    def diagnostics(self):
        """Law-specific values for the controller's ``/diagnostics`` status (none by default).

        Called about once a second; a law with counters (an MPC's solver fallbacks)
        returns them here, and a non-empty ``"warning"`` value raises the status to WARN.
        """
        return {}

    def describe(self):
        """One line for logs: the law's name and parameters (laws add what they derived)."""
        params = getattr(self, "params", {})
        return f"{self.name} " + ", ".join(f"{k}={v}" for k, v in sorted(params.items()))


def merge_params(name, defaults, params):
    """``defaults`` updated by ``params``; unknown keys raise :class:`ControllerError`."""
    params = dict(params or {})
    unknown = sorted(set(params) - set(defaults))
    if unknown:
        raise ControllerError(f"controller {name!r}: unknown parameter {unknown[0]!r} "
                              f"(known: {', '.join(sorted(defaults)) or 'none'})")
    out = dict(defaults)
    out.update(params)
    return out


def registered_names():
    """Built-in names plus those installed packages add through :data:`ENTRY_POINT_GROUP`."""
    return plugin_names(BUILTIN, ENTRY_POINT_GROUP)


def controller_class(name):
    """Resolve a controller name (see the module docstring) to its class."""
    cls = resolve(name, BUILTIN, ENTRY_POINT_GROUP, ControllerError, "controller")
    if not (isinstance(cls, type) and callable(getattr(cls, "update", None))
            and callable(getattr(cls, "reset", None))):
        raise ControllerError(f"controller {name!r}: {cls!r} is not a class with reset() and update()")
    return cls


def make_controller(name, rig, params=None):
    """Instantiate, and reset, the controller called ``name`` for ``rig``.

    A parameter value the law cannot use (``Q=abc``: numpy's ValueError, a
    list of the wrong length: TypeError) raises :class:`ControllerError`.
    """
    ctrl = controller_class(name)()
    try:
        ctrl.reset(rig, params or {})
    except IpbError:
        raise
    except (TypeError, ValueError, KeyError, IndexError, np.linalg.LinAlgError) as exc:
        text = (str(exc).splitlines() or [""])[0]
        raise ControllerError(f"{name}: parameters {dict(params or {})!r} rejected "
                              f"({type(exc).__name__}: {text})") from None
    return ctrl


#: Angle from upright in (-pi, pi] [rad], CCW positive (0 when upright): the contract's helper.
deviation_from_upright = wrap_upright_error


def upright_error_state(state):
    """``state`` with theta replaced by its deviation from upright: [x, phi, x_dot, theta_dot]."""
    s = np.asarray(state, dtype=float).copy()
    s[1] = deviation_from_upright(s[1])
    return s



def parameter_specs(name):
    """``[(key, default, description, range or None)]`` of the law called ``name``."""
    cls = controller_class(name)
    desc, ranges = getattr(cls, "descriptions", {}), getattr(cls, "ranges", {})
    return [(key, default, desc.get(key, f"{cls.name} parameter {key}"), ranges.get(key))
            for key, default in sorted(cls.defaults.items())]


def law_namespace(name):
    """Node-parameter namespace of a law: its class's ``name`` (``lqr``, ``pid``, ...)."""
    return controller_class(name).name
