"""Multiple-shooting prediction error of a :class:`~.model.FitModel` on a recording.

The recording is cut into segments of ``segment_s`` seconds.  Each segment is
simulated from its own initial state (free, estimated from the data) with the
recorded input, so an unstable or chaotic pendulum never has to be followed
open-loop for longer than one segment.  Soft continuity residuals (segment
``j``'s end state minus segment ``j+1``'s initial state, weighted like
``continuity_weight`` samples) tie the segments together, so slow effects
(decay of a free swing over many periods) still count.

Residuals are in units of each signal's weight ``1 / sigma`` and taken every
``stride`` samples; the Jacobian is formed by forward differences with all
segments' same state component perturbed at once (their rows do not overlap;
the continuity rows' dependence on the next segment is the exact ``-1``).
"""
import math
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.signal import savgol_filter

from .errors import DiagnoseError
from .lm import levenberg_marquardt
from .spd import factor_spd


@dataclass
class ShootingFit:
    """Result of :meth:`ShootingProblem.fit`."""

    values: dict          # fitted free parameters
    states: np.ndarray    # (n_seg, 4) initial states
    residual: np.ndarray  # (n, 2) measured minus predicted [x m, theta rad] (whole recording)
    cost: float           # sum of squared weighted sample residuals (continuity excluded)
    n_res: int            # number of weighted sample residuals
    stderr: dict          # 1-sigma of the free parameters, from the Jacobian
    nfev: int
    jac: np.ndarray = None  # weighted Jacobian at the solution (scaled units)
    cov: np.ndarray = None  # covariance of the free parameters (order of ``values``' fitted names)
    cov_names: tuple = ()
    held: dict = None       # nominal parameters held at the rig value {name: reason} (nominal refit)


#: Which measured signal (0 = x, 1 = theta) each state component belongs to, and
#: whether it is a rate: [x, theta, x', theta', x_motor, x_motor'].
STATE_SIGNAL = (0, 1, 0, 1, 0, 0)
STATE_IS_RATE = (False, False, True, True, False, True)


def estimate_states(rec, model, offset=0.0, window_s=0.06):
    """States ``(n, n_states)`` from the measured positions: Savitzky-Golay position and rate.

    A compliant drive's motor side starts relaxed (``x_motor = x``).
    """
    n = rec.t.size
    win = max(7, int(round(window_s / rec.dt)) | 1)
    win = min(win, (n - 1) | 1 if (n - 1) % 2 else n - 2)
    q = rec.q.copy()
    q[:, 1] -= offset
    s = np.zeros((n, model.plant.n_states))
    for j in range(2):
        s[:, j] = savgol_filter(q[:, j], win, 3)
        s[:, j + 2] = savgol_filter(q[:, j], win, 3, deriv=1, delta=rec.dt)
    if s.shape[1] == 6:
        s[:, 4], s[:, 5] = s[:, 0], s[:, 2]
    if model.mode == 1:
        s[:, 0], s[:, 2] = 0.0, 0.0
    if model.mode == 2:
        s[:, 1], s[:, 3] = 0.0, 0.0
    return s


