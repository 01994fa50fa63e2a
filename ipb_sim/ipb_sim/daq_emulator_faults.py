"""Wiring and hardware faults the firmware emulator can inject (a bench on its first day).

A :class:`FaultSpec` is parsed from a comma-separated string (the
emulator's ``--fault`` option) or a YAML mapping with the same keys::

    swap_cart_encoder            cart encoder channels A/B swapped (counts run backwards)
    swap_pendulum_encoder        pendulum encoder channels swapped
    cart_cpr=N                   the cart encoder really has N x4 counts/rev (not the rig's)
    pendulum_cpr=N               the pendulum encoder really has N x4 counts/rev
    reverse_motor                motor leads reversed (+V drives the cart to -x)
    dead_limit=left|right        that switch never reports pressed (broken wire)
    stuck_limit=left|right       that switch always reports pressed (shorted, jammed)
    swap_limits                  left and right switch inputs swapped
    belt_slip=8N                 above 8 N of belt force the belt skips one GT2 tooth (2 mm)
                                 on the encoder pulley: the cart count loses track of the cart
    deadband=0.8V                the drive does not move for |V| <= 0.8 V (static friction)
    motor_seed=S                 the motor's constants differ from the rig's: each of Kt, Kb,
                                 Ra, Jm, Dm drawn uniformly within +-motor_spread (default 0.3)
                                 of the rig's value with seed S (hidden from the host)

:meth:`FaultSpec.names` lists the faults as the bench check names them.
"""
import math
import re
from dataclasses import dataclass, field, fields, replace

import numpy as np

from ipb_msgs.errors import IpbError

#: One GT2 belt tooth [m] (2 mm pitch, the thesis's belt, section 4.2.2).
GT2_PITCH = 0.002

#: The motor constants a ``motor_seed`` redraws (rig actuator keys).
MOTOR_KEYS = ("torque_constant", "back_emf_constant", "resistance", "inertia", "damping")


class FaultSpecError(IpbError, ValueError):
    """A fault specification that cannot be parsed."""


@dataclass(frozen=True)
class FaultSpec:
    """Faults of an emulated bench (all off by default: a healthy bench)."""

    swap_cart_encoder: bool = False
    swap_pendulum_encoder: bool = False
    cart_cpr: int = 0
    pendulum_cpr: int = 0
    reverse_motor: bool = False
    dead_limit: tuple = ()
    stuck_limit: tuple = ()
    swap_limits: bool = False
    belt_slip: float = 0.0
    deadband: float = 0.0
    motor_seed: int = -1
    motor_spread: float = 0.3
    motor: dict = field(default_factory=dict)

    def names(self):
        """The faults as the bench check names them (sorted)."""
        out = [k for k in ("swap_cart_encoder", "swap_pendulum_encoder", "reverse_motor", "swap_limits")
               if getattr(self, k)]
        out += [k for k in ("cart_cpr", "pendulum_cpr") if getattr(self, k)]
        out += [f"dead_limit_{s}" for s in self.dead_limit] + [f"stuck_limit_{s}" for s in self.stuck_limit]
        out += [k for k in ("belt_slip", "deadband") if getattr(self, k) > 0]
        if self.motor_seed >= 0 or self.motor:
            out.append("motor_constants")
        return sorted(out)

    def merged(self, other):
        """Both specs' faults together (``other`` wins on scalar conflicts)."""
        kw = {}
        for f in fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            if isinstance(a, tuple):
                kw[f.name] = tuple(sorted(set(a) | set(b)))
            elif isinstance(a, dict):
                kw[f.name] = {**a, **b}
            else:
                kw[f.name] = b if b != f.default else a
        return FaultSpec(**kw)

    def true_rig(self, rig):
        """The rig the emulated hardware really is: hidden motor constants applied."""
        act = rig.actuator
        if act is None or act.get("type") != "dc_motor" or not (self.motor_seed >= 0 or self.motor):
            return rig
        over = {}
        if self.motor_seed >= 0:
            rng = np.random.default_rng(self.motor_seed)
            factors = rng.uniform(1 - self.motor_spread, 1 + self.motor_spread, len(MOTOR_KEYS))
            over = {f"actuator.{k}": act[k] * float(f) for k, f in zip(MOTOR_KEYS, factors)}
        over.update({f"actuator.{k}": float(v) for k, v in self.motor.items()})
        return rig.with_overrides(over)


_FLAGS = ("swap_cart_encoder", "swap_pendulum_encoder", "reverse_motor", "swap_limits")
_UNITS = {"belt_slip": "n", "deadband": "v"}


def _number(key, text):
    text = str(text).strip().lower()
    unit = _UNITS.get(key)
    if unit and text.endswith(unit):
        text = text[:-1]
    try:
        value = float(text)
    except ValueError:
        raise FaultSpecError(f"fault {key}={text!r}: not a number") from None
    if not (math.isfinite(value) and value > 0):
        raise FaultSpecError(f"fault {key} must be > 0, got {text!r}")
    return value


