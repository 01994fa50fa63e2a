"""Rig descriptions: what bench the plant model simulates.

A rig is a YAML file (schema below) or the name of a shipped preset
(``thesis``, the bench of the capstone thesis; see ``rigs/``).  Every number
is SI.  Loading validates every value and raises :class:`RigError` with one
line that names the offending key.

Schema::

    name: str
    gravity: float                      # m/s^2
    cart: {mass, viscous_friction, fixed}            # kg, N s/m, bool
    pendulum: {mass, com_distance, inertia_com, viscous_friction}   # optional
                                        # kg, m, kg m^2 about the CoM, N m s/rad
    actuator:                           # optional
      type: dc_motor                    # torque_constant N m/A, back_emf_constant V s/rad,
                                        # resistance ohm, inertia kg m^2, damping N m s/rad
                                        # (all at the output shaft), pulley_radius m,
                                        # voltage_limit V
      type: force                       # gain N per input unit, input_limit (optional)
    encoders: {counts_per_rev, cart_pulley_radius}   # counts/rev, m
    track: {length, end_stop_margin}    # m between the switches, m past a switch
    effects: [{name: ..., <parameter>: value}, ...]  # extra physics, see ipb_sim.effects (the simulator reads them; the rig only checks their shape)
"""
import copy
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import yaml

from .errors import IpbError
from .safe_yaml import YamlFileError, parse_yaml, read_yaml


class RigError(IpbError, ValueError):
    """A rig file is missing, unreadable or holds a bad value."""


# key -> (required, kind); kinds: "pos" > 0, "nonneg" >= 0, "bool", "int_pos".
_SCHEMA = {
    "cart": {"mass": (True, "pos"), "viscous_friction": (True, "nonneg"), "fixed": (False, "bool")},
    "pendulum": {"mass": (True, "pos"), "com_distance": (True, "pos"),
                 "inertia_com": (True, "nonneg"), "viscous_friction": (True, "nonneg")},
    "dc_motor": {"torque_constant": (True, "pos"), "back_emf_constant": (True, "pos"),
                 "resistance": (True, "pos"), "inertia": (True, "nonneg"),
                 "damping": (True, "nonneg"), "pulley_radius": (True, "pos"),
                 "voltage_limit": (True, "pos")},
    "force": {"gain": (True, "pos"), "input_limit": (False, "pos")},
    "encoders": {"counts_per_rev": (True, "int_pos"), "cart_pulley_radius": (False, "pos")},
    "track": {"length": (True, "pos"), "end_stop_margin": (False, "nonneg")},
}


@dataclass(frozen=True)
class Rig:
    """A validated rig; sections are plain dicts of SI values (see module docstring)."""

    name: str
    gravity: float
    cart: dict
    pendulum: dict = None
    actuator: dict = None
    encoders: dict = field(default_factory=dict)
    track: dict = field(default_factory=dict)
    effects: tuple = ()
    source: str = ""

    @property
    def has_pendulum(self):
        return self.pendulum is not None

    @property
    def cart_fixed(self):
        return bool(self.cart.get("fixed", False))

    @property
    def voltage_limit(self):
        """Input saturation in input units (V for a DC motor), ``inf`` if none."""
        if self.actuator is None:
            return math.inf
        if self.actuator["type"] == "dc_motor":
            return self.actuator["voltage_limit"]
        return self.actuator.get("input_limit", math.inf)

    @property
    def cart_pulley_radius(self):
        """Radius [m] of the pulley the cart encoder turns with."""
        return self.encoders["cart_pulley_radius"]

    def to_dict(self):
        """Plain-dict form, loadable again by :func:`rig_from_dict`."""
        out = {"name": self.name, "gravity": self.gravity, "cart": dict(self.cart)}
        for key in ("pendulum", "actuator"):
            if getattr(self, key) is not None:
                out[key] = dict(getattr(self, key))
        out["encoders"] = dict(self.encoders)
        out["track"] = dict(self.track)
        out["effects"] = [dict(e) for e in self.effects]
        return out

    def with_overrides(self, overrides):
        """A new rig with dotted keys replaced, e.g. ``{"cart.mass": 0.8}``.

        ``effects`` may be given whole as a list of dicts.
        """
        data = copy.deepcopy(self.to_dict())
        for dotted, value in overrides.items():
            parts = dotted.split(".")
            node = data
            for part in parts[:-1]:
                if not isinstance(node.get(part), dict):
                    raise RigError(f"rig override {dotted!r}: no section {part!r}")
                node = node[part]
            node[parts[-1]] = value
        return rig_from_dict(data, source=self.source)

    def save(self, path, header=""):
        """Write the rig as YAML (``header`` lines become comments)."""
        text = "".join(f"# {line}\n" for line in header.splitlines())
        text += yaml.safe_dump(self.to_dict(), sort_keys=False)
        Path(path).write_text(text)