class ShootingProblem:
    """Multiple-shooting least squares for ``model`` on ``rec``.

    Parameters
    ----------
    model : FitModel
    rec : Recording
    weights : sequence of 2 floats
        ``1 / sigma`` of [x, theta] residuals [1/m, 1/rad].
    segment_s : float
        Segment length [s].
    half_phase : bool
        Put the boundaries half-way between the regular ones (the ends and
        ``cut`` stay).
    stride : int
        Use every ``stride``-th sample in the residual.
    continuity_weight : float
        Weight of a continuity gap, in equivalent samples.
    """

    def __init__(self, model, rec, weights, segment_s=2.0, stride=5, continuity_weight=10.0, cut=None,
                 half_phase=False):
        self.model, self.rec = model, rec
        self.weights = np.asarray(weights, dtype=float)
        n = rec.t.size
        if cut is None:
            self.bounds = _bounds(0, n - 1, rec.dt, segment_s)
        else:  # a segment boundary exactly at the fit / held-out split
            self.bounds = np.concatenate([_bounds(0, cut, rec.dt, segment_s)[:-1],
                                          _bounds(cut, n - 1, rec.dt, segment_s)])
        if half_phase:  # boundaries half-way between the regular ones (kicks.py looks at both)
            b = self.bounds
            keep = {int(b[0]), int(b[-1])} | ({int(cut)} if cut is not None else set())
            self.bounds = np.array(sorted(keep | set(((b[:-1] + b[1:]) // 2).tolist())), dtype=np.int64)
        # Pushes (kicks.py): a segment starts at each, its rates not tied to the one before.
        self.bounds, free = _with_kicks(self.bounds, rec, cut, segment_s)
        self._gap_scale = np.ones((self.bounds.size - 2 if self.bounds.size > 1 else 0, 6))
        self._gap_scale[free, 2] = self._gap_scale[free, 3] = 0.0
        self.stride = max(1, int(stride))
        self.signals = model.signals()
        self.dims = model.state_dims()
        self.max_step = rec.dt * 1.0001
        self.cw = math.sqrt(continuity_weight)
        # Velocity gaps are weighted like position gaps times a typical time scale.
        self.tscale = self._time_scale()
        self.sample_idx = [np.arange(a, b, self.stride) for a, b in zip(self.bounds[:-1], self.bounds[1:])]
        self.sample_idx[-1] = np.append(self.sample_idx[-1], n - 1) if self.sample_idx[-1][-1] != n - 1 \
            else self.sample_idx[-1]
        self._derive_rows()

    def _derive_rows(self):
        """The fitted sample rows and the continuity rows' weights, from the segments (after any change)."""
        self._all_idx = np.concatenate(self.sample_idx)
        dims = list(self.dims)
        self._gap_row_weight = (np.array([self._gap_weight(d) for d in dims])[None, :]
                                * self._gap_scale[:, dims])

    @property
    def n_segments(self):
        return self.bounds.size - 1

    def _time_scale(self):
        core = self.model.plant.core
        if self.model.mode != 2:
            m, l, J, g = core[1], core[2], core[3], core[4]
            return math.sqrt(J / (m * g * l))
        return 0.1

    # --- simulation -------------------------------------------------------------
    def simulate(self, values, states):
        """Trajectory ``(n, 4)`` stitched from segments and segment end states ``(n_seg, 4)``."""
        params, core, offset, transforms = self.model.arrays(values)
        t = self.rec.t
        u = self.model.input_for(t, self.rec.u.copy(), transforms)
        traj, ends = self.model.plant._run_segments(np.ascontiguousarray(states, dtype=float), t,
                                                    np.ascontiguousarray(u, dtype=float), self.bounds,
                                                    params, core, self.max_step)
        return traj, ends, offset, transforms

    def predict(self, values, states):
        """Predicted measurement ``(n, 2)``."""
        traj, _, offset, transforms = self.simulate(values, states)
        return self.model.measure(self.rec.t, traj, offset, transforms)

    def _residual_vector(self, values, states, motion=None):
        """Weighted residual; ``motion`` ``(traj, ends)`` of these ``values`` and ``states``, when known."""
        return self._residual_and_motion(values, states, motion)[0]

    def _residual_and_motion(self, values, states, motion=None):
        if motion is None:
            traj, ends, offset, transforms = self.simulate(values, states)
        else:
            traj, ends = motion
            _, _, offset, transforms = self.model.arrays(values)
        y = self.model.measure(self.rec.t, traj, offset, transforms)
        idx = self._all_idx
        parts = [(self.rec.q[idx, s] - y[idx, s]) * self.weights[s] for s in self.signals]
        dims = list(self.dims)
        # Rows (segment j, dim d) in that order: segment j's end minus segment j+1's start.
        gaps = (ends[:-1, dims] - states[1:, dims]) * self._gap_row_weight
        return np.concatenate(parts + [gaps.ravel()]), (traj, ends)

    # --- packing ------------------------------------------------------------------
    def _state_scale(self):
        return np.array([1.0 / self.weights[STATE_SIGNAL[d]] / (self.tscale if STATE_IS_RATE[d] else 1.0)
                         for d in range(6)])

    def pack(self, values, states, names):
        sc = self._state_scale()
        g = [(values[k] - self.model.free[k].nominal) / self.model.free[k].scale for k in names]
        s = [states[j, d] / sc[d] for j in range(self.n_segments) for d in self.dims]
        return np.array(g + s, dtype=float)

    def unpack(self, z, names, base_values, base_states):
        values = dict(base_values)
        for i, k in enumerate(names):
            p = self.model.free[k]
            values[k] = p.nominal + z[i] * p.scale
        states = base_states.copy()
        sc = self._state_scale()
        zs = z[len(names):]
        if zs.size:
            states[:, list(self.dims)] = zs.reshape(self.n_segments, len(self.dims)) * sc[list(self.dims)]
        return values, states

    def initial_states(self, values):
        """Segment initial states from the smoothed data (true coordinates)."""
        s = estimate_states(self.rec, self.model, values.get("pendulum.encoder_offset", 0.0))
        return s[self.bounds[:-1]].copy()

    # --- fitting ----------------------------------------------------------------------
    def fit(self, values, names, states=None, fit_states=True, max_nfev=15, ftol=1e-7, screen=False):
        """Least-squares fit of the free parameters ``names`` (and the segment states).

        Returns a :class:`ShootingFit`.  ``screen``: a trial fit that is only compared
        by cost (or continued): no Jacobian at the end point, no standard errors.
        """
        names = list(names)
        states = self.initial_states(values) if states is None else np.asarray(states, dtype=float).copy()
        base_values = dict(values)
        z0 = self.pack(values, states, names)
        ng = len(names)
        if not fit_states:
            z0 = z0[:ng]
        lo = np.full(z0.size, -np.inf)
        hi = np.full(z0.size, np.inf)
        for i, k in enumerate(names):
            p = self.model.free[k]
            lo[i] = (p.lower - p.nominal) / p.scale
            hi[i] = (p.upper - p.nominal) / p.scale
            z0[i] = min(max(z0[i], lo[i] + 1e-9 if np.isfinite(lo[i]) else z0[i]),
                        hi[i] - 1e-9 if np.isfinite(hi[i]) else z0[i])
        nd = len(self.dims)

        def full(z):
            return z if fit_states else np.concatenate([z, self.pack(base_values, states, [])])

        cache = {}

        def evaluated(z):  # (residual, motion) at z, the last point kept
            key = z.tobytes()
            if key not in cache:
                cache.clear()
                v, s = self.unpack(full(z), names, base_values, states)
                cache[key] = self._residual_and_motion(v, s)
            return cache[key]

        def fun(z):
            return evaluated(z)[0]

        def jac(z):
            # Sparse (block-arrow): parameter columns are dense; segment j's state columns
            # touch only its own sample rows and the gap rows j - 1 and j.  Built in O(rows).
            r0, motion = evaluated(z)
            h = 1e-4
            rows, cols, vals = [], [], []
            every = np.arange(r0.size)
            for i in range(ng):
                zp = z.copy()
                step = h if zp[i] + h <= hi[i] else -h
                zp[i] += step
                v, s = self.unpack(full(zp), names, base_values, states)
                # A measurement-only parameter leaves the motion as it is: measured again, not simulated.
                known = motion if self.model.measurement_only(names[i]) else None
                rows.append(every)
                cols.append(np.full(r0.size, i))
                vals.append((self._residual_vector(v, s, known) - r0) / step)
            if fit_states:
                nseg = self.n_segments
                rows_seg = self._row_segments()
                ncont = (nseg - 1) * nd
                nsamp = r0.size - ncont
                samp = np.arange(nsamp)
                seg_next = np.arange(nseg - 1)
                sc = self._state_scale()
                for di in range(nd):
                    zp = z.copy()
                    zp[ng + di::nd] += h
                    v, s = self.unpack(zp, names, base_values, states)
                    dr = (self._residual_vector(v, s) - r0) / h
                    rows.append(samp)
                    cols.append(ng + rows_seg * nd + di)
                    vals.append(dr[:nsamp])
                    if nseg > 1:
                        # Gap rows (j, d'): segment j's end (the perturbed simulation) ...
                        w_next = self._gap_weight(self.dims[di]) * sc[self.dims[di]]
                        gap_rows = nsamp + seg_next[:, None] * nd + np.arange(nd)[None, :]
                        tied = self._gap_scale[:, self.dims[di]]
                        block = dr[gap_rows].copy()
                        block[:, di] += w_next * tied  # remove the -w*h of segment j+1 from dr
                        rows.append(gap_rows.ravel())
                        cols.append(np.repeat(ng + seg_next * nd + di, nd))
                        vals.append(block.ravel())
                        # ... and segment j+1's start (coefficient -w exactly; 0 across a push).
                        rows.append(nsamp + seg_next * nd + di)
                        cols.append(ng + (seg_next + 1) * nd + di)
                        vals.append(-w_next * tied)
            J = sparse.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                                  shape=(r0.size, z.size)).tocsr()
            J.eliminate_zeros()
            return J

        res = levenberg_marquardt(fun, jac, z0, lo, hi, max_iter=max_nfev, ftol=ftol, final_jac=not screen)
        v, s = self.unpack(full(res.x), names, base_values, states)
        traj, _, offset, transforms = self.simulate(v, s)
        resid = self.rec.q - self.model.measure(self.rec.t, traj, offset, transforms)
        r = res.fun  # the residual vector at res.x
        nsamp = sum(len(i) for i in self.sample_idx) * len(self.signals)
        cost = float(np.sum(r[:nsamp] ** 2))
        if screen:
            stderr, cov = {k: math.nan for k in names}, None
        else:
            stderr, cov = self._stderr(res, names, cost, nsamp)
        return ShootingFit(v, s, resid, cost, nsamp, stderr, res.nfev, res.jac, cov, tuple(names))

    def _gap_weight(self, d):
        return self.weights[STATE_SIGNAL[d]] * (self.tscale if STATE_IS_RATE[d] else 1.0) * self.cw

    def _row_segments(self):
        per = np.concatenate([np.full(len(i), j) for j, i in enumerate(self.sample_idx)])
        return np.concatenate([per for _ in self.signals])

    def _stderr(self, res, names, cost, nsamp):
        """Standard errors ``{name: sigma}`` and the covariance (ng, ng) of the free parameters.

        The parameter block of ``(J^T J)^-1`` by the Schur complement of the
        (sparse, block-tridiagonal) state block: linear in the recording's length.
        """
        ng = len(names)
        if ng == 0:
            return {}, np.zeros((0, 0))
        J = sparse.csc_matrix(res.jac)
        dof = max(1, nsamp - J.shape[1])
        s2 = cost / dof
        H = (J.T @ J).tocsc()
        Hpp = H[:ng, :ng].toarray()
        try:
            if H.shape[0] > ng:
                Hss = H[ng:, ng:]
                Hsp = H[ng:, :ng].toarray()
                reg = 1e-12 * max(float(Hss.diagonal().max()), 1e-300)
                lu = factor_spd(Hss + reg * sparse.identity(Hss.shape[0], format="csc"))
                schur = Hpp - Hsp.T @ lu.solve(Hsp)
            else:
                schur = Hpp
            cov = np.linalg.pinv(schur) * s2
        except (np.linalg.LinAlgError, RuntimeError):
            return {k: math.inf for k in names}, np.full((ng, ng), np.inf)
        scale = np.array([self.model.free[k].scale for k in names])
        out = {}
        for i, k in enumerate(names):
            out[k] = float(math.sqrt(max(cov[i, i], 0.0)) * scale[i])
        return out, cov * np.outer(scale, scale)

    def rms(self, residual, region=None):
        """Per-signal RMS ``{"x": m, "theta": rad}`` of a residual (n, 2)."""
        r = residual if region is None else residual[region]
        names = ("x", "theta")
        return {names[s]: float(np.sqrt(np.mean(r[:, s] ** 2))) for s in self.signals}


def open_loop(score, rec, values=None):
    """Measured ``[x, theta]`` predicted by ``score``'s fitted model in one open-loop run over ``rec``.

    Starts from the fit's first shooting-segment state; every later state
    follows from the model alone (no re-anchoring to the data), as ``ipb
    simulate`` runs it.  ``values`` replaces the fitted parameter values.
    The one open-loop run shared by the report and the concealment measures.
    """
    prob = ShootingProblem(score.model, rec, np.ones(2), segment_s=4.0 * rec.duration + 1.0, stride=1)
    return prob.predict(score.values if values is None else values, np.asarray(score.states)[:1])


#: A regular segment boundary closer than this share of a segment to a push is dropped.
KICK_MERGE_SHARE = 0.3


def _with_kicks(bounds, rec, cut, segment_s):
    """``bounds`` with a boundary at each push of ``rec.meta["kicks"]`` (times [s]), and the mask
    (one entry per inner boundary) of those whose rates are free.

    A regular boundary within ``KICK_MERGE_SHARE`` of a segment of a push
    moves to it; the recording's ends and the fit / held-out ``cut`` stay,
    and a push that close to one of them frees that boundary instead.
    """
    kicks = rec.meta.get("kicks") or ()
    n = rec.t.size
    if not len(kicks) or bounds.size < 2:
        return bounds, np.zeros(max(bounds.size - 2, 0), dtype=bool)
    near = max(1, int(round(KICK_MERGE_SHARE * segment_s / rec.dt)))
    fixed = {0, n - 1} | ({int(cut)} if cut is not None else set())
    idx = sorted({int(round((tk - rec.t[0]) / rec.dt)) for tk in kicks})
    idx = [k for k in idx if 0 < k < n - 1]
    out, free = set(int(b) for b in bounds), set()
    for k in idx:
        pinned = [f for f in fixed if abs(f - k) < near]
        if pinned:
            free.add(pinned[0])
            continue
        out = {b for b in out if b in fixed or abs(b - k) >= near}
        out.add(k)
        free.add(k)
    new = np.array(sorted(out), dtype=np.int64)
    return new, np.isin(new[1:-1], sorted(free))


def _bounds(i0, i1, dt, segment_s):
    nseg = max(1, int(round((i1 - i0) * dt / segment_s)))
    return np.linspace(i0, i1, nseg + 1).round().astype(np.int64)  # the compiled integrator's index type


def check_recording_fits_rig(rec, model):
    """Reject recordings that cannot be this rig (e.g. cart moving on a fixed-cart rig)."""
    if model.mode == 1 and np.ptp(rec.q[:, 0]) > 0.01:
        raise DiagnoseError("the rig's cart is fixed but the recording's cart moves "
                            f"{np.ptp(rec.q[:, 0]):.3f} m")
