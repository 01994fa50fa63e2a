"""Fit the actuator's identifiable combinations to voltage steps, with standard errors.

The model is the rig's plant with the motor replaced by what the encoders
can see: a force ``b u_eff`` (``u_eff`` = the voltage through a dead band
``u0``), a velocity damping ``c`` added to the cart's own ``B1``, and the
moving mass ``m_cart + M_r`` (:mod:`.model_quantities`).  Each step is one
shooting segment of the diagnoser's multiple-shooting LM
(:class:`ipb_sim.diagnose.shooting.ShootingProblem`) with its own free
initial state and no continuity to the next, so re-centring moves, cut or
discarded steps never enter the fit.

The scale: ``b``, ``c`` and the mass appear only as ratios in the cart's
own motion (``M x'' = b u - c x'``).  What fixes their size is the hanging
pendulum, whose reaction force ``m l theta''`` is known from the rig's
pendulum: with the pendulum removed the fit holds the moving mass at the
rig's value and says so (``scale_from``), and the no-load current with Ra
(:mod:`.split`) restores the scale.
"""
import math

import numpy as np

from ipb_msgs.rig import rig_from_dict

from ..diagnose.data import Recording
from ..diagnose.model import FitModel
from ..diagnose.shooting import ShootingProblem
from .errors import IdentifyError
from .model_quantities import combinations, derived

#: Fitted names -> combination names.
NAMES = {"actuator.gain": "b", "cart.viscous_friction": "c_total", "cart.moving_mass": "M",
         "voltage_deadzone.threshold": "u0"}


def force_rig(rig, pendulum=True, deadband=0.1):
    """The rig with the motor as ``gain`` x volts, its damping on the cart, its inertia in the cart's mass."""
    q = combinations(rig)
    d = rig.to_dict()
    d["actuator"] = {"type": "force", "gain": q["b"], "input_limit": rig.voltage_limit}
    d["cart"]["viscous_friction"] = q["c"] + rig.cart["viscous_friction"]
    d["cart"]["mass"] = rig.cart["mass"] + q["M_r"]
    d["effects"] = [{"name": "voltage_deadzone", "threshold": float(deadband)}]
    if not pendulum:
        d.pop("pendulum", None)
    return rig_from_dict(d, source=f"{rig.name} (force model)")


class _StepShooting(ShootingProblem):
    """One shooting segment per step, no continuity between them (the steps are not adjacent)."""

    def __init__(self, model, rec, weights, bounds, stride):
        super().__init__(model, rec, weights, segment_s=rec.duration + 1.0, stride=stride)
        self.bounds = np.asarray(bounds, dtype=np.int64)
        self._gap_scale = np.zeros((self.bounds.size - 2, 6))
        self.sample_idx = [np.arange(a, b, self.stride) for a, b in zip(self.bounds[:-1], self.bounds[1:])]
        self.sample_idx[-1] = np.append(self.sample_idx[-1], rec.t.size - 1)
        self._derive_rows()


def stacked(steps, dt):
    """One uniform :class:`Recording` of the steps back to back, and the segment bounds."""
    q = np.concatenate([np.stack([s.x, s.theta], axis=1) for s in steps])
    u = np.concatenate([s.u for s in steps])
    bounds = np.concatenate([[0], np.cumsum([s.x.size for s in steps])])
    bounds[-1] -= 1
    t = np.arange(q.shape[0]) * dt
    return Recording(t, q, u, "identification steps"), bounds


def _initial_states(steps, dims):
    out = np.zeros((len(steps), 6))
    for j, s in enumerate(steps):
        k = min(8, s.x.size - 1)
        tt = np.arange(k + 1) * s.dt
        out[j, 0], out[j, 1] = s.x[0], s.theta[0]
        out[j, 2] = np.polyfit(tt, s.x[:k + 1], 1)[0]
        out[j, 3] = np.polyfit(tt, s.theta[:k + 1], 1)[0]
    return out[:, :4] if max(dims) < 4 else out


