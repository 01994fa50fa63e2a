"""Pinhole camera with OpenCV radial/tangential distortion, posed in the bench frame.

Bench frame (metres): origin at the track centre at pivot height, ``X`` along
the track to the right as seen from the camera, ``Y`` up, ``Z`` towards the
camera.  The pendulum swings in the plane ``Z = scene.pendulum_plane_z``.
Camera frame (OpenCV): ``x`` right, ``y`` down, ``z`` along the optical axis.

Distortion follows OpenCV's model (Brown-Conrady with k1, k2, p1, p2, k3):
for normalised coordinates ``(x, y)`` and ``r^2 = x^2 + y^2``::

    x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)
    y_d = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y

(the thesis's eq. 6.2 writes the same terms in pixel coordinates, which is
only right for normalised ones).
"""
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
from ipb_msgs.errors import IpbError
from ipb_msgs.safe_yaml import YamlFileError, read_yaml


class CameraConfigError(IpbError, ValueError):
    """A camera/scene description is missing a field or has an impossible value."""


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics [px] and OpenCV distortion coefficients (dimensionless)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    k1: float = 0.0
    k2: float = 0.0
    p1: float = 0.0
    p2: float = 0.0
    k3: float = 0.0

    @property
    def matrix(self):
        """3x3 camera matrix ``K``."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def dist_coeffs(self):
        """Distortion vector in OpenCV order ``(k1, k2, p1, p2, k3)``."""
        return np.array([self.k1, self.k2, self.p1, self.p2, self.k3])

    def without_distortion(self):
        """Same pinhole, distortion coefficients zeroed."""
        return Intrinsics(self.width, self.height, self.fx, self.fy, self.cx, self.cy)


@dataclass(frozen=True)
class Pose:
    """Camera position [m] in the bench frame and its yaw/pitch/roll [rad].

    With all angles zero the camera looks along ``-Z`` (at the bench), image
    ``x`` along ``+X`` and image ``y`` along ``-Y``.  Yaw turns the view to the
    right (about the camera's down axis), pitch tilts it down (about its right
    axis), roll turns the camera about its optical axis (right-handed).
    """

    position: tuple
    yaw: float = 0.0
    pitch: float = 0.0
    roll: float = 0.0

    def rotation(self):
        """Rotation ``R`` with ``p_cam = R @ (p_bench - position)``."""
        base = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
        cy_, sy_ = np.cos(self.yaw), np.sin(self.yaw)
        cp, sp = np.cos(self.pitch), np.sin(self.pitch)
        cr, sr = np.cos(self.roll), np.sin(self.roll)
        # Rotations of the camera body in its own frame (x right, y down, z forward).
        yaw_m = np.array([[cy_, 0.0, sy_], [0.0, 1.0, 0.0], [-sy_, 0.0, cy_]])
        pitch_m = np.array([[1.0, 0.0, 0.0], [0.0, cp, sp], [0.0, -sp, cp]])
        roll_m = np.array([[cr, -sr, 0.0], [sr, cr, 0.0], [0.0, 0.0, 1.0]])
        body = yaw_m @ pitch_m @ roll_m  # camera axes expressed in the unrotated camera frame
        return body.T @ base


@dataclass(frozen=True)
class Scene:
    """Geometry and colours of the rendered bench (metres, BGR 0-255)."""

    pendulum_plane_z: float = 0.0
    pendulum_length: float = 0.517
    track_length: float = 1.81
    track_z: float = -0.04
    cart_width: float = 0.16
    cart_height: float = 0.09
    rod_width: float = 0.012
    coupler_marker_radius: float = 0.02
    bob_marker_radius: float = 0.025
    marker_bgr: tuple = (200, 60, 20)
    cart_bgr: tuple = (70, 70, 75)
    rod_bgr: tuple = (190, 190, 185)
    track_bgr: tuple = (150, 150, 150)


@dataclass(frozen=True)
class CameraSetup:
    """Everything the renderer needs: intrinsics, pose, scene geometry."""

    intrinsics: Intrinsics
    pose: Pose
    scene: Scene = field(default_factory=Scene)


def default_config_path():
    """The shipped ZED 2 left camera + thesis bench description."""
    return Path(str(resources.files("ipb_sim.camera").joinpath("config/zed2_bench.yaml")))


def _require(mapping, key, where):
    if not isinstance(mapping, dict) or key not in mapping:
        raise CameraConfigError(f"{where}: missing {key!r}")
    return mapping[key]


def setup_from_dict(data):
    """Build a :class:`CameraSetup` from the YAML structure (see zed2_bench.yaml)."""
    cam = _require(data, "camera", "config")
    size = _require(cam, "image_size", "camera")
    dist = cam.get("distortion", {}) or {}
    try:
        intr = Intrinsics(int(size[0]), int(size[1]), float(cam["fx"]), float(cam["fy"]),
                          float(cam["cx"]), float(cam["cy"]),
                          **{k: float(dist.get(k, 0.0)) for k in ("k1", "k2", "p1", "p2", "k3")})
    except (KeyError, TypeError, IndexError, ValueError) as exc:
        raise CameraConfigError(f"camera: bad intrinsics ({exc})") from None
    if intr.width <= 0 or intr.height <= 0 or intr.fx <= 0 or intr.fy <= 0:
        raise CameraConfigError("camera: image size and focal lengths must be positive")
    pose_d = _require(data, "pose", "config")
    pos = _require(pose_d, "position", "pose")
    if len(pos) != 3:
        raise CameraConfigError("pose.position must be [X, Y, Z] in metres")
    pose = Pose(tuple(float(v) for v in pos), *(np.radians(float(pose_d.get(k, 0.0)))
                                                 for k in ("yaw_deg", "pitch_deg", "roll_deg")))
    scene_d = dict(data.get("scene", {}) or {})
    known = Scene.__dataclass_fields__
    unknown = set(scene_d) - set(known)
    if unknown:
        raise CameraConfigError(f"scene: unknown keys {sorted(unknown)}")
    for key, value in scene_d.items():
        scene_d[key] = tuple(int(v) for v in value) if key.endswith("bgr") else float(value)
    scene = Scene(**scene_d)
    if scene.pendulum_length <= 0 or scene.bob_marker_radius <= 0 or scene.coupler_marker_radius <= 0:
        raise CameraConfigError("scene: lengths and marker radii must be positive")
    setup = CameraSetup(intr, pose, scene)
    depth = world_to_camera(setup.pose, np.array([[0.0, 0.0, scene.pendulum_plane_z]]))[0, 2]
    if depth <= 0:
        raise CameraConfigError("pose: the bench is behind the camera")
    return setup


def load_setup(path=None):
    """Read a camera/scene YAML (default: the shipped ZED 2 bench)."""
    path = default_config_path() if path is None else Path(path)
    try:
        data = read_yaml(path)
    except YamlFileError as exc:
        raise CameraConfigError(str(exc)) from None
    return setup_from_dict(data)


def world_to_camera(pose, points):
    """Bench-frame points ``(N, 3)`` [m] to camera-frame points ``(N, 3)`` [m]."""
    pts = np.asarray(points, dtype=float)
    return (pts - np.asarray(pose.position)) @ pose.rotation().T


def distort_normalized(intr, xy):
    """Apply the OpenCV distortion to normalised coordinates ``(N, 2)``."""
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    radial = 1.0 + r2 * (intr.k1 + r2 * (intr.k2 + r2 * intr.k3))
    xd = x * radial + 2.0 * intr.p1 * x * y + intr.p2 * (r2 + 2.0 * x * x)
    yd = y * radial + intr.p1 * (r2 + 2.0 * y * y) + 2.0 * intr.p2 * x * y
    return np.stack([xd, yd], axis=1)


def project(setup, points):
    """Bench-frame points ``(N, 3)`` [m] to distorted pixel coordinates ``(N, 2)`` [px].

    Pixel centres are at integer coordinates (OpenCV convention).  Points at or
    behind the camera raise :class:`CameraConfigError`.
    """
    cam = world_to_camera(setup.pose, points)
    if np.any(cam[:, 2] <= 1e-6):
        raise CameraConfigError("point at or behind the camera")
    xy = cam[:, :2] / cam[:, 2:3]
    xyd = distort_normalized(setup.intrinsics, xy)
    intr = setup.intrinsics
    return np.stack([intr.fx * xyd[:, 0] + intr.cx, intr.fy * xyd[:, 1] + intr.cy], axis=1)


def plane_points(setup, xy, z=None):
    """Lift pendulum-plane points ``(N, 2)`` [X, Y m] to bench 3-D points (N, 3)."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    zz = setup.scene.pendulum_plane_z if z is None else z
    return np.column_stack([xy, np.full(len(xy), zz)])


def marker_positions(scene, x, theta):
    """Coupler (pivot) and bob marker centres in the pendulum plane [m], shape (2, 2).

    Follows the contract: bob at ``(x + l sin theta, -l cos theta)``.
    """
    length = scene.pendulum_length
    return np.array([[x, 0.0], [x + length * np.sin(theta), -length * np.cos(theta)]])


def plane_to_normalized_homography(setup):
    """Homography from pendulum-plane ``(X, Y)`` [m] to undistorted normalised image coords.

    For plane points ``P = (X, Y, z0)``: ``p_cam = R (P - C)``, so
    ``p_cam = [r1 r2 R([0,0,z0]-C)] [X Y 1]^T``.
    """
    rot = setup.pose.rotation()
    t = rot @ (np.array([0.0, 0.0, setup.scene.pendulum_plane_z]) - np.asarray(setup.pose.position))
    h = np.column_stack([rot[:, 0], rot[:, 1], t])
    return h / h[2, 2]
