"""Linear MPC about upright: the voltage limit hard, the cart's soft limit soft (the ``mpc`` law).

Model and weights
-----------------
The LQR's design model (:func:`ipb_control.laws.lqr.design_model`: the rig's
nominal plant linearised at upright, voltage input) is discretised with a
zero-order hold of ``dt`` [s]; the stage weights ``Q``, ``R`` default to the
``lqr`` law's for the rig (:data:`~ipb_control.laws.lqr.PRESET_WEIGHTS`), and
the terminal weight is the discrete Riccati solution ``P`` (python-control's
``dlqr``), so that with no active constraint the first move is the discrete
LQR ``-K_inf s`` whatever the horizon.  The quadratic programme
(:mod:`ipb_control.laws.mpc_qp`) is built once at :meth:`MPCController.reset`
and re-solved every control cycle from the measured state: the plan's grid
``dt`` is coarser than the control period, so a horizon of ``horizon * dt``
seconds costs few variables, and successive problems differ by one control
period, which is what makes OSQP's warm start cheap.

Constraints
-----------
``|u| <= u_max`` (the supply, hard); ``|x| <= x_max`` (the cart, soft: one
slack, the plan's peak excursion beyond the limit, with a quadratic and an
optional linear penalty; ``cart_constraint: hard`` removes the slack); and
the final predicted state must stay within ``recoverable`` of what the
supply can still catch (hard, see :mod:`ipb_control.laws.mpc_qp`).  The
default ``horizon`` x ``dt`` = 40 x 0.04 s = 1.6 s covers a recovery from
15 deg, which is what lets the plan trade cart travel against angle.

Fallback
--------
When OSQP does not report ``solved`` (infeasible with a hard cart bound,
maximum iterations, a numerical failure) the law returns the saturated
``-K_inf s`` of the terminal cost, the unconstrained MPC; a non-finite state
gives 0 V (the envelope's brake).  Each fallback is counted by reason and
reported through :meth:`MPCController.diagnostics` (the controller node's
``/diagnostics`` status); the law never raises and never returns NaN.
"""
import math
from collections import Counter

import numpy as np

from ..plugin import Controller, ControllerError, upright_error_state
from .lqr import PRESET_WEIGHTS, LQRController, _weights, design_model
from .mpc_qp import MpcQP

#: The thesis's cart budget for the 5-15 deg cases [m] (section 2.6.2): the soft limit's default.
CART_BUDGET_M = 0.20


class MPCDesignError(ControllerError):
    """Invalid MPC parameters (horizon, weights, bounds) or a failed terminal-cost design."""


def discretize(A, B, dt):
    """Zero-order-hold ``(Ad, Bd)`` of ``(A, B)`` at ``dt`` [s] (python-control's ``c2d``)."""
    import control

    sys_d = control.c2d(control.ss(A, B, np.eye(A.shape[0]), np.zeros((A.shape[0], 1))), dt, "zoh")
    return np.asarray(sys_d.A, dtype=float), np.asarray(sys_d.B, dtype=float)


def terminal_cost(Ad, Bd, Q, R):
    """``(K_inf, P)``: discrete LQR gain (1, 4) and Riccati solution (4, 4) of python-control's ``dlqr``."""
    import control

    try:
        K, P, _ = control.dlqr(Ad, Bd, Q, R)
    except Exception as exc:  # python-control raises several types for an unsolvable Riccati
        raise MPCDesignError(f"mpc: terminal cost (dlqr) failed: {exc}") from None
    return np.asarray(K, dtype=float).reshape(1, -1), np.asarray(P, dtype=float)


