"""Tests of ipb_vision.calibration: undistortion and the track-plane homography fit."""
import numpy as np
import pytest

from ipb_sim.camera import model
from ipb_vision import calibration, config


@pytest.fixture(scope="module")
def setup():
    return model.load_setup()


@pytest.fixture(scope="module")
def cfg():
    return config.load_config()


KNOWN = np.array([[x, y] for x in (-0.6, 0.0, 0.6) for y in (0.0, -0.517)])


def test_fit_recovers_the_camera_pose_homography(setup, cfg):
    px = model.project(setup, model.plane_points(setup, KNOWN))
    h, rms = calibration.calibrate_plane(cfg, px, KNOWN)
    expected = np.linalg.inv(model.plane_to_normalized_homography(setup))
    np.testing.assert_allclose(h, expected / expected[2, 2], atol=1e-6)
    assert rms < 1e-6


@pytest.mark.parametrize("xy", [(-0.85, 0.3), (0.0, 0.517), (0.7, -0.4), (0.33, 0.0)])
def test_pixels_to_plane_inverts_the_projection(setup, cfg, xy):
    exact = cfg.with_homography(np.linalg.inv(model.plane_to_normalized_homography(setup)))
    px = model.project(setup, model.plane_points(setup, [xy]))
    np.testing.assert_allclose(calibration.pixels_to_plane(exact, px)[0], xy, atol=1e-6)


@pytest.mark.parametrize("xy", [(-0.85, 0.3), (0.0, 0.517), (0.7, -0.4)])
def test_shipped_calibration_is_within_a_millimetre(setup, cfg, xy):
    # The shipped homography was fitted from tracked centroids in rendered (noisy) frames.
    px = model.project(setup, model.plane_points(setup, [xy]))
    np.testing.assert_allclose(calibration.pixels_to_plane(cfg, px)[0], xy, atol=1e-3)


def test_inconsistent_points_raise(setup, cfg):
    px = model.project(setup, model.plane_points(setup, KNOWN))
    wrong = KNOWN.copy()
    wrong[0] += (0.1, 0.0)  # a mistyped cart position
    with pytest.raises(calibration.PlaneCalibrationError, match="disagree"):
        calibration.calibrate_plane(cfg, px, wrong)


def test_noisy_points_give_mm_level_residual(setup, cfg):
    rng = np.random.default_rng(4)
    px = model.project(setup, model.plane_points(setup, KNOWN)) + rng.normal(0.0, 0.1, (len(KNOWN), 2))
    _, rms = calibration.calibrate_plane(cfg, px, KNOWN)
    # 0.1 px at ~3.4 mm/px is ~0.3 mm.
    assert 1e-5 < rms < 1e-3


@pytest.mark.parametrize("pixels,plane,message", [
    (np.zeros((3, 2)), np.zeros((3, 2)), "at least 4"),
    (np.zeros((5, 2)), np.zeros((4, 2)), "5 pixels but 4"),
    (np.arange(10.0).reshape(5, 2), np.column_stack([np.linspace(-1, 1, 5), np.zeros(5)]), "collinear"),
    (np.full((4, 2), np.nan), KNOWN[:4], "finite"),
])
def test_bad_points_raise(cfg, pixels, plane, message):
    with pytest.raises(calibration.PlaneCalibrationError, match=message):
        calibration.calibrate_plane(cfg, pixels, plane)