class MotorFit:
    """Estimator of ``b``, ``c``, ``M_r``, ``u0`` from voltage steps (sklearn style: :meth:`fit` returns self).

    Parameters
    ----------
    rig : Rig
        The rig file: its cart mass, pendulum and ``B1`` are taken as known.
    stride : int
        Residual every ``stride``-th sample.
    max_nfev : int
        LM iterations per pass.
    """

    def __init__(self, rig, stride=4, max_nfev=25):
        self.rig, self.stride, self.max_nfev = rig, int(stride), int(max_nfev)

    def fit(self, steps, pendulum=True, deadband_guess=0.1):
        """Fit to ``steps`` (list of :class:`~.steps.Step`); sets ``values_``, ``stderr_``, ``cov_``."""
        if not steps:
            raise IdentifyError("no usable steps to fit")
        dt = steps[0].dt
        rec, bounds = stacked(steps, dt)
        model = FitModel(force_rig(self.rig, pendulum, deadband_guess))
        model.add_nominal_params()
        for key in ("pendulum.pivot_inertia", "pendulum.viscous_friction"):
            model.free.pop(key, None)  # the pendulum is the known reference, not fitted here
        model.add_term_param("voltage_deadzone", "threshold", 0.05, 0.0)
        names = list(model.free)
        self.scale_from = "pendulum reaction" if "cart.moving_mass" in names else "rig's moving mass (held)"
        weights = np.array([1.0 / 2e-5, 1.0 / 2e-3])
        states = _initial_states(steps, model.state_dims())
        values = model.nominal_values()
        for _pass in range(2):  # second pass: weights from the residual so the errors are in its units
            prob = _StepShooting(model, rec, weights, bounds, self.stride)
            fit = prob.fit(values, names, states=states, max_nfev=self.max_nfev)
            values, states = fit.values, fit.states
            rms = np.sqrt(np.mean(fit.residual ** 2, axis=0))
            weights = 1.0 / np.maximum(rms, [1e-7, 1e-5])
        self.model_, self.fit_, self.rec_, self.bounds_ = model, fit, rec, bounds
        self.values_ = dict(fit.values)
        self.stderr_ = dict(fit.stderr)
        self.cov_, self.cov_names_ = fit.cov, fit.cov_names
        self.residual_rms_ = {"x_m": float(rms[0]), "theta_rad": float(rms[1])}
        return self

    def combinations(self):
        """``{name: (value, stderr)}`` of b, c, M_r, u0, t_mech, g (errors by the delta method)."""
        v, cov, names = self.values_, self.cov_, list(self.cov_names_)
        b1 = self.rig.cart["viscous_friction"]
        m_fixed = self.rig.cart["mass"]

        def quantities(p):
            gain, ctot, mass = p["actuator.gain"], p["cart.viscous_friction"], p.get("cart.moving_mass")
            mass = self.model_.plant.core[0] if mass is None else mass
            q = derived(gain, ctot - b1, mass - m_fixed, self.rig, p["voltage_deadzone.threshold"])
            return q

        base = quantities(v)
        grads = {k: np.zeros(len(names)) for k in base}
        for i, n in enumerate(names):
            h = 1e-6 * max(abs(v[n]), 1e-3)
            q = quantities({**v, n: v[n] + h})
            for k in base:
                grads[k][i] = (q[k] - base[k]) / h
        return {k: (base[k], float(math.sqrt(max(grads[k] @ cov @ grads[k], 0.0)))) for k in base}

    def simulate(self, step, values=None):
        """Predicted ``[x, theta]`` of one step from its fitted (or first-sample) initial state."""
        return simulate_force_model(self.model_, self.values_ if values is None else values, step)


def simulate_force_model(model, values, step, state0=None):
    """``(n, 2)`` prediction of ``model`` with ``values`` on ``step`` from ``state0`` (default: data)."""
    params, core, _offset, transforms = model.arrays(values)
    s0 = _initial_states([step], model.state_dims())[0] if state0 is None else state0
    t = np.arange(step.x.size) * step.dt
    u = model.input_for(t, step.u.copy(), transforms)
    bounds = np.array([0, t.size - 1], dtype=np.int64)
    traj, _ = model.plant._run_segments(np.ascontiguousarray(s0[None, :], dtype=float), t,
                                        np.ascontiguousarray(u, dtype=float), bounds, params, core,
                                        step.dt * 1.0001)
    return traj[:, :2]
