"""Tests of ipb_vision.frames (Image messages, video files) and ipb_sim.camera.image_msg."""
import time

import cv2
import numpy as np
import pytest

from ipb_sim.camera.image_msg import YUYV, bgr_to_yuyv, frame_to_image
from ipb_vision import frames
from ipb_vision.tracker import BadFrameError


def test_image_round_trip_without_copy():
    img = np.random.default_rng(0).integers(0, 255, (720, 1280, 3), dtype=np.uint8)
    msg = frame_to_image(img, 12.25)
    frame, encoding, stamp = frames.image_to_frame(msg)
    np.testing.assert_array_equal(frame, img)
    assert encoding == "bgr8" and stamp == 12.25 and not frame.flags.owndata


def test_padded_rows_are_cropped():
    img = np.arange(2 * 4 * 3, dtype=np.uint8).reshape(2, 4, 3)
    msg = frame_to_image(np.concatenate([img, np.zeros((2, 1, 3), np.uint8)], axis=1), 0.0)
    msg.width = 4
    np.testing.assert_array_equal(frames.image_to_frame(msg)[0], img)


@pytest.mark.parametrize("change,message", [
    (dict(encoding="mono8"), "unsupported encoding"),
    (dict(height=0), "empty"),
    (dict(step=100), "expected height\\*step"),
])
def test_bad_messages_raise(change, message):
    msg = frame_to_image(np.zeros((10, 20, 3), np.uint8), 0.0)
    for key, value in change.items():
        setattr(msg, key, value)
    with pytest.raises(BadFrameError, match=message):
        frames.image_to_frame(msg)


def test_video_file_source(tmp_path):
    path = tmp_path / "v.mkv"
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"FFV1"), 50.0, (64, 32))
    for k in range(3):
        w.write(np.full((32, 64, 3), 40 * k, np.uint8))
    w.release()
    src = frames.VideoSource(str(path))
    means, stamps = [], []
    for _ in range(4):  # the frame buffer is reused: look at it before the next read
        frame, stamp = src.read()
        means.append(None if frame is None else float(frame.mean()))
        stamps.append(stamp)
    src.close()
    assert means == [0.0, 40.0, 80.0, None]
    assert stamps[2] - stamps[1] == pytest.approx(0.02, abs=1e-3)


def _gray_clip(path, fps, n=3):
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"FFV1"), fps, (64, 32))
    for k in range(n):
        w.write(np.full((32, 64, 3), 40 * k, np.uint8))
    w.release()


def test_realtime_file_plays_at_its_frame_rate(tmp_path):
    path = tmp_path / "v.mkv"
    _gray_clip(path, 20.0)
    src = frames.VideoSource(str(path), realtime=True)
    stamps, read_at = [], []
    for _ in range(3):
        _, stamp = src.read()
        stamps.append(stamp - src.t0)
        read_at.append(time.time() - src.t0)
    src.close()
    np.testing.assert_allclose(stamps, [0.0, 0.05, 0.1], atol=1e-3)
    assert all(r >= s - 1e-3 for r, s in zip(read_at, stamps))  # no frame before its time


def test_looped_file_starts_over_with_increasing_stamps(tmp_path):
    path = tmp_path / "v.mkv"
    _gray_clip(path, 50.0)
    src = frames.VideoSource(str(path), loop=True)
    means, stamps = [], []
    for _ in range(7):
        frame, stamp = src.read()
        means.append(float(frame.mean()))
        stamps.append(stamp - src.t0)
    src.close()
    assert means == [0.0, 40.0, 80.0] * 2 + [0.0]
    np.testing.assert_allclose(stamps, 0.02 * np.arange(7), atol=1e-3)


def test_missing_source_raises(tmp_path):
    with pytest.raises(BadFrameError, match="cannot open"):
        frames.VideoSource(str(tmp_path / "none.mkv"))


@pytest.mark.parametrize("frame_id,encoding,shape", [("camera_left", "bgr8", (720, 1280, 3)),
                                                     ("", "rgb8", (3, 5, 3)), ("abc", "bgr8", (2, 7, 3))])
