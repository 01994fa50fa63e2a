"""Open-loop recordings from a cart-pendulum model written without ipb_sim (test/benchmark helper).

The project's suite is simulated by its own plant model, which flatters its
own fitter.  This generator shares no code with ``ipb_sim``: its own
equations (Lagrange, derived here), its own integrator (Kutta's third-order
method with 8 sub-steps per sample), its own friction smoothing
(``v / sqrt(v^2 + eps^2)``, not ``tanh``), its own input delay (the
zero-order-hold command looked up at each stage's delayed time), its own
reversal detection and encoder model (``floor`` of the count, not rounding),
and its own random slips.  Values of the thesis bench are copied from
``ipb_sim/rigs/thesis.yaml`` (which cites the thesis tables) as plain numbers.

Geometry: ``theta = 0`` hanging, counter-clockwise positive, bob at
``(x + l sin theta, -l cos theta)``.  With ``M`` the mass moving with the cart
(cart plus reflected motor inertia), ``m, l, J`` the pendulum's mass, centre
of mass distance and pivot inertia, the Lagrangian gives

    (M + m) x'' + m l cos(theta) theta'' = F + m l sin(theta) theta'^2
    m l cos(theta) x'' + J theta''        = tau - m g l sin(theta)

solved as a 2 x 2 linear system at every stage.  A cart-only rig drops the
second equation.
"""
import math

import numpy as np

#: The thesis bench (thesis tables 3.2, 3.4, 3.8, 3.9, 4.1, section 4.3.3.1).
THESIS = {"cart_mass": 0.7087, "cart_viscous": 0.001, "m": 0.085, "l": 0.2585, "J_com": 0.005,
          "pivot_viscous": 0.0008, "Kt": 0.7007, "Kb": 0.7007, "R": 4.5562, "Jm": 0.011355,
          "Dm": 0.0074356, "r": 0.006, "u_max": 12.0, "g": 9.81, "cpr": 10000, "r_enc": 0.006}

#: A cart-only bench driven by a force (current-controlled) drive: as the project's
#: ``tests/test_diagnose_pipeline.py`` cart-force rig (2 kg, 4 N s/m, 5 N per unit).
CART_FORCE = {"cart_mass": 2.0, "cart_viscous": 4.0, "gain": 5.0, "u_max": 10.0, "g": 9.81,
              "cpr": 10000, "r_enc": 0.006}

#: Smoothing speeds of the dry frictions [m/s], [rad/s] (different from ipb_sim's tanh ones).
CART_EPS = 0.002
PIVOT_EPS = 0.005


def _smooth_sign(v, eps):
    return v / math.sqrt(v * v + eps * eps)


