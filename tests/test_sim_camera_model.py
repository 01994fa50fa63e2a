"""Tests of ipb_sim.camera.model: projection, distortion, pose, homography, config errors."""
import math

import cv2
import numpy as np
import pytest

from ipb_sim.camera import model


@pytest.fixture(scope="module")
def setup():
    return model.load_setup()


def test_shipped_config_has_thesis_zed2_intrinsics(setup):
    intr = setup.intrinsics
    assert (intr.width, intr.height) == (1280, 720)
    assert (intr.fx, intr.fy, intr.cx, intr.cy) == (528.26, 527.99, 645.525, 356.9645)
    np.testing.assert_array_equal(intr.dist_coeffs, [-0.0421708, 0.0113528, 5.9933e-5, -0.000815951, -0.00532588])


@pytest.mark.parametrize("yaw,pitch,roll", [(0, 0, 0), (5, -3, 2), (-10, 8, -4)])
def test_projection_matches_opencv(setup, yaw, pitch, roll):
    pose = model.Pose((0.1, 0.2, 1.7), *np.radians([yaw, pitch, roll]))
    pts = np.array([[x, y, z] for x in (-0.9, 0.0, 0.9) for y in (-0.5, 0.0, 0.5) for z in (-0.05, 0.0)])
    cam = model.CameraSetup(setup.intrinsics, pose)
    rvec, _ = cv2.Rodrigues(pose.rotation())
    tvec = -pose.rotation() @ np.array(pose.position)
    expected, _ = cv2.projectPoints(pts, rvec, tvec, setup.intrinsics.matrix, setup.intrinsics.dist_coeffs)
    np.testing.assert_allclose(model.project(cam, pts), expected[:, 0], atol=1e-9)


def test_zero_angles_pinhole_closed_form(setup):
    # Camera at (0, 0, 2) looking at -Z, no distortion: u = cx + fx X / 2, v = cy - fy Y / 2.
    cam = model.CameraSetup(setup.intrinsics.without_distortion(), model.Pose((0.0, 0.0, 2.0)))
    uv = model.project(cam, np.array([[0.4, 0.2, 0.0]]))[0]
    intr = setup.intrinsics
    np.testing.assert_allclose(uv, [intr.cx + intr.fx * 0.2, intr.cy - intr.fy * 0.1])


@pytest.mark.parametrize("angle_deg,axis_sign", [(10.0, 1), (-10.0, -1)])
def test_positive_pitch_tilts_view_down(setup, angle_deg, axis_sign):
    # Tilting down moves the point at camera height up in the image (smaller v).
    cam = model.CameraSetup(setup.intrinsics.without_distortion(),
                            model.Pose((0.0, 0.0, 2.0), pitch=math.radians(angle_deg)))
    v = model.project(cam, np.array([[0.0, 0.0, 0.0]]))[0, 1]
    assert axis_sign * (setup.intrinsics.cy - v) > 0


def test_homography_maps_plane_to_normalized_undistorted(setup):
    xy = np.array([[-0.7, 0.0], [0.3, -0.517], [0.0, 0.4]])
    h = model.plane_to_normalized_homography(setup)
    mapped = cv2.perspectiveTransform(xy.reshape(-1, 1, 2), h)[:, 0]
    px = model.project(setup, model.plane_points(setup, xy))
    und = cv2.undistortPoints(px.reshape(-1, 1, 2), setup.intrinsics.matrix, setup.intrinsics.dist_coeffs,
                              criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-12))[:, 0]
    np.testing.assert_allclose(mapped, und, atol=1e-9)


@pytest.mark.parametrize("theta,expected", [(0.0, (0.1, -0.517)), (math.pi / 2, (0.617, 0.0)),
                                            (math.pi, (0.1, 0.517))])
def test_marker_positions_follow_contract(setup, theta, expected):
    pivot, bob = model.marker_positions(setup.scene, 0.1, theta)
    np.testing.assert_allclose(pivot, [0.1, 0.0])
    np.testing.assert_allclose(bob, expected, atol=1e-12)


@pytest.mark.parametrize("mutate,message", [
    (lambda d: d.pop("camera"), "missing 'camera'"),
    (lambda d: d["camera"].update(fx=-1.0), "positive"),
    (lambda d: d["pose"].update(position=[0.0, 0.0]), "position"),
    (lambda d: d["pose"].update(position=[0.0, 0.0, -2.0]), "behind"),
    (lambda d: d["scene"].update(colour_of_sky=1), "unknown keys"),
])
def test_bad_config_raises(mutate, message):
    import yaml
    data = yaml.safe_load(model.default_config_path().read_text())
    mutate(data)
    with pytest.raises(model.CameraConfigError, match=message):
        model.setup_from_dict(data)


def test_missing_file_raises(tmp_path):
    with pytest.raises(model.CameraConfigError, match="cannot read"):
        model.load_setup(tmp_path / "nope.yaml")