def _side(key, text):
    sides = tuple(sorted(s.strip().lower() for s in re.split(r"[+/ ]", str(text)) if s.strip()))
    if not sides or any(s not in ("left", "right") for s in sides):
        raise FaultSpecError(f"fault {key}={text!r}: use left or right")
    return sides


def fault_from_mapping(data):
    """A :class:`FaultSpec` from ``{key: value}`` (YAML form; a flag's value is true)."""
    if not isinstance(data, dict):
        raise FaultSpecError(f"a fault file must be a mapping, got {type(data).__name__}")
    kw = {}
    for key, value in data.items():
        if key in _FLAGS:
            if not isinstance(value, bool):
                raise FaultSpecError(f"fault {key} must be true or false, got {value!r}")
            kw[key] = value
        elif key in ("cart_cpr", "pendulum_cpr", "motor_seed"):
            if isinstance(value, bool) or not isinstance(value, int) or value < (0 if key == "motor_seed" else 1):
                raise FaultSpecError(f"fault {key} must be a whole number >= "
                                     f"{0 if key == 'motor_seed' else 1}, got {value!r}")
            kw[key] = int(value)
        elif key in ("belt_slip", "deadband", "motor_spread"):
            kw[key] = _number(key, value)
        elif key in ("dead_limit", "stuck_limit"):
            kw[key] = _side(key, value)
        elif key == "motor":
            if not isinstance(value, dict) or set(value) - set(MOTOR_KEYS):
                raise FaultSpecError(f"fault motor must map some of {', '.join(MOTOR_KEYS)} to values")
            kw[key] = {k: _number(k, v) for k, v in value.items()}
        else:
            raise FaultSpecError(f"unknown fault {key!r} (known: {', '.join(f.name for f in fields(FaultSpec))})")
    spec = FaultSpec(**kw)
    if set(spec.dead_limit) & set(spec.stuck_limit):
        raise FaultSpecError("a limit switch cannot be both dead and stuck")
    return spec


def parse_faults(text):
    """A :class:`FaultSpec` from ``"swap_pendulum_encoder,belt_slip=8N"`` or a YAML file path."""
    text = (text or "").strip()
    if not text or text == "none":
        return FaultSpec()
    if text.endswith((".yaml", ".yml")):
        from ipb_msgs.safe_yaml import YamlFileError, read_yaml
        try:
            return fault_from_mapping(read_yaml(text) or {})
        except YamlFileError as exc:
            raise FaultSpecError(f"fault file {exc}") from None
    data = {}
    for item in text.split(","):
        key, eq, value = item.strip().partition("=")
        if not key:
            continue
        if key in data and key in ("dead_limit", "stuck_limit"):
            value = f"{data[key]}+{value}"
        data[key] = (int(value) if value.strip().isdigit() else value) if eq else True
    return fault_from_mapping(data)


def with_motor(spec, seed, spread=0.3):
    """``spec`` plus hidden motor constants drawn with ``seed``."""
    return replace(spec, motor_seed=int(seed), motor_spread=float(spread))


class FaultedHardware:
    """What the faults do between the plant and the firmware's inputs.

    Parameters
    ----------
    spec : FaultSpec
    rig : Rig
        The rig the host believes (its encoder counts per revolution).
    """

    def __init__(self, spec, rig):
        self.spec = spec
        cpr = rig.encoders["counts_per_rev"]
        self.cart_ratio = (spec.cart_cpr or cpr) / cpr
        self.pend_ratio = (spec.pendulum_cpr or cpr) / cpr
        self.tooth_counts = int(round(GT2_PITCH / (2 * math.pi * rig.cart_pulley_radius / cpr)
                                      * self.cart_ratio))
        self.cart_slip = 0          # counts the cart encoder lost to belt slip
        self._slipping = False

    def drive_voltage(self, volts):
        """Armature voltage [V] the plant sees for a driven terminal voltage ``volts``."""
        v = -volts if self.spec.reverse_motor else volts
        d = self.spec.deadband
        return math.copysign(max(abs(v) - d, 0.0), v) if d > 0 else v

    def counts(self, cart, pend):
        """Counts the decoders see for positions ``(cart, pend)`` in counts of the rig's resolution."""
        c = math.floor(cart * self.cart_ratio) + self.cart_slip
        p = math.floor(pend * self.pend_ratio)
        if self.spec.swap_cart_encoder:
            c = -c
        if self.spec.swap_pendulum_encoder:
            p = -p
        return c, p

    def belt_force(self, force):
        """Belt force [N] this step: a rise above ``belt_slip`` skips one tooth."""
        limit = self.spec.belt_slip
        if limit <= 0:
            return
        over = abs(force) > limit
        if over and not self._slipping:
            self.cart_slip -= int(math.copysign(self.tooth_counts, force))
        self._slipping = over

    def pressed(self, left, right):
        """Switch levels the firmware reads for physical levels ``(left, right)``."""
        levels = {"left": left, "right": right}
        for side in self.spec.dead_limit:
            levels[side] = False
        for side in self.spec.stuck_limit:
            levels[side] = True
        if self.spec.swap_limits:
            levels = {"left": levels["right"], "right": levels["left"]}
        return levels["left"], levels["right"]
