"""Where frames come from: sensor_msgs/Image messages and OpenCV VideoCapture (no rclpy here).

The ZED 2 over UVC delivers side-by-side stereo (2560x720 for 1280x720 per
eye); :func:`ipb_vision.tracker.check_frame` takes the left half.
"""
import time

import cv2
import numpy as np

from .tracker import ENCODINGS, BadFrameError


def image_to_frame(msg):
    """``(frame view, encoding, capture time s)`` of a sensor_msgs/Image, without copying.

    Raises :class:`BadFrameError` for an unsupported encoding or a data size
    that does not match ``height * step``.
    """
    if msg.encoding not in ENCODINGS:
        raise BadFrameError(f"unsupported encoding {msg.encoding!r} (want one of {sorted(ENCODINGS)})")
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    data = np.frombuffer(msg.data, np.uint8)
    if h == 0 or w == 0 or data.size == 0:
        raise BadFrameError("empty frame")
    if step < 3 * w or data.size != h * step:
        raise BadFrameError(f"image data is {data.size} bytes, expected height*step = {h}*{step}")
    frame = data.reshape(h, step)[:, :3 * w].reshape(h, w, 3)
    stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
    return frame, msg.encoding, stamp


class VideoSource:
    """Frames from a camera device (``"0"``, ``"/dev/video0"``) or a video file.

    Parameters
    ----------
    spec : str
        Device index, device path or file path.
    width, height : int
        Requested frame size of a device (``2 * width`` is asked for, ZED side by side,
        when ``stereo`` is True).
    fps : float
        Requested device frame rate [1/s].
    """

    def __init__(self, spec, width=1280, height=720, fps=60.0, stereo=True):
        self.is_device = spec.isdigit() or spec.startswith("/dev/")
        self.cap = cv2.VideoCapture(int(spec) if spec.isdigit() else spec)
        if not self.cap.isOpened():
            raise BadFrameError(f"cannot open video source {spec!r}")
        if self.is_device:
            self.cap.set(cv2.CAP_PROP_FRAME_WIDTH, 2 * width if stereo else width)
            self.cap.set(cv2.CAP_PROP_FRAME_HEIGHT, height)
            self.cap.set(cv2.CAP_PROP_FPS, fps)
        self.t0 = time.time()
        self._frame = None

    def read(self):
        """``(frame, capture time s)`` or ``(None, None)`` at the end of a file.

        The frame buffer is reused by the next call (no per-frame allocation).

        A device frame is stamped when ``grab`` returns (the driver's
        timestamp is not exposed over UVC); a file frame at the source start
        time plus its position in the file.
        """
        if not self.cap.grab():
            return None, None
        stamp = time.time() if self.is_device else self.t0 + self.cap.get(cv2.CAP_PROP_POS_MSEC) * 1e-3
        ok, self._frame = self.cap.retrieve(self._frame)
        return (self._frame, stamp) if ok else (None, None)

    def close(self):
        self.cap.release()
