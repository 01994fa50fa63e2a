"""ipb_bringup.viewer.scene: the bench's 3-D entities (closed-form positions)."""
import math

import pytest

from ipb_bringup.viewer import scene
from ipb_msgs.rig import load_rig


@pytest.fixture
def geom():
    return scene.BenchGeometry.from_rig(load_rig("thesis"))


def test_geometry_from_the_thesis_rig(geom):
    assert geom.track_length == pytest.approx(1.48)
    assert geom.pendulum_length == pytest.approx(0.517)  # 2 x com_distance 0.2585 (table 4.1)


@pytest.mark.parametrize("x,theta", [(0.0, 0.0), (0.3, math.pi), (-0.5, 0.7), (0.2, -2.0)])
def test_bob_is_at_the_contract_position(geom, x, theta):
    entities, tf = scene.scene(geom, x, theta)
    pend = next(e for e in entities if e["id"] == "pendulum")
    bx, by, bz = scene.world_point(pend | {"cubes": []}, tf)
    assert (bx, bz) == pytest.approx(scene.bob_position(x, theta, 0.517))
    assert (bx, bz) == pytest.approx((x + 0.517 * math.sin(theta), -0.517 * math.cos(theta)))
    rod = pend["cubes"][0]
    q = rod["pose"]["orientation"]
    # The rod box's -Z axis rotated by its quaternion points from the pivot to the bob.
    angle = 2 * math.atan2(q["y"], q["w"])
    assert (-math.sin(angle), -math.cos(angle)) == pytest.approx((math.sin(theta), -math.cos(theta)))
    assert tf["translation"]["x"] == x and tf["child_frame_id"] == "cart"


@pytest.mark.parametrize("left,right", [(False, False), (True, False), (False, True)])
def test_switches_sit_at_the_track_ends_and_turn_red(geom, left, right):
    entities, _ = scene.scene(geom, 0.0, 0.0, left, right)
    switches = next(e for e in entities if e["id"] == "switches")["cubes"]
    xs = [s["pose"]["position"]["x"] for s in switches]
    assert xs[0] < -0.74 < 0.74 < xs[1]
    assert [s["color"]["r"] > 0.8 for s in switches] == [left, right]


def test_cart_only_rig_draws_no_pendulum():
    rig = load_rig("thesis")
    cart_only = scene.BenchGeometry(rig.track["length"], 0.0)
    ids = [e["id"] for e in scene.scene(cart_only, 0.0, 0.0)[0]]
    assert "pendulum" not in ids and "cart" in ids


def test_rig_without_track_length_is_refused():
    rig = load_rig("thesis")
    with pytest.raises(scene.SceneError, match="track.length"):
        scene.BenchGeometry.from_rig(type(rig)(**{**rig.__dict__, "track": {}}))
