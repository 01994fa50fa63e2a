"""Python model of the firmware's rules, for the emulator.

Mirrors ``firmware/ipb_daq_fw/src/ipb_quad.c`` (x4 quadrature table) and
``ipb_safety.c`` (watchdog, limit latch, homing, voltage -> duty); the tests
drive this model and the compiled C side by side and require identical
outputs, so the emulator behaves like the flashed firmware.
"""
from dataclasses import dataclass

from . import protocol as P

ILLEGAL = 2
#: Count change per transition, index (old_state << 2) | new_state, state = (B << 1) | A.
QUAD_TABLE = (0, +1, -1, ILLEGAL,
              -1, 0, ILLEGAL, +1,
              +1, ILLEGAL, 0, -1,
              ILLEGAL, -1, +1, 0)
#: Channel state (B << 1) | A for count modulo 4 when moving +1 per edge (A leads B).
GRAY_STATES = (0b00, 0b01, 0b11, 0b10)

WATCHDOG_US = 50_000  #: command watchdog timeout [us]
DUTY_MAX = P.DUTY_MAX
LIMIT_LEFT = 1
LIMIT_RIGHT = 2
MODE_DRIVE, MODE_BRAKE, MODE_HOMING = 0, 1, 2


class QuadratureDecoder:
    """x4 decoder of one encoder, fed channel states (0..3)."""

    def __init__(self, state=0):
        self.count = 0
        self.errors = 0  # wraps at 2**16 like the firmware's uint16_t
        self.state = state & 3

    def update(self, new_state):
        """Apply one sampled channel state."""
        step = QUAD_TABLE[(self.state << 2) | new_state]
        self.state = new_state
        if step == ILLEGAL:
            self.errors = (self.errors + 1) & 0xFFFF
        else:
            self.count += step


def quadrature_state(count):
    """Channel state (B << 1) | A an ideal encoder shows at ``count`` [x4 counts]."""
    return GRAY_STATES[count % 4]


def voltage_to_duty(voltage_mv, supply_mv):
    """Duty -400..400 for ``voltage_mv`` on ``supply_mv``, rounded half away from zero."""
    if supply_mv == 0:
        return 0
    num = voltage_mv * DUTY_MAX
    duty = min((2 * abs(num) + supply_mv) // (2 * supply_mv), DUTY_MAX)
    return -duty if num < 0 else duty


@dataclass
class Output:
    """Driver output: ``brake > 0`` means both half-bridges low with PWM = brake."""

    duty: int = 0
    brake: int = DUTY_MAX


class Safety:
    """The firmware's ``ipb_safety_t`` rules (see ipb_safety.h for the prose)."""

    def __init__(self, now_us=0):
        self.mode = MODE_BRAKE
        self.duty_req = 0
        self.brake_req = DUTY_MAX
        self.pressed = 0
        self.latch = 0
        self.watchdog = True
        self.fault = False
        self.homing_done = False
        self.last_cmd_us = now_us & 0xFFFFFFFF
        self.limit_count = 0

    def _requested_duty(self):
        return 0 if self.mode == MODE_BRAKE else self.duty_req

    def _away_from(self):
        d = self._requested_duty()
        return LIMIT_LEFT if d > 0 else LIMIT_RIGHT if d < 0 else 0

    def _towards(self):
        d = self._requested_duty()
        return LIMIT_RIGHT if d > 0 else LIMIT_LEFT if d < 0 else 0

    def _update_latch(self, pressed_before, count_cart):
        edge = self.pressed & ~pressed_before & 3
        want = (edge & ~self._away_from()) | (self.pressed & self._towards())
        newly = want & ~self.latch & 3
        if not newly:
            return
        self.latch |= newly
        self.limit_count = count_cart
        if self.mode == MODE_HOMING:
            target = LIMIT_RIGHT if self.duty_req > 0 else LIMIT_LEFT
            if newly & target:
                self.homing_done = True
                self.mode = MODE_BRAKE
                self.brake_req = DUTY_MAX

    def command(self, c, now_us, count_cart):
        """Apply a valid :class:`ipb_daq.protocol.Command`; False if its argument is out of range."""
        if c.type == P.CMD_SET_VOLTAGE:
            if c.supply_mv == 0:
                return False
            self.mode = MODE_DRIVE
            self.duty_req = voltage_to_duty(c.voltage_mv, c.supply_mv)
        elif c.type == P.CMD_BRAKE:
            if c.brake > DUTY_MAX:
                return False
            self.mode = MODE_BRAKE
            self.brake_req = c.brake
        elif c.type == P.CMD_CLEAR_LATCH:
            self.latch = 0
        elif c.type == P.CMD_START_HOMING:
            if c.duty == 0 or abs(c.duty) > DUTY_MAX:
                return False
            if self.mode != MODE_HOMING or self.duty_req != c.duty:
                self.homing_done = False
            self.mode = MODE_HOMING
            self.duty_req = c.duty
        else:
            return False
        self.last_cmd_us = now_us & 0xFFFFFFFF
        self.watchdog = False
        self._update_latch(self.pressed, count_cart)
        return True

    def limits(self, pressed, count_cart):
        """New switch levels (LIMIT_* bits) with the cart count at that moment."""
        before = self.pressed
        self.pressed = pressed & 3
        self._update_latch(before, count_cart)

    def tick(self, now_us, driver_fault=False):
        """Watchdog and driver fault update."""
        if ((now_us - self.last_cmd_us) & 0xFFFFFFFF) > WATCHDOG_US:
            self.watchdog = True
        self.fault = bool(driver_fault)

    def output(self):
        """The :class:`Output` the rules allow now."""
        if self.latch or self.watchdog or self.fault:
            return Output(0, DUTY_MAX)
        if self.mode == MODE_BRAKE:
            return Output(0, self.brake_req)
        return Output(self.duty_req, 0)

    def flags(self):
        """FLAG_* bits of the state."""
        out = self.output()
        f = 0
        f |= P.FLAG_LIMIT_LEFT if self.pressed & LIMIT_LEFT else 0
        f |= P.FLAG_LIMIT_RIGHT if self.pressed & LIMIT_RIGHT else 0
        f |= P.FLAG_LATCH_LEFT if self.latch & LIMIT_LEFT else 0
        f |= P.FLAG_LATCH_RIGHT if self.latch & LIMIT_RIGHT else 0
        f |= P.FLAG_DRIVER_FAULT if self.fault else 0
        f |= P.FLAG_WATCHDOG if self.watchdog else 0
        f |= P.FLAG_BRAKING if out.brake > 0 else 0
        f |= P.FLAG_HOMING if self.mode == MODE_HOMING else 0
        f |= P.FLAG_HOMING_DONE if self.homing_done else 0
        return f
