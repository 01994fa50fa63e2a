"""The closed-loop simulation of the diagnose report: the recording's own law against each model.

A balancing run cannot be compared with one open-loop simulation (the
upright plant diverges within a second whatever the physics), so when the
recording holds the law that ran (``/ipb/control/status``, see
:mod:`ipb_sim.loop_recording`) the report also closes the loop in the model:
the rig file as given, the nominal refit and the improved model, each
started at the recording's initial state with the recorded set-point steps
and dither (``ipb simulate --closed-loop`` for each).  The replay is
``ipb_control``'s :func:`~ipb_control.replay.closed_loop_replay`, given by the
caller (``ipb diagnose`` is :mod:`ipb_control.cli_diagnose`): ``ipb_sim`` never
imports ``ipb_control``.
"""
from ipb_msgs.errors import IpbError

#: Which models are replayed, in the report's order.
MODELS = ("rig file", "nominal (refit)", "improved")


def closed_loop_section(rec, rigs, replay=None):
    """Closed-loop replays of ``rec`` against each of ``rigs`` (``{label: Rig}``).

    ``replay`` is ``closed_loop_replay(recording, rig, law_check=...)``
    (:func:`ipb_control.replay.closed_loop_replay`).  Returns None when ``rec``
    is no closed-loop recording (no ``meta["loop"]``), else
    ``{"traces": {label: ClosedLoopTraces}, "json": {...}}`` or, when it cannot
    be replayed (no law recorded, no ``replay`` given),
    ``{"traces": {}, "json": {"skipped": reason}}``.
    """
    loop = rec.meta.get("loop") if isinstance(rec.meta, dict) else None
    if loop is None or not loop.statuses:
        return None
    if replay is None:
        return {"traces": {}, "json": {"skipped": "no closed-loop replay was given (ipb diagnose gives "
                                                  "ipb_control's, which runs the laws)"}}
    traces, check = {}, None
    try:
        for label, rig in rigs.items():
            if rig is not None:  # the law's check against the recorded commands is the same for all
                traces[label] = tr = replay(loop, rig, law_check=check)
                check = (tr.command_delay, tr.law_match_rms)
    except IpbError as exc:  # no law recorded, or a recorded law that cannot be rebuilt
        return {"traces": {}, "json": {"skipped": str(exc).splitlines()[0]}}
    return {"traces": traces, "json": {label: tr.summary() for label, tr in traces.items()}}
