"""PID on the pendulum angle: the thesis's law (app. F.1) and a modern variant.

Both act on the deviation from upright ``phi = theta - pi`` (wrapped, CCW
positive) and push the cart under the bob: a positive ``phi`` leans the bob
to -x, so the voltage is ``-(P + I + D)``.  The thesis does not document its
motor polarity, so its gains' signs (all negative in app. F.1) cannot be
carried over; the physical sign is used instead.
"""
import math

from ..plugin import Controller, ControllerError, deviation_from_upright

#: PID's default bumpless-transfer fade [s] (``benchmarks/viewer_swap_kick.py`` chose it).
TRANSFER_TIME = 0.05


def _check_numbers(name, params, keys, positive=()):
    for key in keys:
        value = params[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ControllerError(f"{name}: {key} must be a finite number, got {value!r}")
        if key in positive and value <= 0:
            raise ControllerError(f"{name}: {key} must be positive, got {value!r}")


class ThesisPIDController(Controller):
    """The thesis's PID (app. F.1, gains of table 5.1), with its rules.

    On the angle error in degrees, ``u = -(Kp e + Ki sum(e dt) + Kd de/dt)``
    clamped to +-``voltage_limit``; within ``deadband_deg`` of upright the
    motor brakes (0 V) and the integral and error are cleared (F.1 lines
    111-117); beyond ``active_deg`` it brakes (lines 125-128).  ``dt`` is the
    time between updates.

    The firmware as printed passes ``elapsed_time = 0.008`` [s] into a formula
    written for microseconds (``divisor = 1e6``, lines 143-148), so its
    integral is 1e6 times too small and its derivative 1e6 times too large.
    ``firmware_scaling: true`` reproduces that literally; the default is the
    law the authors meant.
    """

    name = "pid_thesis"
    upright_only = True
    defaults = {"kp": 30.04, "ki": 63.9, "kd": 0.0452, "deadband_deg": 0.4, "active_deg": 30.0,
                "voltage_limit": 12.0, "firmware_scaling": False}
    descriptions = {"kp": "proportional gain on the angle error [V/deg]",
                    "ki": "integral gain [V/(deg s)]", "kd": "derivative gain [V s/deg]",
                    "deadband_deg": "brake (0 V) within this angle of upright [deg]",
                    "active_deg": "brake beyond this angle from upright [deg]",
                    "voltage_limit": "output clamp [V]",
                    "firmware_scaling": "reproduce the printed firmware's 1e6 dt scaling (bool)"}
    ranges = {"deadband_deg": (0.0, 180.0), "active_deg": (0.0, 180.0), "voltage_limit": (0.0, 1000.0)}

    def reset(self, rig, params):
        super().reset(rig, params)
        p = self.params
        _check_numbers(self.name, p, ("kp", "ki", "kd", "deadband_deg", "active_deg", "voltage_limit"),
                       positive=("active_deg", "voltage_limit"))
        scale = 1e6 if p["firmware_scaling"] else 1.0
        self.ki, self.kd = p["ki"] / scale, p["kd"] * scale
        self.cum_error = 0.0
        self.last_error = 0.0
        self.t_last = None

    def start(self, t, state, u_previous):
        self.cum_error = 0.0
        self.last_error = math.degrees(deviation_from_upright(state[1]))
        self.t_last = t

    def update(self, t, state):
        p = self.params
        error = math.degrees(deviation_from_upright(state[1]))
        dt = 0.0 if self.t_last is None else t - self.t_last
        self.t_last = t
        if abs(error) <= p["deadband_deg"]:
            self.cum_error = 0.0  # F.1 lines 113-115; last_error is kept, as in the firmware
            return 0.0
        if abs(error) >= p["active_deg"]:
            return 0.0
        self.cum_error += error * dt
        diff = (error - self.last_error) / dt if dt > 0 else 0.0
        self.last_error = error
        u = -(p["kp"] * error + self.ki * self.cum_error + self.kd * diff)
        limit = p["voltage_limit"]
        return max(-limit, min(limit, u))


class PIDController(Controller):
    """PID on the angle with derivative on measurement, filtering and anti-windup.

    ``u = -(kp phi + I + kd phi_dot_f) - (kx (x - x_ref) + kxd x_dot)`` [V],
    ``phi`` [rad].  ``phi_dot_f`` is the measured rate through a first-order
    low-pass of ``derivative_cutoff_hz`` (derivative on measurement: no kick
    from set-point changes).  The integrator ``I`` integrates ``ki phi`` and
    is back-calculated with time constant ``tracking_time`` [s] whenever the
    output saturates at ``voltage_limit`` (0 = the rig's).  ``kx``, ``kxd``
    (V/m, V s/m, usually negative) add optional cart centring; 0 gives the
    pure angle PID.  On start the output equals the previous law's voltage
    (bumpless transfer): the difference to the PID's own output is a transfer
    term that fades with ``transfer_time`` [s].  Holding it in the integrator
    instead (``transfer_time = 0``) kicks the pendulum: after an LQR the
    difference is mostly the LQR's cart feedback, which an angle integrator
    can only unwind through an angle error (a 1.3 deg median kick on the
    upgraded rig, ``benchmarks/viewer_swap_kick.py``); with ``ki = 0`` and
    ``transfer_time = 0`` the law starts from its own output.
    """

    name = "pid"
    upright_only = True
    defaults = {"kp": 120.0, "ki": 600.0, "kd": 8.0, "derivative_cutoff_hz": 40.0,
                "tracking_time": 0.05, "voltage_limit": 0.0, "kx": 0.0, "kxd": 0.0, "x_ref": 0.0,
                "transfer_time": TRANSFER_TIME}
    descriptions = {"kp": "proportional gain on phi = theta - pi [V/rad]",
                    "ki": "integral gain [V/(rad s)]", "kd": "derivative gain on the filtered rate [V s/rad]",
                    "derivative_cutoff_hz": "low-pass cut-off of the measured rate [Hz]",
                    "tracking_time": "anti-windup back-calculation time constant [s]",
                    "voltage_limit": "output limit [V] (0 = the rig's)",
                    "kx": "cart position feedback [V/m]", "kxd": "cart velocity feedback [V s/m]",
                    "x_ref": "cart set point [m]",
                    "transfer_time": "bumpless start: the previous law's voltage fades out over this [s] "
                                     "(0: held in the integrator)"}
    ranges = {"derivative_cutoff_hz": (0.0, 1e4), "tracking_time": (0.0, 1e3), "voltage_limit": (0.0, 1e3),
              "x_ref": (-1.0, 1.0), "transfer_time": (0.0, 100.0)}

    def reset(self, rig, params):
        super().reset(rig, params)
        p = self.params
        _check_numbers(self.name, p, tuple(self.defaults), positive=("derivative_cutoff_hz", "tracking_time"))
        for key in ("voltage_limit", "transfer_time"):
            if p[key] < 0:
                raise ControllerError(f"{self.name}: {key} must not be negative")
        self.limit = p["voltage_limit"] or rig.voltage_limit
        self.integral = self.transfer = 0.0
        self.rate_f = None
        self.t_last = None

    def _terms(self, state):
        p = self.params
        phi = deviation_from_upright(state[1])
        return phi, (p["kp"] * phi + p["kd"] * self.rate_f
                     + p["kx"] * (state[0] - p["x_ref"]) + p["kxd"] * state[2])

    def start(self, t, state, u_previous):
        self.rate_f = float(state[3])
        self.t_last = t
        self.integral = self.transfer = 0.0
        if u_previous is not None and (self.params["ki"] != 0 or self.params["transfer_time"] > 0):
            _, rest = self._terms(state)
            u_prev = max(-self.limit, min(self.limit, float(u_previous)))
            offset = -u_prev - rest  # so that -(rest + offset) == u_previous
            if self.params["transfer_time"] > 0:
                self.transfer, self.transfer_started = offset, False
            else:
                self.integral = offset

    def update(self, t, state):
        p = self.params
        if self.t_last is None:
            self.start(t, state, None)
        dt = max(0.0, t - self.t_last)
        self.t_last = t
        alpha = 1.0 - math.exp(-2 * math.pi * p["derivative_cutoff_hz"] * dt)
        self.rate_f += alpha * (float(state[3]) - self.rate_f)
        if self.transfer and self.transfer_started:  # the first output is the previous law's voltage
            self.transfer *= math.exp(-dt / p["transfer_time"])
        self.transfer_started = True
        phi, rest = self._terms(state)
        u = -(rest + self.integral + self.transfer)
        u_sat = max(-self.limit, min(self.limit, u))
        # Back-calculation: bleed the integrator by the saturation excess.
        self.integral += dt * (p["ki"] * phi - (u_sat - u) / p["tracking_time"])
        return u_sat
