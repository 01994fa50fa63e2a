"""Try effects: fit each on the first 70 % of a recording, score it on the last 30 %.

For every candidate the nominal parameters are refit *together with* the
effect (so an effect only counts for what a nominal refit cannot absorb),
starting from the best point of the effect's coarse grid (:mod:`.catalogue`).
Evidence, all relative to a reference fit (the nominal refit, or the model
with the findings accepted so far):

* ``heldout_improvement``: fraction by which the weighted squared prediction
  error on the held-out part falls (parameters fixed from the fit part; only
  the shooting segments' initial states are estimated there);
* ``heldout_t``: paired t statistic of that gain over ~1 s blocks;
* ``heldout_lr``: held-out log-likelihood ratio ``n_eff ln(SS_ref / SS)``
  with the held-out residual's effective sample count (an effect that shows
  only after a few events, e.g. voltage steps, gains in few blocks: its
  block t is low but its likelihood ratio is not);
* ``fit_improvement``, ``delta_aic``, ``delta_bic``: on the fit part, with the
  sample count replaced by the effective count ``n / tau`` (``tau`` the
  integrated autocorrelation time of the candidate's residual; residuals are
  not white);
* ``residual_correlation``: correlation of the reference residual with the
  change the effect makes to the prediction (its signature in this recording);
* parameters with standard errors from the Jacobian, inflated for the residual's correlation
  (:meth:`Engine.stderr_inflation`).
"""
import dataclasses
import math
from dataclasses import dataclass, field, replace

import numpy as np

from .catalogue import Context
from .model import FitModel
from .refit import segment_length, stride_for
from .shooting import ShootingProblem, estimate_states


#: The held-out part is simulated from this long [s] before the split (at least one segment).
HOLDOUT_MARGIN_S = 1.0
#: LM steps every start of a multi-start fit gets before the cheapest go on (:meth:`Engine.fit`).
SCREEN_ITER = 3
#: Starts fitted on after the screen: the cheapest alone lost the belt of the open-loop suite's
#: belt + pendulum-friction pair, whose basin was the second cheapest after SCREEN_ITER steps.
SCREEN_KEEP = 2
#: Relative fall of the fit-part cost a neighbouring discrete value must bring to be taken.
PROFILE_RTOL = 1e-6


@dataclass
class Score:
    """A fitted model and its scores."""

    effects: tuple
    values: dict
    stderr: dict
    train_cost: float
    train_n: int
    train_residual: np.ndarray   # (n_train, 2)
    holdout_residual: np.ndarray  # (n_all, 2), states re-estimated with parameters fixed
    holdout_cost: float
    holdout_blocks: np.ndarray
    states: np.ndarray
    model: object = None
    evidence: dict = field(default_factory=dict)
    cov: np.ndarray = None   # covariance of the fitted parameters ``cov_names`` (Jacobian, not inflated)
    cov_names: tuple = ()
    jac: object = None             # weighted Jacobian at the solution (.intervals)


def autocorrelation_time(r, max_lag=None):
    """Integrated autocorrelation time [samples] of a residual (summed to the first zero crossing)."""
    r = np.asarray(r, dtype=float) - np.mean(r)
    n = r.size
    if n < 4 or not np.any(r):
        return 1.0
    f = np.fft.rfft(r, 2 * n)
    ac = np.fft.irfft(f * np.conj(f))[:n]
    ac = ac / ac[0]
    max_lag = max_lag or n // 4
    neg = np.nonzero(ac[:max_lag] <= 0)[0]
    end = neg[0] if neg.size else max_lag
    return float(max(1.0, 1.0 + 2.0 * np.sum(ac[1:end])))


def autocorrelation(r, lags):
    """Normalised autocorrelation of ``r`` at integer ``lags``."""
    r = np.asarray(r, dtype=float) - np.mean(r)
    n = r.size
    f = np.fft.rfft(r, 2 * n)
    ac = np.fft.irfft(f * np.conj(f))[:n]
    return ac[np.asarray(lags)] / ac[0] if ac[0] > 0 else np.zeros(len(lags))


