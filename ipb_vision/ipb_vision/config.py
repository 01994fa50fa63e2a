"""Tracker configuration: intrinsics, marker colour, tracking windows, track-plane homography.

The YAML layout (see ``config/zed2_synthetic.yaml``)::

    camera:   {image_size: [W, H], fx, fy, cx, cy, distortion: {k1, k2, p1, p2, k3},
               fps, readout_time}
    markers:  {hsv_low: [H, S, V], hsv_high: [H, S, V], min_area_px, max_area_px,
               pendulum_length, length_tolerance}
    tracking: {roi_size}
    plane:    {homography: 3x3, track_half_length, track_tolerance}

``plane.homography`` maps undistorted normalised image coordinates
(``cv2.undistortPoints`` output) to the pendulum plane ``(X, Y)`` [m], X along
the track to the right seen from the camera, Y up, origin at the pivot height
at the track centre.  It is written by ``ipb vision-calibrate``.
``camera.readout_time`` [s] is the rolling-shutter readout (first to last
row; 0 for a global shutter) the tracker compensates; ``camera.fps`` is the
frame rate assumed when frames come without stamps.  ``plane.track_tolerance``
[m] is how far from the track line (``Y = 0``) the coupler marker may be seen:
it identifies the coupler and is checked on every frame (default 5 mm).
"""
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

import numpy as np
import yaml
from ipb_msgs.errors import IpbError
from ipb_msgs.safe_yaml import YamlFileError, read_yaml


class TrackerConfigError(IpbError, ValueError):
    """The tracker YAML is missing a field or has an impossible value."""


@dataclass(frozen=True)
class TrackerConfig:
    """Validated tracker settings (pixels, metres, OpenCV HSV 0-179/0-255/0-255)."""

    width: int
    height: int
    camera_matrix: np.ndarray
    dist_coeffs: np.ndarray
    hsv_low: tuple
    hsv_high: tuple
    min_area_px: int
    max_area_px: int
    pendulum_length: float
    length_tolerance: float
    roi_size: int
    homography: np.ndarray
    track_half_length: float
    fps: float = 60.0
    readout_time: float = 0.0
    track_tolerance: float = 0.005

    def with_homography(self, homography):
        """Copy with another normalised-image -> plane homography."""
        h = np.asarray(homography, dtype=float)
        return replace(self, homography=h / h[2, 2])

    def to_dict(self):
        """The YAML structure of this configuration (round-trips through :func:`config_from_dict`)."""
        k = self.camera_matrix
        d = self.dist_coeffs
        return {
            "camera": {"image_size": [self.width, self.height], "fx": float(k[0, 0]), "fy": float(k[1, 1]),
                       "cx": float(k[0, 2]), "cy": float(k[1, 2]),
                       "distortion": {n: float(v) for n, v in zip(("k1", "k2", "p1", "p2", "k3"), d)},
                       "fps": self.fps, "readout_time": self.readout_time},
            "markers": {"hsv_low": list(self.hsv_low), "hsv_high": list(self.hsv_high),
                        "min_area_px": self.min_area_px, "max_area_px": self.max_area_px,
                        "pendulum_length": self.pendulum_length, "length_tolerance": self.length_tolerance},
            "tracking": {"roi_size": self.roi_size},
            "plane": {"homography": [[float(v) for v in row] for row in self.homography],
                      "track_half_length": self.track_half_length, "track_tolerance": self.track_tolerance},
        }


def default_config_path():
    """Tracker config matching the synthetic ZED 2 camera of ``ipb_sim.camera``."""
    return Path(str(resources.files("ipb_vision").joinpath("config/zed2_synthetic.yaml")))


def _section(data, key):
    value = data.get(key) if isinstance(data, dict) else None
    if not isinstance(value, dict):
        raise TrackerConfigError(f"missing section {key!r}")
    return value


