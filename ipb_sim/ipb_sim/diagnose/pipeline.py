"""The whole diagnosis: refit, guard, locate, search, build the improved model and the JSON.

Steps of :func:`diagnose`:

1. nominal refit (:mod:`.refit`; undetermined parameters held at rig values);
2. mismatch windows and regions (:mod:`.localise`);
3. the catalogue search (:mod:`.search`), returning :class:`~.search.Candidate` s; on a long
   recording only the effects that showed support on a stretch of it (:mod:`.stretch`);
4. ``extra_steps``: hooks ``step(inputs, found, say) -> found`` run after the
   catalogue search on the same inputs;
5. the refit guard (:func:`.guards.refit_failure`) on the best model found: when the
   nominal refit alone fails it and the search's findings do not repair it, the
   verdict is "could not be fitted" and no finding is reported;
6. term discovery from the residual (:mod:`.discover`), when the model fitted;
7. the improved rig and the JSON contract (:mod:`.result`).

A trial whose fit fails is skipped (:mod:`.trials`), the term search too.  Ctrl-C after
the nominal refit raises :class:`~.errors.DiagnosisInterrupted` carrying the partial
diagnosis (``"complete": false``): the findings accepted so far, no term search.
"""
import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from ..terms import registered_names
from . import catalogue, discover as discovery, guards, localise, stretch
from .candidates import Engine
from .closed_loop import closed_loop_section
from .data import MIN_SAMPLES
from .errors import DiagnoseError, DiagnosisInterrupted
from .model import MODES
from .refit import quantisation_rms
from .result import build_result, model_rig
from .search import SearchResult, search
from .trials import attempt
from .shooting import check_recording_fits_rig

SIGNALS = ("x", "theta")


@dataclass
class Diagnosis:
    """Everything a diagnosis found (the JSON plus what the report plots)."""

    result: dict
    rec: object
    cut: int
    nominal: object
    improved: object
    improved_rig: object
    weights: np.ndarray
    signals: tuple
    lines: list = field(default_factory=list)
    #: :func:`~ipb_sim.diagnose.closed_loop.closed_loop_section` (None: not a closed-loop recording).
    closed_loop: dict = None
    discovery: object = None  # discover.Discovery (issue 14)

    def to_json(self):
        """The JSON-contract dict."""
        return self.result


@dataclass
class DiagnosisInputs:
    """What every step after the nominal refit works on."""

    rec: object
    rig: object
    engine: Engine
    nominal: object          # Score of the nominal refit
    specs: dict              # every effect spec (for words and the improved rig)
    noise: np.ndarray        # encoder quantisation RMS [m, rad]
    signals: tuple
    windows: list
    regions: list
    failure: str = None      # why the model could not be fitted even with the search's findings, or None
    failure_without_findings: str = None  # the guard's reason on the nominal refit alone, or None


def _specs_for(rig, only=None):
    specs = dict(catalogue.SPECS)
    for name in registered_names():
        if name in specs or name in ("cart_viscous_friction", "pendulum_viscous_friction", "dc_motor",
                                     "force_actuator"):
            continue
        spec = catalogue.user_spec(name)
        if spec is not None:
            specs[name] = spec
    present = {e["name"] for e in rig.effects}
    specs = {k: v for k, v in specs.items() if k not in present}
    if only is not None:
        unknown = [e for e in only if e not in specs]
        if unknown:
            raise DiagnoseError(f"unknown or already modelled effect {unknown[0]!r} "
                                f"(can try: {', '.join(specs)})")
        specs = {k: v for k, v in specs.items() if k in only}
    return specs


