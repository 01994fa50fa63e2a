"""Tests of ipb_vision.tracker on frames of the synthetic camera (distortion on)."""
import dataclasses
import math
import tracemalloc

import cv2
import numpy as np
import pytest

from ipb_sim.camera import model, render
from ipb_sim.camera.image_msg import bgr_to_yuyv
from ipb_vision import config, tracker


@pytest.fixture(scope="module")
def cfg():
    return config.load_config()


@pytest.fixture(scope="module")
def camera():
    return render.BenchRenderer(model.load_setup(), exposure=0.008, noise_sigma=2.0, seed=11)


def _hide(frame, truth, renderer, which, radius=14):
    """Paint the background back over a marker (an occlusion)."""
    u, v = (int(round(c)) for c in getattr(truth, which + "_px"))
    frame[v - radius:v + radius, u - radius:u + radius] = renderer.background[v - radius:v + radius,
                                                                              u - radius:u + radius]


@pytest.mark.parametrize("x", [-0.6, 0.0, 0.6])
@pytest.mark.parametrize("theta_deg", [0.0, 35.0, -80.0, 135.0, 180.0])
def test_angle_and_cart_from_a_single_frame(cfg, camera, x, theta_deg):
    frame, truth = camera.render([x, math.radians(theta_deg), 0.0, 0.0])
    res = tracker.MarkerTracker(cfg).process(frame)
    assert res.ok, res.reason
    assert res.search == ("full", "full")
    np.testing.assert_allclose(res.coupler_px, truth.coupler_px, atol=0.3)
    np.testing.assert_allclose(res.bob_px, truth.bob_px, atol=0.3)
    assert math.degrees(math.remainder(res.theta - truth.theta, 2 * math.pi)) == pytest.approx(0.0, abs=0.3)
    assert res.x == pytest.approx(x, abs=0.002)


def test_positive_theta_puts_bob_right_of_pivot(cfg, camera):
    frame, _ = camera.render([0.0, 0.4])
    res = tracker.MarkerTracker(cfg).process(frame)
    assert res.theta > 0 and res.bob_px[0] > res.coupler_px[0]


def test_fast_swing_stays_in_the_windows(cfg, camera):
    trk = tracker.MarkerTracker(cfg)
    omega = math.radians(600.0)
    errors = []
    for k in range(30):
        theta = 0.3 + omega * k / 60.0
        frame, truth = camera.render([0.0, theta, 0.0, omega], t=k / 60.0)
        res = trk.process(frame)
        assert res.ok, res.reason
        errors.append(res.theta - truth.theta)
    assert trk.full_searches == 1  # only the first frame
    assert math.degrees(np.max(np.abs(errors))) < 0.5


def test_theta_unwraps_through_upright(cfg, camera):
    trk = tracker.MarkerTracker(cfg)
    thetas = [trk.process(camera.render([0.0, th])[0]).theta for th in (3.0, 3.1, 3.2, 3.3)]
    np.testing.assert_allclose(thetas, [3.0, 3.1, 3.2, 3.3], atol=0.01)


@pytest.mark.parametrize("which", ["bob", "coupler"])
def test_lost_marker_gives_no_angle_then_reacquires(cfg, camera, which):
    trk = tracker.MarkerTracker(cfg)
    omega = math.radians(200.0)
    outcomes = []
    for k in range(25):
        frame, truth = camera.render([0.1 * math.sin(k / 10), 0.2 + omega * k / 60.0, 0.0, omega])
        if 5 <= k < 15:
            _hide(frame, truth, camera, which)
        res = trk.process(frame)
        outcomes.append(res.ok)
        if not res.ok:
            assert res.theta is None and res.x is None and which in res.reason
    assert outcomes[:5] == [True] * 5 and not any(outcomes[5:15])
    assert outcomes[15], "reacquired on the first visible frame"


def test_distractor_is_not_taken_for_a_marker(cfg, camera):
    frame, truth = camera.render([0.3, 1.0])
    # A blue object of marker size, not at pendulum distance from the coupler.
    cv2.circle(frame, (int(truth.coupler_px[0]) + 60, int(truth.coupler_px[1]) + 90), 8, (200, 60, 20), -1)
    res = tracker.MarkerTracker(cfg).process(frame)
    assert res.ok and res.theta == pytest.approx(1.0, abs=0.01)


def test_wrong_pendulum_length_is_rejected(cfg, camera):
    bad = config.config_from_dict({**cfg.to_dict(), "markers": {**cfg.to_dict()["markers"],
                                                                 "pendulum_length": 0.35}})
    res = tracker.MarkerTracker(bad).process(camera.render([0.0, 0.5])[0])
    assert not res.ok and res.theta is None


@pytest.mark.parametrize("frame,encoding,message", [
    (np.zeros((0, 0, 3), np.uint8), "bgr8", "empty"),
    (np.zeros((480, 640, 3), np.uint8), "bgr8", "640x480"),
    (np.zeros((720, 1280), np.uint8), "bgr8", "HxWx3"),
    (np.zeros((720, 1280, 3), np.uint16), "bgr8", "uint16"),
    (np.zeros((720, 1280, 3), np.uint8), "yuv422", "unsupported encoding"),
    (None, "bgr8", "empty"),
])
def test_bad_frames_are_rejected_with_a_reason(cfg, frame, encoding, message):
    res = tracker.MarkerTracker(cfg).process(frame, encoding)
    assert not res.ok and res.reason.startswith("bad frame") and message in res.reason


