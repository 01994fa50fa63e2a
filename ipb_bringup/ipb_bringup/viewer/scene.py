"""The bench as a 3-D scene: track with its switches, cart, rod and bob (pure, no ROS, no SDK).

Frames: ``world`` is the pendulum plane seen from the camera, X along the track
(+x to the right), Z up, Y away from the camera (the 3-D panel's Z-up
convention); ``cart`` is the cart's frame, translated by ``x`` along X.  The
bob is at ``(x + l sin theta, -l cos theta)`` in the plane (the contract's
convention, ``ipb_msgs.contract``), i.e. world ``(x + l sin theta, 0, -l cos theta)``.

Entities are plain dicts in the layout of ``foxglove.SceneEntity`` (cubes,
spheres, cylinders, lines with pose, size, colour) so they serialise to JSON
unchanged and :mod:`.server` turns them into SDK messages.
"""
import math
from dataclasses import dataclass

from ipb_msgs.rig import RigError

#: Drawn sizes [m] of parts the rig file does not describe (the thesis's bench, fig. 4.x, approximately).
CART_SIZE = (0.16, 0.08, 0.09)
SWITCH_SIZE = (0.02, 0.04, 0.03)
BOB_RADIUS = 0.025
ROD_WIDTH = 0.012

GREY, DARK, STEEL, BLUE = (0.6, 0.6, 0.6, 1.0), (0.27, 0.27, 0.3, 1.0), (0.75, 0.75, 0.72, 1.0), (0.1, 0.25, 0.8, 1.0)
RED, GREEN = (0.9, 0.15, 0.1, 1.0), (0.2, 0.7, 0.25, 1.0)


class SceneError(RigError):
    """The rig lacks a dimension the scene needs."""


@dataclass(frozen=True)
class BenchGeometry:
    """Dimensions [m] of the drawn bench.

    Parameters
    ----------
    track_length : float
        Length between the limit switches [m] (rig ``track.length``).
    pendulum_length : float
        Pivot to bob [m]: the rod's length, ``2 * pendulum.com_distance`` for the
        thesis's uniform rod (0.517 m, table 4.1).
    """

    track_length: float
    pendulum_length: float

    @classmethod
    def from_rig(cls, rig):
        """Geometry of a :class:`ipb_msgs.rig.Rig` (a cart-only rig draws no pendulum)."""
        length = rig.track.get("length")
        if not length or length <= 0:
            raise SceneError(f"rig {rig.name}: track.length is needed to draw the bench")
        rod = 2.0 * rig.pendulum["com_distance"] if rig.has_pendulum else 0.0
        return cls(float(length), float(rod))


def bob_position(x, theta, length):
    """Bob centre in the pendulum plane ``(X, Y)`` [m] for cart ``x`` [m] and ``theta`` [rad]."""
    return x + length * math.sin(theta), -length * math.cos(theta)


def _pose(px=0.0, py=0.0, pz=0.0, yaw_about_y=0.0):
    """A pose dict; the rotation is about the world Y axis (into the picture) by ``yaw_about_y`` [rad]."""
    half = 0.5 * yaw_about_y
    return {"position": {"x": px, "y": py, "z": pz},
            "orientation": {"x": 0.0, "y": math.sin(half), "z": 0.0, "w": math.cos(half)}}


def _colour(rgba):
    return dict(zip("rgba", rgba))


def _cube(pose, size, rgba):
    return {"pose": pose, "size": dict(zip("xyz", size)), "color": _colour(rgba)}


def static_entities(geom, left_pressed=False, right_pressed=False):
    """The track and the two switches (red while pressed) in ``world``."""
    half = 0.5 * geom.track_length
    track = _cube(_pose(0.0, 0.0, -0.5 * CART_SIZE[2] - 0.01), (geom.track_length + 0.1, 0.04, 0.02), GREY)
    switches = [_cube(_pose(side * (half + 0.5 * SWITCH_SIZE[0]), 0.0, -0.5 * CART_SIZE[2] + 0.005), SWITCH_SIZE,
                      RED if pressed else GREEN)
                for side, pressed in ((-1, left_pressed), (1, right_pressed))]
    return [{"id": "track", "frame_id": "world", "cubes": [track]},
            {"id": "switches", "frame_id": "world", "cubes": switches}]


def moving_entities(geom, theta):
    """Cart, rod and bob in the ``cart`` frame (the transform carries ``x``)."""
    entities = [{"id": "cart", "frame_id": "cart", "cubes": [_cube(_pose(), CART_SIZE, DARK)]}]
    if geom.pendulum_length > 0:
        bx, bz = bob_position(0.0, theta, geom.pendulum_length)
        # A box long in Z, centred half-way to the bob; turning it by -theta about +Y (which points
        # away from the camera) takes its -Z end from straight down to (sin theta, 0, -cos theta).
        rod = _cube(_pose(0.5 * bx, -0.03, 0.5 * bz, -theta), (ROD_WIDTH, ROD_WIDTH, geom.pendulum_length), STEEL)
        bob = {"pose": _pose(bx, -0.03, bz), "size": dict(zip("xyz", (2 * BOB_RADIUS,) * 3)),
               "color": _colour(BLUE)}
        entities.append({"id": "pendulum", "frame_id": "cart", "cubes": [rod], "spheres": [bob]})
    return entities


def cart_transform(x):
    """``world -> cart`` transform dict for cart position ``x`` [m]."""
    return {"parent_frame_id": "world", "child_frame_id": "cart",
            "translation": {"x": float(x), "y": 0.0, "z": 0.0},
            "rotation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}


def scene(geom, x, theta, left_pressed=False, right_pressed=False):
    """``(entities, transform)`` of the bench at cart ``x`` [m], angle ``theta`` [rad]."""
    return static_entities(geom, left_pressed, right_pressed) + moving_entities(geom, theta), cart_transform(x)


def world_point(entity, transform):
    """World position of an entity's first cube/sphere (for checks and the docs' scene data)."""
    shape = (entity.get("spheres") or entity.get("cubes"))[0]
    p = shape["pose"]["position"]
    if entity["frame_id"] == "world":
        return p["x"], p["y"], p["z"]
    t = transform["translation"]
    return p["x"] + t["x"], p["y"] + t["y"], p["z"] + t["z"]