def test_raw_cdr_parse_matches_message(frame_id, encoding, shape):
    from rclpy.serialization import serialize_message

    img = np.random.default_rng(1).integers(0, 255, shape, dtype=np.uint8)
    msg = frame_to_image(img, 1234.5, frame_id=frame_id, encoding=encoding)
    frame, enc, stamp = frames.parse_image_cdr(serialize_message(msg))
    np.testing.assert_array_equal(frame, img)
    assert enc == encoding and stamp == pytest.approx(1234.5)


def test_raw_cdr_rejects_garbage_and_bad_encoding():
    from rclpy.serialization import serialize_message

    with pytest.raises(BadFrameError, match="CDR"):
        frames.parse_image_cdr(b"\x01\x02" + bytes(40))
    msg = frame_to_image(np.zeros((4, 4, 3), np.uint8), 0.0)
    msg.encoding = "mono8"
    with pytest.raises(BadFrameError, match="unsupported encoding"):
        frames.parse_image_cdr(serialize_message(msg))
    msg.encoding, msg.step = "bgr8", 99
    with pytest.raises(BadFrameError, match="height\\*step"):
        frames.parse_image_cdr(serialize_message(msg))


@pytest.mark.parametrize("bgr", [(200, 50, 30), (0, 0, 0), (255, 255, 255), (90, 160, 20)])
def test_yuyv_of_a_flat_colour_converts_back_within_one_level(bgr):
    flat = np.full((4, 6, 3), bgr, np.uint8)
    back = cv2.cvtColor(bgr_to_yuyv(flat), cv2.COLOR_YUV2BGR_YUYV)
    assert np.abs(back.astype(int) - flat).max() <= 1


def test_yuyv_pair_shares_the_mean_chroma():
    img = np.zeros((2, 2, 3), np.uint8)
    img[:, 0, 2], img[:, 1, 2] = 250, 50  # red 250 and red 50 side by side
    yuyv = bgr_to_yuyv(img)
    # BT.601 studio swing: U = 128 - 0.148 R, V = 128 + 0.439 R (G = B = 0), mean of the pair
    assert yuyv[0, 0, 1] == round(128 - 0.148 * 150) and yuyv[0, 1, 1] == round(128 + 0.439 * 150)
    assert yuyv[0, 0, 0] == round(16 + 0.257 * 250) and yuyv[0, 1, 0] == round(16 + 0.257 * 50)


def test_yuyv_needs_an_even_width():
    with pytest.raises(ValueError, match="even"):
        bgr_to_yuyv(np.zeros((2, 3, 3), np.uint8))


def test_yuyv_image_parses_as_two_bytes_per_pixel():
    from rclpy.serialization import serialize_message

    yuyv = np.random.default_rng(2).integers(0, 255, (4, 6, 2), dtype=np.uint8)
    frame, enc, _ = frames.parse_image_cdr(serialize_message(frame_to_image(yuyv, 1.0, encoding=YUYV)))
    assert enc == YUYV and frame.shape == (4, 6, 2)
    np.testing.assert_array_equal(frame, yuyv)


@pytest.mark.parametrize("shape", [(1, 4 * 6 * 2), (4, 6, 2), (4, 12)])
def test_unconverted_yuyv_buffer_is_viewed_as_two_bytes_per_pixel(shape):
    buf = np.arange(4 * 6 * 2, dtype=np.uint8).reshape(shape)
    view = frames.yuyv_view(buf, 4, 6)
    assert view.shape == (4, 6, 2) and view[1, 0, 0] == 12 and np.shares_memory(view, buf)


def test_yuyv_buffer_of_the_wrong_size_is_rejected():
    with pytest.raises(BadFrameError, match="not 6x4"):
        frames.yuyv_view(np.zeros(40, np.uint8), 4, 6)


def test_raw_yuyv_needs_a_device(tmp_path):
    path = tmp_path / "v.mkv"
    _gray_clip(path, 20.0)
    with pytest.raises(BadFrameError, match="device"):
        frames.VideoSource(str(path), raw_yuyv=True)
