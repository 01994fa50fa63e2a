"""Firmware emulator: the DAQ firmware's wire behaviour, driven by the plant model.

:class:`FirmwareEmulator` is what the Mega 2560 would be on a simulated
bench: commands are parsed like ``ipb_rx_feed`` does and applied through the
same safety rules (:mod:`ipb_daq.firmware_model`, checked against the C code),
the plant (:class:`ipb_sim.plant.Plant`) is driven by the voltage the VNH5019
would apply, the encoders are decoded edge by edge by the x4 table, and every
:meth:`step` returns one telemetry frame.  ``ipb_sim.daq_emulator_main`` runs it at
1 kHz on a pseudo-terminal.

Driver model (VNH5019, average over a PWM period): drive = duty/400 x supply;
brake duty b shorts the armature a fraction b/400 of the time and leaves it
open the rest, so the terminal voltage averages ``(1 - b/400)`` x back-EMF
(full brake = shorted armature = 0 V; 0 V command = open, no current).
"""
import math

import numpy as np

from .daq_emulator_faults import FaultedHardware, FaultSpec
from .plant import Plant
from .sensors import Encoders, LimitSwitches
from ipb_msgs.rig import load_rig

from ipb_daq import firmware_model as fm
from ipb_daq import protocol as P
from ipb_msgs.errors import IpbError

#: How many of the first SET_VOLTAGE commands the emulator keeps with their arrival time (the
#: start of a balancing run, for its stats file: when each command reached the firmware).
FIRST_COMMANDS = 500


class EmulatorError(IpbError, ValueError):
    """Bad emulator parameters."""


class EdgeBudget:
    """Edges per second the firmware's ISRs can serve, shared by both encoders.

    Refilled with ``capacity * dt`` per step and capped at 10 ms worth, like
    a CPU that cannot bank idle time; None = unlimited.
    """

    def __init__(self, capacity=None):
        self.capacity = capacity
        self.available = 0.0

    def refill(self, dt):
        if self.capacity is not None:
            self.available = min(self.available + self.capacity * dt, self.capacity * 0.01)

    def take(self, n):
        """Serve up to ``n`` edges; returns how many were served."""
        if self.capacity is None:
            return n
        served = min(n, int(self.available))
        self.available -= served
        return served


class EdgeDecoder:
    """An encoder seen through the firmware's ISR: edges applied one by one.

    Edges beyond what ``budget`` (an :class:`EdgeBudget`) serves in a step are
    lost: the decoder sees only the final channel state, as a late ISR would,
    so the count slips and illegal transitions are counted - the failure the
    firmware reports.
    """

    def __init__(self, count=0, budget=None):
        self.true_count = int(count)
        self.decoder = fm.QuadratureDecoder(fm.quadrature_state(self.true_count))
        self.decoder.count = self.true_count
        self.budget = budget if budget is not None else EdgeBudget(None)

    def move_to(self, count):
        """The encoder shaft is now at ``count`` [x4 counts]."""
        count = int(count)
        steps = count - self.true_count
        if self.budget.capacity is None:
            # every edge is served: each transition is a legal +-1, so the decoder lands exactly here
            self.decoder.count += steps
            self.decoder.state = fm.quadrature_state(count)
            self.true_count = count
            return
        direction = 1 if steps > 0 else -1
        n = abs(steps)
        served = self.budget.take(n)
        for k in range(1, served + 1):
            self.decoder.update(fm.quadrature_state(self.true_count + direction * k))
        if served < n:
            self.decoder.update(fm.quadrature_state(count))  # the ISR that finally runs
        self.true_count = count

    @property
    def count(self):
        return self.decoder.count

    @property
    def errors(self):
        return self.decoder.errors


