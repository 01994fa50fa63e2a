"""Tests of ipb_vision.overlay and ipb_vision.frames.frame_to_image."""
import cv2
import numpy as np
import pytest

from ipb_sim.camera import model, render
from ipb_vision import config, frames, tracker
from ipb_vision.overlay import as_bgr, draw_overlay


def test_overlay_marks_the_windows_and_keeps_the_frame():
    cfg = config.load_config()
    frame, truth = render.BenchRenderer(model.load_setup(), seed=1).render([0.0, 0.6])
    original = frame.copy()
    res = tracker.MarkerTracker(cfg).process(frame)
    out = draw_overlay(frame, res, cfg.roi_size)
    np.testing.assert_array_equal(frame, original)
    u, v = (int(round(c)) for c in truth.bob_px)
    assert np.any(out[v - 50, u - 45:u + 45] != frame[v - 50, u - 45:u + 45])  # the window's top edge
    assert np.any(out[25:45, 20:400] != frame[25:45, 20:400])  # the estimate's text


def test_overlay_of_a_lost_frame_shows_the_reason():
    blank = np.zeros((720, 1280, 3), np.uint8)
    res = tracker.MarkerTracker(config.load_config()).process(blank)
    out = draw_overlay(blank, res)
    assert not res.ok and out[25:45, 20:400].any()


def test_frame_to_image_round_trip():
    img = np.random.default_rng(2).integers(0, 255, (4, 6, 3), dtype=np.uint8)
    frame, encoding, stamp = frames.image_to_frame(frames.frame_to_image(img, 3.5))
    np.testing.assert_array_equal(frame, img)
    assert (encoding, stamp) == ("bgr8", 3.5)


@pytest.mark.parametrize("encoding,code", [("rgb8", cv2.COLOR_BGR2RGB), ("bgr8", None)])
def test_as_bgr_converts_to_what_the_overlay_draws_on(encoding, code):
    bgr = np.random.default_rng(4).integers(0, 255, (4, 6, 3), dtype=np.uint8)
    frame = bgr if code is None else cv2.cvtColor(bgr, code)
    np.testing.assert_array_equal(as_bgr(frame, encoding), bgr)


def test_as_bgr_of_yuyv_is_the_colour_image():
    from ipb_sim.camera.image_msg import bgr_to_yuyv

    flat = np.full((4, 6, 3), (200, 50, 30), np.uint8)
    assert np.abs(as_bgr(bgr_to_yuyv(flat), "yuv422_yuy2").astype(int) - flat).max() <= 1