def _check_value(where, key, value, kind):
    if kind == "bool":
        if not isinstance(value, bool):
            raise RigError(f"{where}.{key} must be true or false, got {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise RigError(f"{where}.{key} must be a number, got {value!r}")
    raw, value = value, float(value)
    if not math.isfinite(value):
        raise RigError(f"{where}.{key} must be finite, got {raw!r}")
    if kind in ("pos", "int_pos") and value <= 0:
        raise RigError(f"{where}.{key} must be positive, got {raw!r}")
    if kind == "nonneg" and value < 0:
        raise RigError(f"{where}.{key} must not be negative, got {raw!r}")
    if kind == "int_pos":
        if value != int(value):
            raise RigError(f"{where}.{key} must be a whole number, got {raw!r}")
        return int(value)
    return value


def _check_section(where, data, schema_key):
    if not isinstance(data, dict):
        raise RigError(f"{where} must be a mapping, got {data!r}")
    schema = _SCHEMA[schema_key]
    out = {}
    for key, (required, kind) in schema.items():
        if key not in data:
            if required:
                raise RigError(f"{where}.{key} is missing")
            continue
        out[key] = _check_value(where, key, data[key], kind)
    unknown = set(data) - set(schema) - {"type"}
    if unknown:
        raise RigError(f"{where}.{sorted(unknown)[0]} is not a known key (known: {', '.join(schema)})")
    return out


def rig_from_dict(data, source="<dict>"):
    """Validate a rig mapping and return a :class:`Rig`."""
    try:
        return _rig_from_dict(data)
    except RigError as exc:
        raise RigError(f"rig {source}: {exc}") from None


def _rig_from_dict(data):
    if not isinstance(data, dict):
        raise RigError("top level must be a mapping")
    for key in ("cart", "encoders", "track", "gravity"):
        if key not in data:
            raise RigError(f"{key} is missing")
    unknown = set(data) - {"name", "gravity", "cart", "pendulum", "actuator", "encoders", "track", "effects"}
    if unknown:
        raise RigError(f"{sorted(unknown)[0]} is not a known section")
    gravity = _check_value("rig", "gravity", data["gravity"], "pos")
    cart = _check_section("cart", data["cart"], "cart")
    cart.setdefault("fixed", False)
    pendulum = None
    if data.get("pendulum") is not None:
        pendulum = _check_section("pendulum", data["pendulum"], "pendulum")
    actuator = None
    if data.get("actuator") is not None:
        act = data["actuator"]
        kind = act.get("type") if isinstance(act, dict) else None
        if kind not in ("dc_motor", "force"):
            raise RigError(f"actuator.type must be dc_motor or force, got {kind!r}")
        actuator = {"type": kind, **_check_section("actuator", act, kind)}
    encoders = _check_section("encoders", data["encoders"], "encoders")
    if "cart_pulley_radius" not in encoders:
        if actuator is None or actuator["type"] != "dc_motor":
            raise RigError("encoders.cart_pulley_radius is missing (no dc_motor pulley to default to)")
        encoders["cart_pulley_radius"] = actuator["pulley_radius"]
    track = _check_section("track", data["track"], "track")
    track.setdefault("end_stop_margin", 0.0)
    effects = data.get("effects") or []
    if not isinstance(effects, list) or not all(isinstance(e, dict) and "name" in e for e in effects):
        raise RigError("effects must be a list of mappings with a 'name'")
    if pendulum is None and cart["fixed"]:
        raise RigError("cart.fixed with no pendulum leaves nothing to simulate")
    return Rig(name=str(data.get("name", "unnamed")), gravity=gravity, cart=cart,
               pendulum=pendulum, actuator=actuator, encoders=encoders, track=track,
               effects=tuple(dict(e) for e in effects))


def preset_names():
    """Names of the rigs shipped in ``ipb_msgs/rigs``."""
    folder = resources.files("ipb_msgs").joinpath("rigs")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def load_rig(name_or_path="thesis"):
    """Load a preset by name or a rig YAML by path; raises :class:`RigError`.

    A file is read with :func:`ipb_msgs.safe_yaml.read_yaml`: at most 1 MiB of
    UTF-8 text, no YAML aliases.
    """
    if isinstance(name_or_path, Rig):
        return name_or_path
    text_source = str(name_or_path)
    path = Path(text_source)
    try:
        if not path.suffix and not path.exists():
            if text_source not in preset_names():
                raise RigError(f"rig {text_source!r}: no such preset (have: {', '.join(preset_names())})")
            data = parse_yaml(resources.files("ipb_msgs").joinpath(f"rigs/{text_source}.yaml").read_text(),
                              text_source)
        else:
            data = read_yaml(path)
    except YamlFileError as exc:
        raise RigError(f"rig {exc}") from None
    return rig_from_dict(data, source=text_source)