def diagnose(rec, rig, progress=None, fit_fraction=0.7, max_findings=3, effects=None, extra_steps=(),
             discover=None, replay=None, whole=False):
    """Diagnose recording ``rec`` against ``rig``; returns a :class:`Diagnosis`.

    Parameters
    ----------
    rec : Recording
    rig : Rig
    progress : callable(str), optional
        Receives progress lines.
    fit_fraction : float
        Share of the recording used for fitting; the rest is held out.
    max_findings : int
        At most this many effects are added to the improved model.
    effects : sequence of str, optional
        Only try these effects (default: the whole catalogue plus user terms with ``fit_grid``).
    extra_steps : sequence of callables
        ``step(inputs: DiagnosisInputs, found: SearchResult, say) -> SearchResult``, run in order
        after the catalogue search, before the refit guard judges the result.
    discover : bool or None
        Term discovery from the residual (:mod:`.discover`): True always, False never, None
        (default) when the catalogue leaves a significant residual.  Never after a failed refit.
    replay : callable, optional
        ``ipb_control.replay.closed_loop_replay``: with it, a closed-loop recording's report also
        replays its law against each model (:mod:`.closed_loop`); without, that section is skipped.
    whole : bool
        Fit every candidate on all data even when the fit part is long (default: a long
        recording's candidates are tried on a stretch first, :mod:`.stretch`).
    """
    say = progress or (lambda msg: None)
    if rec.t.size < MIN_SAMPLES:
        raise DiagnoseError(f"recording {rec.name}: only {rec.t.size} samples, need at least {MIN_SAMPLES}")
    t_start = time.monotonic()
    specs = _specs_for(rig, effects)
    everything = _specs_for(rig)
    noise = quantisation_rms(rig)
    engine = Engine(rig, rec, specs, noise, fit_fraction, progress=say,
                    model_specs={k: v for k, v in everything.items() if not v.structural})
    check_recording_fits_rig(rec, engine.model_for(()))
    say(f"recording {rec.name}: {rec.duration:.1f} s at {1 / rec.dt:.0f} Hz, rig {rig.name} "
        f"({MODES[engine.model_for(()).mode]}); fitting the first {100 * fit_fraction:.0f} %")
    nominal = engine.nominal()
    signals = nominal.model.signals()
    # A missing effect that the recording excites strongly leaves a large nominal residual (a 5 ms
    # input delay on a balancing run: 400x the noise); that is what the search is for.  So the
    # guard judges the best model the catalogue search found, and the nominal refit alone is
    # reported beside it (``failure_without_findings``).
    alone = guards.refit_failure(nominal, noise, engine.cut, rec.q)
    inputs = DiagnosisInputs(rec, rig, engine, nominal, everything, noise, signals,
                             localise.windows(rec.t, nominal.holdout_residual, signals, noise),
                             localise.regions(rec.t, rec.q, rec.u, nominal.holdout_residual, signals,
                                              nominal.model.mode))
    if alone:
        say(f"the nominal refit alone does not describe the recording ({alone}); searching the "
            f"catalogue before judging the fit")
    found = SearchResult()
    stage = "during the catalogue search"
    try:
        pre = None if whole else stretch.prescreen(engine, nominal, specs, say, max_findings)
        if pre is not None:
            found.stretch, found.skipped = pre, dict(pre.skipped)
            specs = {k: v for k, v in specs.items() if k not in pre.skipped}
        search(engine, nominal, specs, say, max_findings, out=found)
        stage = "after the catalogue search"
        for step in extra_steps:
            found = step(inputs, found, say)
        failure = guards.refit_failure(found.best(nominal), noise, engine.cut, rec.q) if alone else None
        if failure:
            with_what = ", ".join(c.name for c in found.findings)
            failure = (f"{failure} (with the catalogue's best effects: {with_what})" if with_what else failure)
            say(f"the nominal model could not be fitted: {failure}")
            found = dataclasses.replace(found, findings=[], ties=[])
            disc = discovery.Discovery(False, "not run: the nominal model could not be fitted", nominal)
        else:
            stage = "during the term search"
            best = found.best(nominal)
            disc = attempt("the term search", lambda: discovery.run(engine, best, rec, noise, discover, say),
                           found.failed, say)
            if disc is None:
                disc = discovery.Discovery(False, f"not run: it failed ({found.failed[-1]['reason']})", best)
    except KeyboardInterrupt:
        say(f"interrupted {stage}: keeping the findings accepted so far")
        disc = discovery.Discovery(False, f"not run: the diagnosis was interrupted {stage}", found.best(nominal))
        inputs.failure_without_findings = alone
        result = _result(inputs, found, disc, everything, t_start)
        result["complete"] = False
        result["fit"]["interrupted"] = stage
        result["fit"]["verdict"] = f"incomplete (interrupted {stage}): {result['fit']['verdict']}"
        raise DiagnosisInterrupted(_diagnosis(result, inputs, disc, everything), stage) from None
    inputs.failure, inputs.failure_without_findings = failure, alone
    result = _result(inputs, found, disc, everything, t_start)
    result["complete"] = True
    diag = _diagnosis(result, inputs, disc, everything)
    closed = closed_loop_section(rec, {"rig file": rig, "nominal (refit)": model_rig(nominal, everything),
                                       "improved": diag.improved_rig if diag.improved.effects else None}, replay)
    if closed is not None:
        result["closed_loop"] = closed["json"]
    diag.closed_loop = closed
    return diag


def _result(inputs, found, disc, specs, t_start):
    result = build_result(inputs, found, disc.score)
    discovery.attach(result, disc)
    result["fit"]["seconds"] = float(time.monotonic() - t_start)
    return result


def _diagnosis(result, inputs, disc, specs):
    e = inputs.engine
    return Diagnosis(result, inputs.rec, e.cut, inputs.nominal, disc.score, discovery.improved_rig(disc.score, specs),
                     e.weights, inputs.signals, discovery=disc)