def _number(key, value, low, high, integer=False, open_low=True):
    """``value`` as a float (or int) in ``(low, high]`` (``[low, high]`` unless ``open_low``)."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) \
        and (low < value if open_low else low <= value) and value <= high \
        and (not integer or float(value).is_integer())
    if not ok:
        kind = "an integer" if integer else "a finite number"
        span = f"{'(' if open_low else '['}{low:g}, {high:g}]"
        raise MPCDesignError(f"mpc: {key} must be {kind} in {span}, got {value!r}")
    return int(value) if integer else float(value)


class MPCController(Controller):
    """Linear MPC on the LQR's model (see the module docstring).

    Parameters
    ----------
    horizon : int
        Predicted steps ``N``.
    dt : float
        Prediction step [s] (the plan's zero-order hold; the law runs at the loop's rate).
    Q, R : list, float
        Stage weights on [x, theta - pi, x_dot, theta_dot] and on the voltage [1/V^2].
    u_max : float
        Voltage bound [V]; 0 = the rig's ``voltage_limit``.
    x_max : float
        Cart soft limit [m] about the track centre, capped at the track's end stops.
    slack_linear, slack_quadratic : float
        Penalties on the cart slack [1/m, 1/m^2] (the linear one is exact above the constraint's
        multiplier but slows OSQP down near upright, where the slack sits at 0: off by default).
    cart_constraint : str
        ``soft`` (default) or ``hard``.
    max_iter : int
        OSQP iterations per cycle before the fallback.
    """

    name = "mpc"
    upright_only = True
    defaults = {"horizon": 40, "dt": 0.04, "Q": list(LQRController.defaults["Q"]),
                "R": LQRController.defaults["R"], "u_max": 0.0, "x_max": CART_BUDGET_M,
                "slack_linear": 0.0, "slack_quadratic": 1.0e4, "cart_constraint": "soft",
                "recoverable": 0.5, "max_iter": 400, "eps": 1.0e-3}
    descriptions = {"horizon": "predicted steps N (horizon N * dt)",
                    "dt": "prediction step [s] (the law itself runs at the loop's rate)",
                    "Q": "state weights on [x, theta, x_dot, theta_dot] (4 numbers or a PSD 4x4)",
                    "R": "input weight [1/V^2]",
                    "u_max": "voltage bound [V] (hard; 0 = the rig's voltage_limit)",
                    "x_max": "cart soft limit about the centre [m] (capped at the track's end stops)",
                    "slack_linear": "linear penalty on the cart slack [1/m] (exact penalty)",
                    "slack_quadratic": "quadratic penalty on the cart slack [1/m^2]",
                    "cart_constraint": "soft (slack) or hard (infeasible starts fall back)",
                    "recoverable": "final predicted unstable mode within this fraction of what the supply can "
                                   "still catch (hard; 0 = off)",
                    "max_iter": "OSQP iterations per cycle before the fallback",
                    "eps": "OSQP absolute and relative tolerance"}
    ranges = {"horizon": (1, 1000), "dt": (1e-4, 1.0), "R": (0.0, 1e6), "u_max": (0.0, 1e3),
              "x_max": (0.0, 10.0), "max_iter": (1, 100000)}

    def reset(self, rig, params):
        params = dict(params or {})
        preset = {k: v for k, v in PRESET_WEIGHTS.get(rig.name, {}).items() if k not in params}
        super().reset(rig, {**preset, **params})
        p = self.params
        N = _number("horizon", p["horizon"], 0, 1000, integer=True)
        dt = _number("dt", p["dt"], 0.0, 10.0)
        try:
            Q, R = _weights(p["Q"], p["R"])
        except ControllerError as exc:
            raise MPCDesignError(f"mpc: {exc}") from None
        if not np.all(np.isfinite(R)):
            raise MPCDesignError("mpc: R must be one positive finite number")
        u_max = _number("u_max", p["u_max"], 0.0, 1e6, open_low=False) or float(rig.voltage_limit)
        track = getattr(rig, "track", None) or {}
        end = 0.5 * track.get("length", math.inf) - track.get("end_stop_margin", 0.0)
        x_max = min(_number("x_max", p["x_max"], 0.0, 100.0), end)
        w1 = _number("slack_linear", p["slack_linear"], 0.0, 1e12, open_low=False)
        w2 = _number("slack_quadratic", p["slack_quadratic"], 0.0, 1e12)
        if p["cart_constraint"] not in ("soft", "hard"):
            raise MPCDesignError(f"mpc: cart_constraint must be soft or hard, got {p['cart_constraint']!r}")
        recoverable = _number("recoverable", p["recoverable"], 0.0, 1.0, open_low=False)
        max_iter = _number("max_iter", p["max_iter"], 0, 100000, integer=True)
        eps = _number("eps", p["eps"], 0.0, 1.0)
        Ad, Bd = discretize(*design_model(rig), dt)
        self.K, P = terminal_cost(Ad, Bd, Q, R)
        self.K = self.K.reshape(-1)
        self.horizon, self.dt, self.u_max, self.x_max = N, dt, u_max, x_max
        self.qp = MpcQP(Ad, Bd, float(R[0, 0]), self.K.reshape(1, -1), P, N, u_max, x_max, (w1, w2),
                        recoverable=recoverable, hard_cart=p["cart_constraint"] == "hard",
                        settings={"max_iter": max_iter, "eps_abs": eps, "eps_rel": eps,
                                  "check_termination": 5})
        self.preset_weights = sorted(preset)
        self.counts, self._window = Counter(), Counter()
        self.last = None

    def fallback(self, e):
        """The saturated unconstrained law ``-K_inf e`` [V] for an upright-error state ``e``."""
        return max(-self.u_max, min(self.u_max, -float(self.K @ e)))

    def _count(self, key):
        self.counts[key] += 1
        self._window[key] += 1

    def update(self, t, state):
        e = upright_error_state(state)
        if not np.all(np.isfinite(e)):
            self._count("fallback_nonfinite_state")
            return 0.0
        self.last = solution = self.qp.solve(e)
        self._count("solves")
        if solution.solved and math.isfinite(solution.u0):
            return max(-self.u_max, min(self.u_max, solution.u0))
        self._count("fallback_" + solution.status.replace(" ", "_"))
        return self.fallback(e)

    def fallbacks(self):
        """Cycles that used the fallback since :meth:`reset`, over every reason."""
        return sum(v for k, v in self.counts.items() if k.startswith("fallback_"))

    def diagnostics(self):
        """Counters for ``/diagnostics``: totals since :meth:`reset` and since the last call."""
        window, self._window = self._window, Counter()
        fell_back = sum(v for k, v in window.items() if k.startswith("fallback_"))
        values = {"mpc_solves_total": self.counts["solves"], "mpc_fallbacks_total": self.fallbacks(),
                  "mpc_solves_window": window["solves"], "mpc_fallbacks_window": fell_back}
        values.update({f"mpc_{k}_total": v for k, v in sorted(self.counts.items()) if k.startswith("fallback_")})
        if self.last is not None:
            values.update({"mpc_last_status": self.last.status, "mpc_last_iterations": self.last.iterations,
                           "mpc_last_solve_ms": 1e3 * self.last.solve_time})
        if fell_back:
            values["warning"] = f"mpc fell back to the saturated LQR in {fell_back} cycles"
        return values

    def describe(self):
        """Horizon, constraints and the terminal gain (the node's log line)."""
        tuned = f", {' and '.join(self.preset_weights)} tuned for rig {self.rig.name}" if self.preset_weights else ""
        return (f"mpc (OSQP, horizon {self.horizon} x {self.dt:g} s = {self.horizon * self.dt:g} s{tuned}): "
                f"|u| <= {self.u_max:g} V hard, |x| <= {self.x_max:g} m {self.params['cart_constraint']}, "
                f"terminal dlqr K = [{', '.join(f'{k:.4g}' for k in self.K)}] V per SI unit")