def test_zed_side_by_side_uses_left_image(cfg, camera):
    left, _ = camera.render([0.2, -0.7])
    sbs = np.concatenate([left, np.zeros_like(left)], axis=1)
    res = tracker.MarkerTracker(cfg).process(sbs)
    assert res.ok and res.theta == pytest.approx(-0.7, abs=0.01)


def test_rgb8_frames(cfg, camera):
    bgr, _ = camera.render([-0.2, 2.0])
    res = tracker.MarkerTracker(cfg).process(np.ascontiguousarray(bgr[:, :, ::-1]), "rgb8")
    assert res.ok and res.theta == pytest.approx(2.0, abs=0.01)


def test_tracking_allocates_no_full_size_images(cfg, camera):
    frames = [camera.render([0.0, 0.5 + 0.05 * k])[0] for k in range(6)]
    trk = tracker.MarkerTracker(cfg)
    trk.process(frames[0])
    tracemalloc.start()
    for f in frames[1:]:
        assert trk.process(f).ok
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < frames[0].nbytes // 10


def test_unwrap_continues_across_short_gaps_and_restarts_after_long_ones(cfg, camera):
    trk = tracker.MarkerTracker(cfg, unwrap_gap=0.15)
    first = trk.process(camera.render([0.0, 2.0 * math.pi + 0.2])[0], stamp=0.0)
    assert first.theta == pytest.approx(0.2, abs=0.01)  # a fresh start: [-pi/2, 3pi/2)
    spun = [trk.process(camera.render([0.0, th])[0], stamp=0.1 * k).theta
            for k, th in enumerate((1.5, 2.8, 4.1), start=1)]
    np.testing.assert_allclose(spun, [1.5, 2.8, 4.1], atol=0.01)  # steps < pi, 0.1 s apart: continuous
    late = trk.process(camera.render([0.0, 4.9])[0], stamp=1.0)  # 0.7 s later: turn count unknown
    assert late.theta == pytest.approx(4.9 - 2 * math.pi, abs=0.01)


@pytest.mark.parametrize("readout", [0.0, 0.015])
def test_rolling_shutter_is_compensated(cfg, readout):
    omega = math.radians(600.0)
    cam = render.BenchRenderer(model.load_setup(), exposure=0.004, noise_sigma=2.0, seed=5, readout_time=0.015)
    trk = tracker.MarkerTracker(config.config_from_dict(
        {**cfg.to_dict(), "camera": {**cfg.to_dict()["camera"], "readout_time": readout}}))
    errors = []
    for k in range(12):
        t = k / 60.0
        res = trk.process(cam.render([0.1, omega * t, 0.0, omega], t=t)[0], stamp=t)
        errors.append(math.degrees(res.theta - omega * t))
    steady = np.abs(errors[2:])
    if readout:
        assert steady.max() < 0.3  # compensated once the velocity is known
    else:
        assert steady.max() > 1.5  # a 15 ms readout skews a 600 deg/s bob hanging below the pivot by ~2 deg


@pytest.mark.parametrize("x,theta", [(-0.6, 0.3), (0.0, 2.5), (0.6, -1.2)])
def test_yuyv_frames_track_as_accurately_as_bgr(cfg, camera, x, theta):
    """YUYV (what the ZED 2 sends over UVC) is converted to colour only in the windows."""
    trk_bgr, trk_yuyv = tracker.MarkerTracker(cfg), tracker.MarkerTracker(cfg)
    for dt in (0.0, 0.02):  # a full search, then a tracked frame
        frame, truth = camera.render([x, theta + dt, 0.0, 0.0])
        res = trk_yuyv.process(bgr_to_yuyv(frame), tracker.YUYV)
        ref = trk_bgr.process(frame)
        assert res.ok, res.reason
        assert res.search == ref.search
        np.testing.assert_allclose(res.bob_px, truth.bob_px, atol=0.3)
        np.testing.assert_allclose(res.coupler_px, truth.coupler_px, atol=0.3)
        assert math.degrees(abs(res.theta - truth.theta)) < 0.3


def test_yuyv_tracking_allocates_no_full_size_images(cfg, camera):
    frames = [bgr_to_yuyv(camera.render([0.0, 0.5 + 0.05 * k])[0]) for k in range(6)]
    trk = tracker.MarkerTracker(cfg)
    trk.process(frames[0], tracker.YUYV)
    tracemalloc.start()
    for f in frames[1:]:
        assert trk.process(f, tracker.YUYV).search == ("roi", "roi")
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < frames[0].nbytes // 10


def test_yuyv_side_by_side_and_odd_window(cfg, camera):
    left = bgr_to_yuyv(camera.render([0.2, -0.7])[0])
    res = tracker.MarkerTracker(cfg).process(np.concatenate([left, np.zeros_like(left)], axis=1), tracker.YUYV)
    assert res.ok and res.theta == pytest.approx(-0.7, abs=0.01)
    res = tracker.MarkerTracker(dataclasses.replace(cfg, roi_size=101)).process(left, tracker.YUYV)
    assert not res.ok and "even" in res.reason
