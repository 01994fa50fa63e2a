"""Where frames come from: sensor_msgs/Image messages and OpenCV VideoCapture (no rclpy here).

The ZED 2 over UVC delivers side-by-side stereo (2560x720 for 1280x720 per
eye); :func:`ipb_vision.tracker.check_frame` takes the left half.
"""
import array
import struct
import time

import cv2
import numpy as np

from .tracker import ENCODINGS, YUYV, BadFrameError


def image_to_frame(msg):
    """``(frame view, encoding, capture time s)`` of a sensor_msgs/Image, without copying.

    Raises :class:`BadFrameError` for an unsupported encoding or a data size
    that does not match ``height * step``.
    """
    data = np.frombuffer(msg.data, np.uint8)
    frame = _frame_view(data, int(msg.height), int(msg.width), int(msg.step), msg.encoding)
    stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
    return frame, msg.encoding, stamp


def frame_to_image(frame, t, frame_id="camera_left"):
    """A ``bgr8`` sensor_msgs/Image of ``frame`` stamped ``t`` [s] (one copy of the pixels)."""
    from sensor_msgs.msg import Image

    from ipb_msgs.units import seconds_to_stamp

    frame = np.ascontiguousarray(frame)
    msg = Image(height=int(frame.shape[0]), width=int(frame.shape[1]), encoding="bgr8",
                step=int(frame.shape[1] * 3))
    msg.header.stamp.sec, msg.header.stamp.nanosec = seconds_to_stamp(t)
    msg.header.frame_id = frame_id
    data = array.array("B")
    data.frombytes(memoryview(frame).cast("B"))
    msg.data = data
    return msg


def _cdr_string(buf, pos, base):
    pos = base + ((pos - base + 3) & ~3)
    (length,) = struct.unpack_from("<I", buf, pos)
    end = pos + 4 + length
    if length == 0 or end > len(buf):
        raise BadFrameError("malformed CDR string in Image")
    return bytes(buf[pos + 4:end - 1]).decode("utf-8", "replace"), end


def parse_image_cdr(buf):
    """``(frame view, encoding, capture time s)`` straight from a serialised sensor_msgs/Image.

    For a subscription with ``raw=True``: the pixel data is a view into
    ``buf`` (little-endian CDR), which skips building the Python message and
    its 2.7 MB copy per 1280x720 frame.
    """
    buf = memoryview(buf)
    if len(buf) < 32 or bytes(buf[:2]) != b"\x00\x01":
        raise BadFrameError("not a little-endian CDR sensor_msgs/Image")
    base = 4
    sec, nsec = struct.unpack_from("<iI", buf, base)
    _, pos = _cdr_string(buf, base + 8, base)
    pos = base + ((pos - base + 3) & ~3)
    height, width = struct.unpack_from("<II", buf, pos)
    encoding, pos = _cdr_string(buf, pos + 8, base)
    pos += 1  # is_bigendian (uint8)
    pos = base + ((pos - base + 3) & ~3)
    step, size = struct.unpack_from("<II", buf, pos)
    data = np.frombuffer(buf, np.uint8, count=min(size, len(buf) - pos - 8), offset=pos + 8)
    return _frame_view(data, height, width, step, encoding), encoding, sec + nsec * 1e-9


def _frame_view(data, h, w, step, encoding):
    if encoding not in ENCODINGS:
        raise BadFrameError(f"unsupported encoding {encoding!r} (want one of {sorted(ENCODINGS)})")
    if h == 0 or w == 0 or data.size == 0:
        raise BadFrameError("empty frame")
    c = ENCODINGS[encoding]
    if step < c * w or data.size != h * step:
        raise BadFrameError(f"image data is {data.size} bytes, expected height*step = {h}*{step}")
    return data.reshape(h, step)[:, :c * w].reshape(h, w, c)