class FirmwareEmulator:
    """The firmware on a simulated bench.

    Parameters
    ----------
    rig : str or Rig
        Rig preset, path or object (``ipb_msgs.rig``).
    initial_state : sequence of 4 floats
        ``[x m, theta rad, x_dot m/s, theta_dot rad/s]`` at power-on; the
        pendulum count is 0 at theta = 0, the cart count 0 at x = 0 (plus
        ``cart_zero_counts``), as after homing.
    supply_voltage : float, optional
        Driver supply [V]; the rig's voltage limit by default.
    edge_capacity : float, optional
        Edges per second both decoders together can serve (None: unlimited). The real
        firmware counts exactly up to about 83 000 edges/s (simavr, see
        firmware/PROTOCOL.md).
    hold_until_command : bool
        Keep the plant frozen at ``initial_state`` until the first valid
        SET_VOLTAGE, like a hand holding the pendulum until the controller
        runs (the graph's processes start seconds apart).
    faults : FaultSpec, optional
        Wiring and hardware faults (:mod:`ipb_sim.daq_emulator_faults`);
        ``rig`` stays what the host believes, the plant runs the faulted
        hardware (hidden motor constants).
    compiled : bool
        Integrate with the numba plant (fast in-process benches; the pty
        emulator uses the pure-Python plant, which starts at once).
    """

    def __init__(self, rig="thesis", initial_state=(0.0, 0.0, 0.0, 0.0), supply_voltage=None,
                 cart_zero_counts=0, edge_capacity=None, now_us=0, hold_until_command=False,
                 faults=None, compiled=False):
        self.faults = faults or FaultSpec()
        host_rig = load_rig(rig)
        self.plant = Plant(self.faults.true_rig(host_rig), compiled=compiled)
        if compiled:
            self.plant.compile()
        self.rig = host_rig
        self.hardware = FaultedHardware(self.faults, host_rig)
        self.hand = None          # pendulum angle a hand holds [rad], None: free
        self._switch_held = None  # (physical switch a hand holds pressed, seconds left)
        self.state = np.asarray(initial_state, dtype=float).copy()
        self.plant._state(self.state)
        self.supply = float(supply_voltage or self.rig.voltage_limit)
        if not (self.supply > 0 and math.isfinite(self.supply)):
            raise EmulatorError(f"supply voltage must be finite and > 0 V, got {self.supply!r}")
        self.encoders = Encoders(self.rig)
        self.switches = LimitSwitches(self.rig)
        self.cart_zero = int(cart_zero_counts)
        self.t = 0.0              # simulated time since power-on [s]
        counts = self._counts()
        self.edges = EdgeBudget(edge_capacity)
        self.cart = EdgeDecoder(counts[0], self.edges)
        self.pend = EdgeDecoder(counts[1], self.edges)
        self.safety = fm.Safety(now_us)
        self.rx = P.FrameParser(lengths=dict(P.COMMAND_PAYLOAD_LEN), sequenced=False,
                                start_synced=True)
        self.rejected = 0
        self.brake_commands = 0   # BRAKE commands accepted (a host that stops brakes first)
        self.last_command = None  # type of the last accepted command (protocol.CMD_*)
        self.seq = 0
        self.driver_fault = False
        self._last_us = now_us & 0xFFFFFFFF
        self.voltage = 0.0        # terminal voltage applied during the last step [V]
        self.holding = bool(hold_until_command)
        self.first_commands = []  # (firmware time [us], voltage [mV]) of the first SET_VOLTAGEs
        self.safety.limits(self._pressed(), self.cart.count)

    def _counts(self):
        q = self.plant.measure(np.array([self.t]),
                               self.state[None, :])[0]
        c, p = self.hardware.counts(q[0] / self.encoders.x_step, q[1] / self.encoders.theta_step)
        return c + self.cart_zero, p

    def _pressed(self):
        left, right = self.switches.pressed(self.state[0])
        held = self._switch_held[0] if self._switch_held else None
        left, right = self.hardware.pressed(left or held == "left", right or held == "right")
        return (fm.LIMIT_LEFT if left else 0) | (fm.LIMIT_RIGHT if right else 0)

    def hold_pendulum(self, theta):
        """A hand holds the pendulum still at ``theta`` [rad] (None: let go)."""
        self._hand_plan = []
        self.hand = None if theta is None else float(theta)
        if self.hand is not None:
            self.state[1], self.state[3] = self.hand, 0.0

    #: What the emulated student's hand does for each bench-check prompt:
    #: (seconds, from, to) moves relative to the hanging rest angle, then let go.
    HAND_ACTIONS = {"turn": ((2.0, 0.0, 2 * math.pi), (0.5, 2 * math.pi, 2 * math.pi)),
                    "lift": ((1.0, 0.0, math.pi / 2), (0.3, math.pi / 2, math.pi / 2)),
                    "stop": ((0.3, 0.0, 0.0),)}

    #: Hand actions on a limit switch: the physical switch (by its place, not its input) held
    #: pressed for that many emulated seconds.
    SWITCH_PRESSES = {"press_left": ("left", 1.0), "press_right": ("right", 1.0)}

    def hand_actions(self):
        """Names of every hand action :meth:`hand_do` plays."""
        return (*self.HAND_ACTIONS, *self.SWITCH_PRESSES)

    def hand_do(self, action):
        """Play a hand action (:attr:`HAND_ACTIONS`, :attr:`SWITCH_PRESSES`) over the next emulated seconds."""
        if action in self.SWITCH_PRESSES:
            self._switch_held = self.SWITCH_PRESSES[action]
            return
        if action not in self.HAND_ACTIONS:
            raise EmulatorError(f"unknown hand action {action!r} (known: {', '.join(self.hand_actions())})")
        rest = 2 * math.pi * round(self.state[1] / (2 * math.pi))
        self._hand_plan = [(d, rest + a, rest + b) for d, a, b in self.HAND_ACTIONS[action]]
        self._hand_elapsed = 0.0

    def _hand_step(self, dt):
        if not getattr(self, "_hand_plan", None):
            return
        self._hand_elapsed += dt
        while self._hand_plan and self._hand_elapsed >= self._hand_plan[0][0]:
            self._hand_elapsed -= self._hand_plan.pop(0)[0]
        if not self._hand_plan:
            self.hand = None
            return
        d, a, b = self._hand_plan[0]
        self.hand = a + (b - a) * self._hand_elapsed / d

    def _belt_force(self):
        act = self.plant.rig.actuator or {}
        if act.get("type") != "dc_motor":
            return 0.0
        kt, kb, res, dm, r = (act[k] for k in ("torque_constant", "back_emf_constant", "resistance",
                                               "damping", "pulley_radius"))
        return kt / (res * r) * self.voltage - (kt * kb / res + dm) / r ** 2 * self.state[2]

    def receive(self, data, now_us):
        """Bytes from the host arriving at firmware time ``now_us``."""
        for payload in self.rx.feed(data):
            cmd = P.unpack_command(payload)
            if not self.safety.command(cmd, now_us & 0xFFFFFFFF, self.cart.count):
                self.rejected += 1
                continue
            self.last_command = cmd.type
            if cmd.type == P.CMD_SET_VOLTAGE:
                self.holding = False
                if len(self.first_commands) < FIRST_COMMANDS:
                    self.first_commands.append((now_us & 0xFFFFFFFF, cmd.voltage_mv))
            elif cmd.type == P.CMD_BRAKE:
                self.brake_commands += 1

    @property
    def rx_bad(self):
        return (self.rx.stats.rejected() + self.rejected) & 0xFFFF

    def terminal_voltage(self, out):
        """Average armature voltage [V] for driver output ``out``."""
        if out.brake == 0 and out.duty != 0:
            return self.hardware.drive_voltage(out.duty / fm.DUTY_MAX * self.supply)
        act = self.plant.rig.actuator or {}
        if act.get("type") != "dc_motor":
            return 0.0
        emf = act["back_emf_constant"] * self.state[2] / act["pulley_radius"]
        return (1.0 - out.brake / fm.DUTY_MAX) * emf

    #: Longest plant step [s]: a longer gap means this process was stopped
    #: (or the clock re-based); the emulated world pauses instead of
    #: integrating through it.
    MAX_GAP_S = 0.25

    def rebase(self, now_us):
        """Make ``now_us`` the current firmware time without advancing the plant."""
        self._last_us = now_us & 0xFFFFFFFF

    def step(self, now_us):
        """Advance to firmware time ``now_us`` [us, wraps] and return one telemetry frame."""
        now_us &= 0xFFFFFFFF
        dt = min(((now_us - self._last_us) & 0xFFFFFFFF) * 1e-6, self.MAX_GAP_S)
        self._last_us = now_us
        if dt > 0 and not self.holding:
            u = self.terminal_voltage(self.safety.output())
            self.voltage = max(-self.plant.u_limit, min(self.plant.u_limit, u))
            self.state = self.plant.step(self.state, self.voltage, dt)
            self._hand_step(dt)
            if self._switch_held:
                side, left = self._switch_held
                self._switch_held = (side, left - dt) if left > dt else None
            if self.hand is not None:
                self.state[1], self.state[3] = self.hand, 0.0
            self.hardware.belt_force(self._belt_force())
            self.t += dt
        cart, pend = self._counts()
        self.edges.refill(dt)
        self.cart.move_to(cart)
        self.pend.move_to(pend)
        self.safety.limits(self._pressed(), self.cart.count)
        self.safety.tick(now_us, self.driver_fault)
        out = self.safety.output()
        t = P.Telemetry(seq=self.seq, t_us=now_us, count_cart=self.cart.count,
                        count_pend=self.pend.count, limit_count=self.safety.limit_count,
                        duty=out.duty, flags=self.safety.flags(), err_cart=self.cart.errors,
                        err_pend=self.pend.errors, rx_bad=self.rx_bad)
        self.seq = (self.seq + 1) & 0xFFFF
        self.last = t
        return P.pack_telemetry(t)