class Engine:
    """Fits and scores models on one recording (see module docstring).

    Parameters
    ----------
    rig : Rig
    rec : Recording
        The whole recording; the first ``fit_fraction`` is fitted.
    specs : dict name -> EffectSpec
        Effects that may be tried.
    """

    def __init__(self, rig, rec, specs, noise_rms, fit_fraction=0.7, progress=None, model_specs=None):
        self.rig, self.rec = rig, rec
        # Every non-structural effect is in the one compiled model, tried or not, so the
        # numba compile (seconds) is shared by all diagnoses in a process.
        self.specs = dict(model_specs or {})
        self.specs.update(specs)
        self.tried = dict(specs)
        self.noise_rms = np.asarray(noise_rms, dtype=float)
        self.cut = int(round(rec.t.size * fit_fraction))
        self.train = rec.slice(0, self.cut, " [fit]")
        self.progress = progress or (lambda msg: None)
        self._models = {}
        self.weights = None
        #: Nominal parameters the nominal refit held at the rig value ({name: reason}).
        self.held = {}

    # --- models ---------------------------------------------------------------------
    def model_for(self, effects):
        """The shared model containing every effect (structural ones only when asked)."""
        structural = tuple(sorted(e for e in effects if self.specs[e].structural))
        if structural not in self._models:
            terms = []
            for name, spec in self.specs.items():
                if spec.structural and name not in structural:
                    continue
                params = dict(spec.neutral) if not spec.structural else None
                if params is None:  # structural: start from its first grid point
                    ctx = Context(None, self.train, None, None)
                    params = dict(self._first_grid_point(spec, ctx))
                from ..terms import term_class
                terms.append(term_class(name)(**params))
            model = FitModel(self.rig, terms)
            model.add_nominal_params()
            for name in self.specs:
                if not self.specs[name].structural or name in structural:
                    for key in model.terms[model.term_index(name)].param_names:
                        model.add_term_param(name, key, 1.0)
                        if not self.specs[name].structural:
                            model.free[f"{name}.{key}"].nominal = self.specs[name].neutral.get(
                                key, model.terms[model.term_index(name)].params[key])
            self._models[structural] = model
        return self._models[structural]

    def _first_grid_point(self, spec, ctx):
        model = self._models.get(())
        ctx = Context(model, self.train, np.zeros((self.train.t.size, 2)), self.weights)
        return spec.grid(ctx)[0]

    def translate(self, values, src, dst):
        """Values of ``src`` model expressed for ``dst`` (same deviations from nominal)."""
        out = {}
        for key, p in dst.free.items():
            if key in values and key in src.free:
                out[key] = p.nominal + (values[key] - src.free[key].nominal)
            else:
                out[key] = p.nominal
        return out

    def _states_for(self, states, model):
        n = model.plant.n_states
        if states.shape[1] == n:
            return states
        if n == 6:
            return np.concatenate([states, states[:, [0, 2]]], axis=1)
        return states[:, :4]

    def problem(self, model, rec=None, cut=None):
        rec = self.train if rec is None else rec
        return ShootingProblem(model, rec, self.weights, self.segment_s(), stride_for(rec), cut=cut)

    def segment_s(self):
        """One shooting segment length [s] for every model of this recording: the nominal model's.

        A candidate term can move the upright pole (a pivot spring does), and with it the
        balancing rule's length; the segment states every fit starts from must keep one layout.
        """
        if getattr(self, "_segment_s", None) is None:
            self._segment_s = segment_length(self.model_for(()), self.rec)
        return self._segment_s

    # --- fits -------------------------------------------------------------------------------
    def nominal(self):
        """Nominal refit scored on the held-out part; refitted once if it shows pushes (kicks.py).

        The pushes found are kept in ``self.rec.meta["kicks"]`` (times [s]):
        every later fit starts a shooting segment there.
        """
        score = self._nominal()
        if "kicks" in self.rec.meta:
            return score
        from .kicks import merge_jumps, rate_jumps
        # Windows over a segment boundary are blind (each segment starts afresh): the residual
        # of segments shifted by half a segment sees what those windows miss.
        bounds = self.problem(score.model, self.rec, cut=self.cut).bounds
        jumps = rate_jumps(self.rec.t, score.holdout_residual[:, 1], bounds[1:-1])
        half = ShootingProblem(score.model, self.rec, self.weights, self.segment_s(), stride_for(self.rec),
                               cut=self.cut, half_phase=True)
        shifted = half.fit(score.values, [], max_nfev=8).residual
        jumps = merge_jumps(jumps, rate_jumps(self.rec.t, shifted[:, 1], half.bounds[1:-1]), self.rec.dt)
        self.rec = replace(self.rec, meta={**self.rec.meta, "kicks": tuple(t for t, _ in jumps),
                                           "kick_sizes": tuple(j for _, j in jumps)})
        if not jumps:
            return score
        self.progress(f"{len(jumps)} push(es) of the pendulum (rate jumps of "
                      f"{min(abs(j) for _, j in jumps):.2g} .. {max(abs(j) for _, j in jumps):.2g} rad/s): "
                      "a shooting segment starts at each; nominal refit again")
        self.train = self.rec.slice(0, self.cut, " [fit]")
        self.held = {}
        return self._nominal()

    def _nominal(self):
        from .refit import refit_nominal
        model = self.model_for(())
        names = self.nominal_names(model)
        sub = {k: model.free[k] for k in names}
        saved = model.free
        model.free = sub
        try:
            fit, self.weights = refit_nominal(model, self.train, self.noise_rms, progress=self.progress)
            self.held = dict(fit.held or {})
        finally:
            model.free = saved
        values = {**model.nominal_values(), **fit.values}
        return self._finish((), model, values, fit, whole=True)

    def nominal_names(self, model):
        return [k for k in model.free if "." in k and k.split(".")[0] in ("actuator", "cart", "pendulum")
                and k not in self.held]

    def refit_without(self, score, names, max_iter=12):
        """Refit ``score``'s model without the effects ``names``, their parameters put back to neutral.

        Every non-structural effect lives in the one shared model (:meth:`model_for`), so
        leaving a name out of ``effects`` alone would keep its fitted size, held.
        """
        values = dict(score.values)
        for name in names:
            for key in score.model.terms[score.model.term_index(name)].param_names:
                full = f"{name}.{key}"
                if full in score.model.free:
                    values[full] = score.model.free[full].nominal  # the neutral value (model_for)
        start = dataclasses.replace(score, values=values)
        return self.fit(tuple(e for e in score.effects if e not in names), start, max_iter=max_iter)

    def fit(self, effects, start, grid_effect=None, max_iter=12, warm=None):
        """Fit the nominal parameters plus ``effects``, starting from Score ``start``.

        ``grid_effect`` (one of ``effects``) gets its starting point from its grid, or from
        its fitted values in Score ``warm`` (a fit of it alone, whose grid already chose).
        With several start groups every start is fitted for :data:`SCREEN_ITER` steps
        and the :data:`SCREEN_KEEP` cheapest are fitted on (an effect with discrete
        parameters: every start to the end, each then profiled).
        """
        model = self.model_for(effects)
        values = self.translate(start.values, start.model, model)
        states = self._states_for(start.states, model)
        prob = self.problem(model)
        names = self.nominal_names(model)
        for e in effects:
            if e != grid_effect:
                names += self.fitted_names(e, model, values)
        if grid_effect is None:
            fit = prob.fit(values, names, states=states, max_nfev=max_iter)
            return self._finish(tuple(effects), model, {**values, **fit.values}, fit)
        spec = self.specs[grid_effect]
        ctx = Context(model, self.train, start.train_residual, self.weights)
        grid = spec.grid(ctx)
        # Start cost of every grid point; the best one (or the best of each start group).
        best = {}
        if warm is not None:
            term = warm.model.terms[warm.model.term_index(grid_effect)]
            grid = [{k: warm.values[f"{grid_effect}.{k}"] for k in term.param_names}]
        for point in grid:
            trial = dict(values)
            trial.update({f"{grid_effect}.{k}": v for k, v in point.items()})
            r = prob._residual_vector(trial, states)
            cost = float(r @ r)
            label = spec.start_groups(point) if spec.start_groups else None
            if np.isfinite(cost) and (label not in best or cost < best[label][1]):
                best[label] = (point, cost)
        starts = [p for p, _ in best.values()] or [grid[0]]
        result = None

        def scaled(point):
            for key, (scale, lo, hi) in spec.scale(ctx, point).items():
                p = model.free[f"{grid_effect}.{key}"]
                p.scale, p.lower, p.upper = scale, lo, hi
            trial = dict(values)
            trial.update({f"{grid_effect}.{k}": v for k, v in point.items()})
            return trial, names + self.fitted_names(grid_effect, model, trial)

        screened = {}
        if len(starts) > 1 and not spec.fixed and max_iter > SCREEN_ITER:
            # Successive halving: the start groups are basins of the cost (a delay of a few
            # samples or of many); a few steps tell which one the data are in.
            for j, point in enumerate(starts):
                trial, pnames = scaled(point)
                screened[j] = prob.fit(trial, pnames, states=states, max_nfev=SCREEN_ITER, screen=True)
            keep = sorted(screened, key=lambda j: screened[j].cost)[:SCREEN_KEEP]
            starts = [starts[j] for j in keep]
            screened = {i: screened[j] for i, j in enumerate(keep)}
        for j, point in enumerate(starts):
            trial, pnames = scaled(point)
            if j in screened:
                first = screened[j]
                fit = prob.fit({**trial, **first.values}, pnames, states=first.states,
                               max_nfev=max_iter - SCREEN_ITER)
            else:
                fit = prob.fit(trial, pnames, states=states, max_nfev=max_iter)
            trial = {**trial, **fit.values}
            if spec.fixed:
                trial, fit = self._profile_fixed(prob, grid_effect, trial, fit, pnames, grid, max_iter)
            if result is None or fit.cost < result[1].cost:
                result = (trial, fit, point)
        values, fit, point = result
        # The parameters' scales and bounds of the kept start (the stderr used them).
        for key, (scale, lo, hi) in spec.scale(ctx, point).items():
            p = model.free[f"{grid_effect}.{key}"]
            p.scale, p.lower, p.upper = scale, lo, hi
        return self._finish(tuple(effects), model, values, fit)

    def fitted_names(self, effect, model, values):
        """Free-parameter names of ``effect`` a fit moves at ``values``.

        Not its discrete (``fixed``) or ``held`` parameters, and for a sparse
        effect not the parameters at 0 (events that do not happen).
        """
        spec = self.specs[effect]
        out = []
        for key in model.terms[model.term_index(effect)].param_names:
            full = f"{effect}.{key}"
            if key in spec.fixed or key in spec.held or (spec.sparse and values.get(full, 0.0) == 0.0):
                continue
            out.append(full)
        return out

    def _profile_fixed(self, prob, effect, values, fit, names, grid, max_iter):
        """Step the effect's discrete parameters (held fixed in the fit) to neighbouring grid values.

        The grid picks a count (e.g. slipping reversals) at the reference
        model's states, which have partly absorbed the effect; after the
        continuous parameters are fitted, the neighbouring counts are refit
        and the one with the lowest fit-part cost is kept (walking on while
        the cost falls).
        """
        for key in self.specs[effect].fixed:
            full = f"{effect}.{key}"
            allowed = sorted({float(p[key]) for p in grid})
            tried = {float(values[full])}
            for direction in (-1, 1):
                while float(values[full]) in allowed:
                    j = allowed.index(float(values[full])) + direction
                    if not 0 <= j < len(allowed) or allowed[j] in tried:
                        break
                    tried.add(allowed[j])
                    trial = dict(values)
                    trial[full] = allowed[j]
                    other = prob.fit(trial, names, states=fit.states, max_nfev=max_iter)
                    # A real improvement, not rounding: a count that changes nothing (a slip
                    # count with the uniform size held at 0) "won" by 1e-8 and was reported.
                    if not other.cost < fit.cost * (1.0 - PROFILE_RTOL):
                        break
                    values, fit = {**trial, **other.values}, other
        return values, fit

    def _finish(self, effects, model, values, fit, whole=False):
        hold = self.holdout(model, values, fit, effects=effects, whole=whole)
        w = self.weights
        r = hold[self.cut:]
        ss = (r[:, 0] * w[0]) ** 2 * (0 in model.signals()) + (r[:, 1] * w[1]) ** 2 * (1 in model.signals())
        nblocks = max(4, int(round((self.rec.t[-1] - self.rec.t[self.cut]) / 1.0)))
        blocks = np.array([b.sum() for b in np.array_split(ss, nblocks)])
        stderr = dict(fit.stderr)
        return Score(effects, values, stderr, fit.cost, fit.n_res, fit.residual, hold, float(ss.sum()),
                     blocks, fit.states, model, cov=fit.cov, cov_names=fit.cov_names,
                     jac=fit.jac)

    def holdout(self, model, values, fit, max_iter=8, effects=(), whole=False):
        """Residual on the whole recording with parameters fixed and segment states estimated.

        The held-out part is simulated on its own, from :data:`HOLDOUT_MARGIN_S` before
        the split (so a delayed input and the first held-out state have settled), its
        segment states estimated from the smoothed data and refined; the fit part's rows are
        the fit's own residual (its states are already optimal for these parameters).  A
        states-only refit of the whole recording cost twice as much for the same held-out
        error (within 2 %); ``whole`` still does it for the fit part's rows (the nominal refit: the
        windows and pushes are looked for there).  An effect that counts cart reversals from
        the recording's start (encoder slips) is scored on the whole recording.
        An effect made of events (``spec.holdout_events``, e.g. encoder slips)
        cannot predict the held-out part's events from the fit part's: like the
        segment states, their sizes are estimated there (found by the same rule
        as in the fit part), everything else stays fixed.
        """
        n = self.rec.t.size
        margin = max(1, int(round(max(self.segment_s(), HOLDOUT_MARGIN_S) / self.rec.dt)))
        # An effect counted from the recording's start (the uniform slip form: the first
        # ``events`` cart reversals) needs the whole recording simulated.
        counted = any(e in self.specs and "cart_reversals" in self.specs[e].needs for e in effects)
        start = 0 if counted else max(0, self.cut - margin)
        sub = self.rec.slice(start, n)
        stride = stride_for(self.rec)
        prob = ShootingProblem(model, sub, self.weights, self.segment_s(), stride, cut=self.cut - start)
        states = self._seeded(prob, values, fit) if start == 0 else prob.initial_states(values)
        held = prob.fit(values, [], states=states, max_nfev=max_iter)
        for e in effects:
            hook = self.specs[e].holdout_events
            if hook is None:
                continue
            extra = hook(Context(model, sub, held.residual, self.weights), values, e,
                         float(self.rec.t[self.cut]))
            if not extra:
                continue
            names = []
            for key, (value, scale) in extra.items():
                if scale is not None:
                    p = model.free[key]
                    p.scale, p.lower, p.upper = scale, -math.inf, math.inf
                    names.append(key)
            trial = {**values, **{k: v for k, (v, _) in extra.items()}}
            held = prob.fit(trial, names, states=held.states, max_nfev=max_iter)
        out = np.empty_like(self.rec.q)
        out[self.cut:] = held.residual[self.cut - start:]
        if whole and start == 0:
            out[:self.cut] = held.residual[:self.cut]
        elif whole:
            full = ShootingProblem(model, self.rec, self.weights, self.segment_s(), stride, cut=self.cut)
            states = self._seeded(full, values, fit)
            out[:self.cut] = full.fit(values, [], states=states, max_nfev=max_iter).residual[:self.cut]
        else:
            out[:self.cut] = fit.residual[:self.cut]
        return out

    def _seeded(self, prob, values, fit):
        """Segment states of whole-recording ``prob``: the fit's before the split, the smoothed data's after."""
        states = prob.initial_states(values)
        k = min(int(np.searchsorted(prob.bounds, self.cut)), fit.states.shape[0])
        states[:k] = fit.states[:k] if fit.states.shape[1] == states.shape[1] else states[:k]
        return states

    # --- evidence ----------------------------------------------------------------------------
    def stderr_inflation(self, score):
        """Factor on the Jacobian standard errors for the residual's correlation.

        The fit uses every ``stride``-th sample; its Jacobian errors assume those
        are independent.  With ``tau`` the residual's integrated autocorrelation
        time at the full rate, one strided sample is worth ``min(1, stride / tau)``
        independent ones, so the errors grow by ``sqrt(max(1, tau / stride))``
        (multiplying by ``sqrt(tau)`` alone counted the stride twice and made the
        stated intervals ``sqrt(stride)`` too wide).
        """
        sig = score.model.signals()
        tau = float(np.mean([autocorrelation_time(score.train_residual[:, s]) for s in sig]))
        return math.sqrt(max(1.0, tau / stride_for(self.train)))

    def evidence(self, cand, ref):
        """Evidence dict of ``cand`` against ``ref`` (see module docstring)."""
        w = self.weights
        sig = cand.model.signals()
        rr = np.concatenate([ref.train_residual[:, s] * w[s] for s in sig])
        rc = np.concatenate([cand.train_residual[:, s] * w[s] for s in sig])
        # Effective sample count from what the candidate leaves unexplained (the noise
        # process under that model); the reference residual's own correlation is mostly
        # the missing physics and would deflate n for exactly the right candidate.
        tau = float(np.mean([autocorrelation_time(cand.train_residual[:, s]) for s in sig]))
        n_full = self.train.t.size * len(sig)
        n_eff = max(2.0, n_full / tau)
        # Parameters the candidate fitted beyond the reference's (held and sparse ones do not count).
        k = sum(1 for key in cand.cov_names if key.split(".")[0] in cand.effects) \
            - sum(1 for key in ref.cov_names if key.split(".")[0] in ref.effects)
        ratio = max(cand.train_cost, 1e-300) / max(ref.train_cost, 1e-300)
        d_ll = -n_eff * math.log(ratio)
        sig_change = rr - rc
        corr = float(np.corrcoef(rr, sig_change)[0, 1]) if np.std(sig_change) > 0 and np.std(rr) > 0 else 0.0
        # Held-out likelihood ratio with the held-out residual's effective sample count.
        hold_c = cand.holdout_residual[self.cut:]
        tau_h = float(np.mean([autocorrelation_time(hold_c[:, s]) for s in sig]))
        n_eff_h = max(2.0, hold_c.shape[0] * len(sig) / tau_h)
        lr_h = n_eff_h * math.log(max(ref.holdout_cost, 1e-300) / max(cand.holdout_cost, 1e-300))
        d = ref.holdout_blocks - cand.holdout_blocks
        t_stat = float(np.mean(d) / (np.std(d, ddof=1) / math.sqrt(d.size))) if np.std(d) > 0 else 0.0
        inflate = self.stderr_inflation(cand)
        new_effect = [e for e in cand.effects if e not in ref.effects]
        zmin = math.inf
        params, stderr = {}, {}
        for e in new_effect:
            spec = self.specs[e]
            term = cand.model.terms[cand.model.term_index(e)]
            p_e, se_e = {}, {}
            for key in term.param_names:
                full = f"{e}.{key}"
                p_e[key] = float(cand.values[full])
                if full in cand.stderr:
                    se = cand.stderr[full] * inflate
                    se_e[key] = float(se)
                    if se > 0:
                        zmin = min(zmin, abs(p_e[key]) / se)
            if spec.describe is not None:
                p_e, se_e, _ = spec.describe(p_e, se_e, term.units)
            params.update(p_e)
            stderr.update(se_e)
        return {
            "heldout_improvement": float(1.0 - cand.holdout_cost / max(ref.holdout_cost, 1e-300)),
            "heldout_t": t_stat,
            "heldout_lr": float(lr_h),
            "fit_improvement": float(1.0 - ratio),
            "delta_aic": float(d_ll - 2 * k),
            "delta_bic": float(d_ll - k * math.log(n_eff)),
            "residual_correlation": corr,
            "effective_samples": float(n_eff),
            "parameter_z": float(zmin) if math.isfinite(zmin) else 1e9,
            "_params": params,
            "_stderr": stderr,
        }