class Generator:
    """Simulate and sense one open-loop run.

    Parameters
    ----------
    bench : dict
        ``THESIS`` or ``CART_FORCE`` (optionally with values changed).
    effects : dict
        Any of ``pivot_coulomb`` [N m], ``cart_coulomb`` [N], ``air_drag`` [N m s^2],
        ``delay`` [s], ``tilt`` [rad], ``belt_k`` [N/m] with ``belt_c`` [N s/m],
        ``slips`` (``{"share": 0.5, "max_counts": 4}``: a random share of the cart
        reversals each loses or gains 1 .. max_counts pivot counts).
    """

    def __init__(self, bench, effects=None, rate_hz=500.0, substeps=8, seed=0):
        self.b = dict(bench)
        self.e = dict(effects or {})
        self.rate = float(rate_hz)
        self.sub = int(substeps)
        self.rng = np.random.default_rng(seed)
        self.pendulum = "m" in self.b
        self.motor = "Kt" in self.b
        self.belt = "belt_k" in self.e
        self.slip_events = []

    # --- physics ------------------------------------------------------------------------------
    def _drive(self, u, v_motor):
        b = self.b
        u = min(max(u, -b["u_max"]), b["u_max"])
        if self.motor:
            return b["Kt"] / (b["R"] * b["r"]) * u - (b["Kt"] * b["Kb"] / (b["R"] * b["r"] ** 2)
                                                      + b["Dm"] / b["r"] ** 2) * v_motor
        return b["gain"] * u

    def _reflected(self):
        return self.b["Jm"] / self.b["r"] ** 2 if self.motor else 0.0

    def deriv(self, s, u):
        """State derivative; state ``[x, theta, x', theta']`` (+ ``[x_m, x_m']`` with a belt)."""
        b, e = self.b, self.e
        x, th, xd, thd = s[0], s[1], s[2], s[3]
        F = -b["cart_viscous"] * xd - e.get("cart_coulomb", 0.0) * _smooth_sign(xd, CART_EPS)
        m = b.get("m", 0.0)
        F -= (b["cart_mass"] + m) * b["g"] * math.sin(e.get("tilt", 0.0))
        out = [xd, thd, 0.0, 0.0]
        if self.belt:
            xm, xmd = s[4], s[5]
            fb = e["belt_k"] * (xm - x) + e.get("belt_c", 0.0) * (xmd - xd)
            F += fb
            xmdd = (self._drive(u, xmd) - fb) / self._reflected()
            out += [xmd, xmdd]
            M = b["cart_mass"]
        else:
            F += self._drive(u, xd)
            M = b["cart_mass"] + self._reflected()
        if not self.pendulum:
            out[2] = F / M
            return out
        l, g = b["l"], b["g"]
        J = b["J_com"] + m * l * l
        a = e.get("tilt", 0.0)
        tau = (-b["pivot_viscous"] * thd - e.get("pivot_coulomb", 0.0) * _smooth_sign(thd, PIVOT_EPS)
               - e.get("air_drag", 0.0) * thd * abs(thd) - m * g * l * (math.sin(th + a) - math.sin(th)))
        c = m * l * math.cos(th)
        r1 = F + m * l * math.sin(th) * thd * thd
        r2 = tau - m * g * l * math.sin(th)
        det = (M + m) * J - c * c
        out[2] = (J * r1 - c * r2) / det
        out[3] = ((M + m) * r2 - c * r1) / det
        return out

    def _u_at(self, t_query, u):
        """Command applied at ``t_query``: the zero-order hold of ``u`` at ``t_query - delay``."""
        k = int(math.floor((t_query - self.e.get("delay", 0.0)) * self.rate + 1e-9))
        return u[min(max(k, 0), u.size - 1)]

    def simulate(self, u, state0):
        """States at every sample (Kutta RK3 with ``substeps`` stages of ``1 / (rate substeps)``)."""
        n = u.size
        s = list(state0) + ([state0[0], state0[2]] if self.belt else [])
        out = np.empty((n, len(s)))
        h = 1.0 / (self.rate * self.sub)
        t = 0.0
        for k in range(n):
            out[k] = s
            for _ in range(self.sub):
                k1 = self.deriv(s, self._u_at(t, u))
                s2 = [a + 0.5 * h * d for a, d in zip(s, k1)]
                k2 = self.deriv(s2, self._u_at(t + 0.5 * h, u))
                s3 = [a - h * d1 + 2 * h * d2 for a, d1, d2 in zip(s, k1, k2)]
                k3 = self.deriv(s3, self._u_at(t + h, u))
                s = [a + h / 6 * (d1 + 4 * d2 + d3) for a, d1, d2, d3 in zip(s, k1, k2, k3)]
                t += h
        return out

    # --- sensing ------------------------------------------------------------------------------
    def _reversal_samples(self, x, travel=1e-3):
        """Sample indices where the cart turns round (extremum, then ``travel`` [m] back)."""
        idx, sense, ext = [], 0, 0
        for k in range(1, x.size):
            if sense == 0:
                if abs(x[k] - x[0]) >= travel:
                    sense, ext = (1 if x[k] > x[0] else -1), k
            elif sense * (x[k] - x[ext]) > 0:
                ext = k
            elif sense * (x[ext] - x[k]) >= travel:
                idx.append(ext)
                sense, ext = -sense, k
        return idx

    def sense(self, states):
        """Encoder readings ``(n, 2)`` [m, rad]: floor of the counts, slips added at reversals."""
        b = self.b
        res_x = 2 * math.pi * b["r_enc"] / b["cpr"]
        res_th = 2 * math.pi / b["cpr"]
        x_counts = np.floor(states[:, 0] / res_x)
        q = np.zeros((states.shape[0], 2))
        q[:, 0] = x_counts * res_x
        if self.pendulum:
            th_counts = np.floor(states[:, 1] / res_th)
            spec = self.e.get("slips")
            self.slip_events = []
            if spec:
                for k in self._reversal_samples(states[:, 0]):
                    if self.rng.random() < spec.get("share", 0.5):
                        lost = int(self.rng.integers(1, spec.get("max_counts", 4) + 1))
                        lost *= int(self.rng.choice([-1, 1]))
                        # The count is wrong from the sample after the turn on.
                        th_counts[k + 1:] += lost
                        self.slip_events.append((k + 1, lost * res_th))
            q[:, 1] = th_counts * res_th
        return q

    def record(self, u, state0=(0.0, 0.0, 0.0, 0.0)):
        """``(t, q, u)``: sample times [s], readings (n, 2), commands (n,)."""
        states = self.simulate(np.asarray(u, dtype=float), state0)
        t = np.arange(u.size) / self.rate
        return t, self.sense(states), np.asarray(u, dtype=float)

    def slip_truth(self):
        """The slips that happened: ``[(time [s], size [rad]), ...]``."""
        return [(k / self.rate, size) for k, size in self.slip_events]


# --- excitations (own random generator) ------------------------------------------------------
def voltage_steps(n, rate_hz, rng, low=2.0, high=6.0):
    """Random steps: holds of 1 .. 2.5 s at +-(low .. high), sometimes 0, after 0.5 s at rest."""
    u = np.zeros(n)
    t = 0.5
    while t < n / rate_hz:
        level = 0.0 if rng.random() < 0.15 else rng.choice([-1, 1]) * rng.uniform(low, high)
        a, hold = int(t * rate_hz), rng.uniform(1.0, 2.5)
        u[a:int((t + hold) * rate_hz)] = level
        t += hold
    return u


def square_wave(n, rate_hz, amplitude, period_s, start_s=0.5):
    """A bidirectional square wave (positive half first) after ``start_s`` at rest."""
    t = np.arange(n) / rate_hz
    u = amplitude * np.where(((t - start_s) % period_s) < period_s / 2, 1.0, -1.0)
    u[t < start_s] = 0.0
    return u
