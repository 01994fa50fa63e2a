"""The lab panel's control requests, validated on the server (pure Python).

Each request is a JSON object ``{"client": ID, "name": WHO, "action": A, ...}`` POSTed to
``/lab/act``; :func:`parse` turns its bytes into a :class:`Request` or raises
:class:`LabRequestError` with a sentence for the page.  Nothing reaches the graph unless it
passed: NaN, +-inf, strings where numbers belong, out-of-range values, unknown laws and actions,
oversized or malformed bodies are refused here.  What the controller node itself refuses (a
value outside a parameter's declared range, a gain the law rejects) comes back with the node's
reason.
"""
import json
import math
import re
from dataclasses import dataclass, field

from ipb_msgs.errors import IpbError

#: Largest request body [bytes].
MAX_BODY = 16 * 1024
#: Largest list value (a gain vector) and string value.
MAX_LIST, MAX_STRING = 64, 256
#: Largest tap on the rod the panel sends [rad/s] (the plant node's own cap is ipb_sim's MAX_TAP).
MAX_TAP = 20.0
#: Largest voltage pulse [V] and its duration range [s] (ipb_sim.bench's MAX_PULSE_V, MAX_PULSE_S).
MAX_PULSE_V = 24.0
PULSE_SECONDS = (0.002, 2.0)
#: Cart set point range [m] (the laws' x_ref range).
SETPOINT_RANGE = (-1.0, 1.0)
#: A step experiment's observation window [s].
STEP_WINDOW = (1.0, 30.0)
RECORDING_NAME = re.compile(r"^[A-Za-z0-9_-]{1,64}$")
PARAM_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.]{0,127}$")
ACTIONS = ("claim", "law", "param", "arm", "setpoint", "tap", "pulse", "step", "record_start", "record_stop",
           "diagnose")


class LabRequestError(IpbError, ValueError):
    """A control request that is malformed or holds a bad value (HTTP 400 or 413)."""

    def __init__(self, reason, code=400):
        super().__init__(reason)
        self.code = code


@dataclass
class Request:
    """A validated control request: who sent it, what to do, and its clean arguments."""

    client: str
    name: str
    action: str
    args: dict = field(default_factory=dict)
    takeover: bool = False


def finite(value, what, lo=-math.inf, hi=math.inf):
    """``value`` as a float if it is a finite JSON number in ``[lo, hi]``, else LabRequestError."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise LabRequestError(f"{what} must be a number, got {value!r}"[:300])
    value = float(value)
    if not math.isfinite(value):
        raise LabRequestError(f"{what} must be finite, got {value!r}")
    if not lo <= value <= hi:
        raise LabRequestError(f"{what} must be within [{lo:g}, {hi:g}], got {value:g}")
    return value


def parameter_value(value, what="value"):
    """A parameter value the panel may send: bool, finite number, short string, list of numbers."""
    if isinstance(value, bool):
        return value
    if isinstance(value, (int, float)):
        return int(value) if isinstance(value, int) else finite(value, what)
    if isinstance(value, str):
        if len(value) > MAX_STRING:
            raise LabRequestError(f"{what}: a string of at most {MAX_STRING} characters")
        return value
    if isinstance(value, list):
        if len(value) > MAX_LIST:
            raise LabRequestError(f"{what}: at most {MAX_LIST} numbers")
        return [finite(v, f"{what}[{i}]") for i, v in enumerate(value)]
    raise LabRequestError(f"{what} must be a number, a boolean, a string or a list of numbers")


def _recording(body):
    name = body.get("recording")
    if not isinstance(name, str) or not RECORDING_NAME.match(name):
        raise LabRequestError("recording name: 1-64 letters, digits, '-' or '_'")
    return name


def _args(action, body, laws):
    if action == "law":
        law = body.get("law")
        if not isinstance(law, str) or law not in laws:
            raise LabRequestError(f"unknown law {str(law)[:64]!r} (installed: {', '.join(sorted(laws))})")
        return {"law": law}
    if action == "param":
        name = body.get("param")
        if not isinstance(name, str) or not PARAM_NAME.match(name):
            raise LabRequestError("param must be a parameter name")
        return {"param": name, "value": parameter_value(body.get("value"), name)}
    if action == "arm":
        if not isinstance(body.get("armed"), bool):
            raise LabRequestError("armed must be true or false")
        return {"armed": body["armed"]}
    if action == "setpoint":
        return {"x": finite(body.get("x"), "set point [m]", *SETPOINT_RANGE)}
    if action in ("tap", "pulse", "step"):
        kind = action if action != "step" else body.get("disturbance", "tap")
        if kind == "tap":
            out = {"rad_s": finite(body.get("rad_s"), "tap [rad/s]", -MAX_TAP, MAX_TAP)}
        elif kind == "pulse":
            out = {"volts": finite(body.get("volts"), "pulse [V]", -MAX_PULSE_V, MAX_PULSE_V),
                   "seconds": finite(body.get("seconds"), "pulse duration [s]", *PULSE_SECONDS)}
        else:
            raise LabRequestError(f"disturbance must be 'tap' or 'pulse', got {str(kind)[:64]!r}")
        if action == "step":
            out["window_s"] = finite(body.get("window_s", 5.0), "window [s]", *STEP_WINDOW)
        return out
    if action == "record_start":
        return {"recording": _recording(body)}
    if action == "diagnose":
        effects = body.get("effects", [])
        if not (isinstance(effects, list) and len(effects) <= 32
                and all(isinstance(e, str) and PARAM_NAME.match(e) for e in effects)):
            raise LabRequestError("effects must be a list of effect names")
        return {"recording": _recording(body), "effects": effects}
    return {}


def parse(data, laws):
    """The :class:`Request` in the body ``data`` (bytes); ``laws``: the installed law names."""
    if len(data) > MAX_BODY:
        raise LabRequestError(f"request larger than {MAX_BODY} bytes", code=413)
    try:
        body = json.loads(data, parse_constant=lambda c: math.nan)
    except (ValueError, UnicodeDecodeError) as exc:
        raise LabRequestError(f"malformed JSON: {exc}"[:200]) from None
    if not isinstance(body, dict):
        raise LabRequestError("the request must be a JSON object")
    action = body.get("action")
    if action not in ACTIONS:
        raise LabRequestError(f"unknown action {str(action)[:64]!r} (known: {', '.join(ACTIONS)})")
    client = body.get("client")
    if not isinstance(client, str) or not 0 < len(client) <= 64:
        raise LabRequestError("client must be a string of 1-64 characters")
    name = body.get("name") if isinstance(body.get("name"), str) and body.get("name") else client
    return Request(client, name[:64], action, _args(action, body, laws), body.get("takeover") is True)