def yuyv_view(buffer, height, width):
    """An unconverted YUYV capture buffer (any shape, ``height * width * 2`` bytes) as H x W x 2, no copy."""
    if buffer.dtype != np.uint8 or buffer.size != height * width * 2:
        raise BadFrameError(f"YUYV buffer of {buffer.size} bytes is not {width}x{height} pixels")
    return np.ascontiguousarray(buffer).reshape(height, width, 2)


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
    realtime : bool
        A file is played at its own frame rate, as a camera would deliver it:
        :meth:`read` waits until the frame's time (source start + its position
        in the file) before decoding it.  Default False: as fast as read.
    loop : bool
        A file starts over at its end (stamps keep increasing).
    raw_yuyv : bool
        A device delivers its YUYV buffers unconverted (``CAP_PROP_CONVERT_RGB``
        off, as the ZED 2 sends them over UVC): frames are H x W x 2,
        :attr:`encoding` ``yuv422_yuy2``, and the tracker converts only its
        windows to colour instead of OpenCV converting every full frame.
    """

    def __init__(self, spec, width=1280, height=720, fps=60.0, stereo=True, realtime=False, loop=False,
                 raw_yuyv=False):
        self.is_device = spec.isdigit() or spec.startswith("/dev/")
        if raw_yuyv and not self.is_device:
            raise BadFrameError("raw YUYV comes from a camera device, not a file")
        self.cap = cv2.VideoCapture(int(spec) if spec.isdigit() else spec)
        if not self.cap.isOpened():
            raise BadFrameError(f"cannot open video source {spec!r}")
        if self.is_device:
            if raw_yuyv:
                self.cap.set(cv2.CAP_PROP_FOURCC, cv2.VideoWriter_fourcc(*"YUYV"))
            self.cap.set(cv2.CAP_PROP_FRAME_WIDTH, 2 * width if stereo else width)
            self.cap.set(cv2.CAP_PROP_FRAME_HEIGHT, height)
            self.cap.set(cv2.CAP_PROP_FPS, fps)
            if raw_yuyv and not self.cap.set(cv2.CAP_PROP_CONVERT_RGB, 0):
                raise BadFrameError(f"video source {spec!r} cannot deliver unconverted frames")
        self.encoding = YUYV if raw_yuyv else "bgr8"
        self._size = (int(self.cap.get(cv2.CAP_PROP_FRAME_HEIGHT)), int(self.cap.get(cv2.CAP_PROP_FRAME_WIDTH)))
        file_fps = self.cap.get(cv2.CAP_PROP_FPS)
        self.period = 1.0 / (file_fps if file_fps and file_fps > 0 else fps)
        self.realtime = realtime and not self.is_device
        self.loop = loop and not self.is_device
        self.t0 = time.time()
        self._offset = 0.0  # [s] added to file positions: durations of the loops played so far
        self._next = 0.0  # [s] file position of the next frame
        self._frame = None

    def read(self):
        """``(frame, capture time s)`` or ``(None, None)`` at the end of a file.

        The frame buffer is reused by the next call (no per-frame allocation).

        A device frame is stamped when ``grab`` returns (the driver's
        timestamp is not exposed over UVC); a file frame at the source start
        time plus its position in the file.
        """
        if self.realtime:
            wait = self.t0 + self._offset + self._next - time.time()
            if wait > 0:
                time.sleep(wait)
        if not self.cap.grab():
            if not (self.loop and self._next > 0 and self.cap.set(cv2.CAP_PROP_POS_FRAMES, 0)):
                return None, None
            self._offset += self._next
            self._next = 0.0
            return self.read()
        if self.is_device:
            stamp = time.time()
        else:
            pos = self.cap.get(cv2.CAP_PROP_POS_MSEC) * 1e-3
            stamp = self.t0 + self._offset + pos
            self._next = pos + self.period
        ok, self._frame = self.cap.retrieve(self._frame)
        if not ok:
            return None, None
        return (yuyv_view(self._frame, *self._size) if self.encoding == YUYV else self._frame), stamp

    def close(self):
        self.cap.release()