def config_from_dict(data):
    """Validate the YAML structure and build a :class:`TrackerConfig`."""
    cam, markers, plane = (_section(data, k) for k in ("camera", "markers", "plane"))
    tracking = data.get("tracking", {}) or {}
    if not isinstance(tracking, dict) or not isinstance(cam.get("distortion", {}) or {}, dict):
        raise TrackerConfigError("tracking and camera.distortion must be mappings")
    try:
        width, height = (int(v) for v in cam["image_size"])
        kmat = np.array([[float(cam["fx"]), 0.0, float(cam["cx"])], [0.0, float(cam["fy"]), float(cam["cy"])],
                         [0.0, 0.0, 1.0]])
        dist = cam.get("distortion", {}) or {}
        dcoef = np.array([float(dist.get(n, 0.0)) for n in ("k1", "k2", "p1", "p2", "k3")])
        low = tuple(int(v) for v in markers["hsv_low"])
        high = tuple(int(v) for v in markers["hsv_high"])
        homography = np.array(plane["homography"], dtype=float)
        cfg = TrackerConfig(width, height, kmat, dcoef, low, high, int(markers.get("min_area_px", 12)),
                            int(markers.get("max_area_px", 4000)), float(markers["pendulum_length"]),
                            float(markers.get("length_tolerance", 0.15)), int(tracking.get("roi_size", 100)),
                            homography, float(plane.get("track_half_length", 1.0)), float(cam.get("fps", 60.0)),
                            float(cam.get("readout_time", 0.0)), float(plane.get("track_tolerance", 0.005)))
    except (KeyError, TypeError, ValueError, OverflowError) as exc:
        raise TrackerConfigError(f"bad or missing value: {exc}") from None
    numbers = (kmat, dcoef, cfg.pendulum_length, cfg.length_tolerance, cfg.fps, cfg.readout_time,
               cfg.track_half_length)
    if not all(np.all(np.isfinite(v)) for v in numbers):
        raise TrackerConfigError("camera, markers and plane values must be finite (no .nan/.inf)")
    if width <= 0 or height <= 0 or kmat[0, 0] <= 0 or kmat[1, 1] <= 0:
        raise TrackerConfigError("image size and focal lengths must be positive")
    if not cfg.fps > 0 or not 0 <= cfg.readout_time < 1.0 / cfg.fps:
        raise TrackerConfigError("camera.fps must be > 0 and 0 <= camera.readout_time < 1/fps")
    if len(low) != 3 or len(high) != 3 or any(lo > hi for lo, hi in zip(low, high)):
        raise TrackerConfigError("hsv_low/hsv_high must be 3 values each with low <= high")
    if homography.shape != (3, 3) or not np.all(np.isfinite(homography)) or abs(np.linalg.det(homography)) < 1e-12:
        raise TrackerConfigError("plane.homography must be an invertible 3x3 matrix")
    if cfg.pendulum_length <= 0 or not 0 < cfg.length_tolerance < 1:
        raise TrackerConfigError("pendulum_length must be > 0 and 0 < length_tolerance < 1")
    if not 0 < cfg.track_tolerance < cfg.pendulum_length:
        raise TrackerConfigError("plane.track_tolerance must be > 0 m and below pendulum_length")
    if cfg.roi_size < 16 or cfg.min_area_px < 1 or cfg.max_area_px <= cfg.min_area_px:
        raise TrackerConfigError("roi_size >= 16 and 1 <= min_area_px < max_area_px required")
    return cfg.with_homography(homography)


def load_config(path=None):
    """Read a tracker YAML (default: the synthetic ZED 2 camera)."""
    path = default_config_path() if path is None else Path(path)
    try:
        data = read_yaml(path)
    except YamlFileError as exc:
        raise TrackerConfigError(str(exc)) from None
    return config_from_dict(data)


def save_config(cfg, path, header=""):
    """Write ``cfg`` as YAML, with an optional comment ``header``."""
    text = "".join(f"# {line}\n" for line in header.splitlines()) + yaml.safe_dump(cfg.to_dict(), sort_keys=False)
    Path(path).write_text(text)
