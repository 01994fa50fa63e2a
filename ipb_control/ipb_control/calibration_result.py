"""The calibration result as it travels on ``/ipb/calibration/result``.

A JSON object in a latched ``std_msgs/String`` (ament_python packages cannot
define message types; the fields are few and self-describing)::

    {"track_length_m": 1.48, "track_length_counts": 39270,
     "x_offset_m": 0.0012, "soft_limits_m": [-0.69, 0.69]}

``x_offset_m`` is added to the raw JointState ``x`` to put 0 at the track
centre; ``soft_limits_m`` are in the corrected frame.
"""
import json
import math
from dataclasses import asdict, dataclass
from ipb_msgs.errors import IpbError

#: Latched std_msgs/String with the JSON result.
RESULT_TOPIC = "/ipb/calibration/result"
#: Latched std_msgs/String with the homing phase and message.
STATUS_TOPIC = "/ipb/calibration/status"


class CalibrationResultError(IpbError, ValueError):
    """A calibration result message is malformed."""


@dataclass(frozen=True)
class CalibrationResult:
    """Track length [m] and [counts], x offset [m], soft limits (min, max) [m]."""

    track_length_m: float
    track_length_counts: int
    x_offset_m: float
    soft_limits_m: tuple

    def to_json(self):
        data = asdict(self)
        data["soft_limits_m"] = list(self.soft_limits_m)
        return json.dumps(data)

    @classmethod
    def from_json(cls, text):
        try:
            data = json.loads(text)
            out = cls(track_length_m=float(data["track_length_m"]),
                      track_length_counts=int(data["track_length_counts"]),
                      x_offset_m=float(data["x_offset_m"]),
                      soft_limits_m=tuple(float(v) for v in data["soft_limits_m"]))
        except (ValueError, KeyError, TypeError) as exc:
            raise CalibrationResultError(f"bad calibration result {text!r}: {exc}") from None
        lo, hi = out.soft_limits_m
        if not (math.isfinite(out.x_offset_m) and math.isfinite(lo) and math.isfinite(hi) and lo < hi
                and out.track_length_m > 0):
            raise CalibrationResultError(f"bad calibration result {text!r}: values out of range")
        return out
