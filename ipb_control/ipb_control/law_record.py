"""What the controller node records about its law, and how a replay rebuilds it.

The node adds :func:`loop_record` under the key ``"law"`` of its latched JSON
status on ``/ipb/control/status``, republished whenever
:attr:`ControlLoop.version <ipb_control.loop.ControlLoop.version>` changes
(a swap or re-tune, a calibration, the excitation's start)::

    {"controller": "lqr", "reason": "ok", "latched": null, "error": "",
     "law": {"controller": "lqr", "params": {...}, "describe": "lqr (...): ... K = [...]",
             "rig": {...rig as a dict...}, "rate": 500.0, "trigger": "state",
             "velocity_cutoff_hz": 80.0, "estimator": "kalman", "estimator_options": {...},
             "envelope": {"voltage_limit": 12.0, "stale_periods": 3.0, "deviation_cutoff": 0.52},
             "x_offset": 0.0, "soft_limits": null, "since": 12.346,
             "excitation": {"levels": [0.08, -0.08], "hold": 3.0, "dither": 1.5,
                            "dither_hold": 0.02, "seed": 0, "t0": 10.002}}}

``rig`` is the whole rig the law was designed on (an LQR gain depends on
it), ``since`` the stamp of the newest state when the law took over (None:
from the start).  :class:`LawSpec` is the parsed form; :func:`law_timeline`
reads it from a recording's status messages and :meth:`LawSpec.make_loop`
builds the :class:`~ipb_control.loop.ControlLoop` that ran.
"""
import json
from dataclasses import dataclass, field, replace

from .excitation import Excitation
from .plugin import ControllerError


class LawRecordError(ControllerError):
    """The recorded law information is missing or malformed."""


def loop_record(loop, trigger="timer"):
    """The JSON-able law record of ``loop`` (see the module docstring)."""
    e = loop.envelope
    return {"controller": loop.controller_name, "params": dict(loop.params),
            "describe": loop.controller.describe(), "rig": loop.rig.to_dict(), "rate": loop.rate,
            "trigger": str(trigger), "velocity_cutoff_hz": loop.velocity_cutoff_hz,
            "estimator": loop.estimator_name, "estimator_options": dict(loop.estimator_options),
            "envelope": {"voltage_limit": e.voltage_limit, "stale_periods": e.stale_periods,
                         "deviation_cutoff": e.deviation_cutoff},
            "x_offset": loop.x_offset, "soft_limits": list(e.soft_limits) if e.soft_limits else None,
            "since": loop.law_since, "excitation": loop.excitation.to_dict()}


@dataclass
class LawSpec:
    """A control law and the loop settings it ran with.

    Parameters
    ----------
    controller : str
        Controller name (see :mod:`ipb_control.plugin`).
    params : dict
        The law's parameters.
    rig : Rig or None
        Rig the law is designed on; None = the rig simulated.
    rate : float or None
        Control rate [Hz]; None = the recording's sample rate.
    envelope : dict
        :class:`~ipb_control.envelope.SafetyEnvelope` options.
    velocity_cutoff_hz : float
        Velocity estimate cut-off for JointStates without velocity [Hz].
    estimator, estimator_options
        The state estimator (:mod:`ipb_control.estimators`); records without
        one ran with ``filtered_difference``.
    excitation : dict
        :meth:`Excitation.to_dict` form.
    x_offset : float
        Calibration offset added to the raw cart position [m].
    soft_limits : list or None
        Calibrated cart range [m].
    since : float or None
        Stamp [s] from which the law drives (None: from the start).
    source : str
        ``recorded`` or ``command line``.
    """

    controller: str
    params: dict = field(default_factory=dict)
    rig: object = None
    rate: float = None
    envelope: dict = field(default_factory=dict)
    velocity_cutoff_hz: float = 80.0
    estimator: str = "filtered_difference"
    estimator_options: dict = field(default_factory=dict)
    excitation: dict = field(default_factory=dict)
    x_offset: float = 0.0
    soft_limits: list = None
    since: float = None
    describe: str = ""
    source: str = "recorded"

    @classmethod
    def from_record(cls, law):
        """Parse the ``"law"`` record of a status message."""
        from ipb_msgs.rig import RigError, rig_from_dict

        if not isinstance(law, dict) or not law.get("controller"):
            raise LawRecordError("the law record has no controller name")
        try:
            rig = rig_from_dict(law["rig"]) if law.get("rig") else None
        except RigError as exc:
            raise LawRecordError(f"the recorded design rig is invalid ({exc})") from None
        return cls(controller=str(law["controller"]), params=dict(law.get("params") or {}), rig=rig,
                   rate=law.get("rate"), envelope=dict(law.get("envelope") or {}),
                   velocity_cutoff_hz=float(law.get("velocity_cutoff_hz", 80.0)),
                   estimator=str(law.get("estimator", "filtered_difference")),
                   estimator_options=dict(law.get("estimator_options") or {}),
                   excitation=dict(law.get("excitation") or {}), x_offset=float(law.get("x_offset", 0.0)),
                   soft_limits=law.get("soft_limits"), since=law.get("since"),
                   describe=str(law.get("describe", "")))

    def with_law(self, controller, params):
        """This spec with another law (from the command line), the loop settings kept."""
        return replace(self, controller=str(controller), params=dict(params or {}), describe="",
                       source="command line")

    def make_loop(self, rig, rate):
        """The :class:`~ipb_control.loop.ControlLoop` that ran (``rig``, ``rate``: the fallbacks)."""
        from .loop import ControlLoop

        loop = ControlLoop(self.rig or rig, self.controller, self.params, self.rate or rate,
                           dict(self.envelope), self.velocity_cutoff_hz,
                           Excitation.from_dict(self.excitation), self.estimator, dict(self.estimator_options))
        if self.x_offset or self.soft_limits:
            loop.set_calibration(self.x_offset, self.soft_limits)
        return loop


def law_timeline(statuses):
    """The laws of a recording, in order: ``[LawSpec, ...]`` from ``[(t, json_text), ...]``.

    Status messages without a ``law`` record (older recordings, other
    controllers) are skipped; consecutive identical records are merged.
    """
    out, last = [], None
    for _t, text in statuses:
        try:
            data = json.loads(text)
        except (TypeError, ValueError):
            continue
        law = data.get("law") if isinstance(data, dict) else None
        if not law:
            continue
        key = json.dumps(law, sort_keys=True)
        if key == last:
            continue
        last = key
        spec = LawSpec.from_record(law)
        if out and spec.since is None:
            spec.since = out[-1].since
        out.append(spec)
    return out
