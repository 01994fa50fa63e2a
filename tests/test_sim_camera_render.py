"""Tests of ipb_sim.camera.render: frames, ground truth, blur, noise, determinism."""
import math

import cv2
import numpy as np
import pytest

from ipb_sim.camera import model, render


@pytest.fixture(scope="module")
def setup():
    return model.load_setup()


@pytest.fixture(scope="module")
def clean(setup):
    return render.BenchRenderer(setup, exposure=0.0, noise_sigma=0.0, seed=3)


def _blue_centroid(frame, near, half=25):
    x0, y0 = int(near[0]) - half, int(near[1]) - half
    roi = frame[y0:y0 + 2 * half, x0:x0 + 2 * half]
    hsv = cv2.cvtColor(roi, cv2.COLOR_BGR2HSV)
    mask = cv2.inRange(hsv, (100, 120, 50), (130, 255, 255))
    m = cv2.moments(mask, binaryImage=True)
    return np.array([x0 + m["m10"] / m["m00"], y0 + m["m01"] / m["m00"]])


@pytest.mark.parametrize("x,theta", [(-0.6, 0.2), (0.0, 1.3), (0.55, -2.6), (0.2, math.pi)])
def test_truth_is_where_the_markers_are_drawn(clean, x, theta):
    frame, truth = clean.render([x, theta])
    assert frame.shape == (720, 1280, 3) and frame.dtype == np.uint8
    for px in (truth.coupler_px, truth.bob_px):
        np.testing.assert_allclose(_blue_centroid(frame, px), px, atol=0.15)


def test_blur_substeps_grow_with_speed(setup):
    cam = render.BenchRenderer(setup, exposure=0.008, noise_sigma=0.0, clutter=0)
    _, slow = cam.render([0.0, 0.5, 0.0, 0.0])
    _, fast = cam.render([0.0, 0.5, 0.0, math.radians(600.0)])
    assert slow.substeps == 1 and fast.substeps > 10


def test_blur_keeps_bob_centroid_at_mid_exposure(setup):
    cam = render.BenchRenderer(setup, exposure=0.008, noise_sigma=0.0, clutter=0, distractors=0)
    frame, truth = cam.render([0.0, 0.8, 0.0, math.radians(600.0)])
    # The arc's centroid lies a fraction of a pixel inside the circle, on the mid-exposure ray.
    np.testing.assert_allclose(_blue_centroid(frame, truth.bob_px), truth.bob_px, atol=0.4)


def test_same_seed_same_frames(setup):
    a = render.BenchRenderer(setup, seed=7).render([0.1, 0.4, 0.2, 1.0])[0]
    b = render.BenchRenderer(setup, seed=7).render([0.1, 0.4, 0.2, 1.0])[0]
    np.testing.assert_array_equal(a, b)


def test_noise_has_requested_sigma(setup):
    cam = render.BenchRenderer(setup, exposure=0.0, noise_sigma=3.0, clutter=0, seed=1)
    frame, _ = cam.render([0.0, 0.0])
    diff = frame[600:700, 100:400].astype(float) - cam.background[600:700, 100:400]
    assert diff.std() == pytest.approx(3.0, rel=0.1)


def test_lighting_drift_changes_brightness(setup):
    cam = render.BenchRenderer(setup, exposure=0.0, noise_sigma=0.0, lighting_drift=0.2, drift_period=4.0)
    dark = cam.render([0.0, 0.0], t=3.0)[0].mean()
    bright = cam.render([0.0, 0.0], t=1.0)[0].mean()
    assert bright / dark == pytest.approx(1.2 / 0.8, rel=0.05)


def test_render_into_buffer(clean):
    out = np.zeros((720, 1280, 3), np.uint8)
    frame, _ = clean.render([0.0, 0.0], out=out)
    assert frame is out and out.any()


@pytest.mark.parametrize("state", [[0.0], [0.0, float("nan")]])
def test_bad_state_raises(clean, state):
    with pytest.raises(model.CameraConfigError):
        clean.render(state)


def test_rolling_shutter_shows_lower_rows_later(setup):
    # Bob below the middle row, moving right: with a rolling shutter it is exposed later, so drawn further right.
    omega = math.radians(600.0)
    glob = render.BenchRenderer(setup, exposure=0.0, noise_sigma=0.0, clutter=0, distractors=0)
    roll = render.BenchRenderer(setup, exposure=0.0, noise_sigma=0.0, clutter=0, distractors=0, readout_time=0.015)
    state = [0.0, 0.0, 0.0, omega]
    (f_glob, truth), (f_roll, _) = glob.render(state), roll.render(state)
    delay = (truth.bob_px[1] - 359.5) * 0.015 / 720  # [s]
    shifted = model.project(setup, model.plane_points(setup, model.marker_positions(setup.scene, 0.0, omega * delay)))
    np.testing.assert_allclose(_blue_centroid(f_glob, truth.bob_px), truth.bob_px, atol=0.15)
    np.testing.assert_allclose(_blue_centroid(f_roll, truth.bob_px), shifted[1], atol=0.15)
    assert shifted[1][0] - truth.bob_px[0] > 1.0
