"""numpy BGR frame -> sensor_msgs/Image (imported lazily: the renderer needs no ROS), and -> YUYV."""
import array

import numpy as np

from ipb_msgs.units import seconds_to_stamp

#: sensor_msgs/Image encoding name of YUYV 4:2:2 (ROS image_encodings YUV422_YUY2).
YUYV = "yuv422_yuy2"


def frame_to_image(frame, t, frame_id="camera_left", encoding="bgr8"):
    """An Image of ``frame`` (H, W, C uint8: ``bgr8`` C=3, ``yuv422_yuy2`` C=2) stamped ``t`` [s].

    ``t`` is the capture time.

    ``data`` is filled with one ``array.frombytes`` copy; the generated message
    setter would otherwise check every byte in Python.
    """
    from sensor_msgs.msg import Image

    frame = np.ascontiguousarray(frame)
    msg = Image()
    msg.header.stamp.sec, msg.header.stamp.nanosec = seconds_to_stamp(t)
    msg.header.frame_id = frame_id
    msg.height, msg.width = int(frame.shape[0]), int(frame.shape[1])
    msg.encoding = encoding
    msg.is_bigendian = 0
    msg.step = int(frame.shape[1] * frame.shape[2])
    data = array.array("B")
    data.frombytes(memoryview(frame).cast("B"))
    msg.data = data
    return msg


#: BGR -> (Y, U, V) of ITU-R BT.601 with studio swing (Y 16..235, U/V 16..240) as a 3x4
#: affine map (last column: offsets), the inverse of OpenCV's COLOR_YUV2BGR_YUYV (ITU-R BT.601-7
#: section 2.5.3; the constants of OpenCV's color_yuv conversion).
_BGR_TO_YUV = np.array([[0.098, 0.504, 0.257, 16.0],
                        [0.439, -0.291, -0.148, 128.0],
                        [-0.071, -0.368, 0.439, 128.0]], np.float32)


def bgr_to_yuyv(frame, out=None):
    """YUYV 4:2:2 (``yuv422_yuy2``, H x W x 2 uint8) of a BGR frame (H x W x 3, W even).

    Each pixel pair shares the mean chroma of its two pixels; byte order per
    pair is Y0 U Y1 V, as a UVC camera (e.g. the ZED 2) delivers it.  ``out``
    (H x W x 2 uint8) is filled when given.
    """
    import cv2

    h, w = frame.shape[:2]
    if w % 2:
        raise ValueError("YUYV needs an even image width")
    yuv = cv2.transform(frame, _BGR_TO_YUV)  # uint8, rounded and saturated
    # Linear interpolation to exactly half the width samples between the two pixels of each pair:
    # their mean.
    half = cv2.resize(yuv, (w // 2, h), interpolation=cv2.INTER_LINEAR)
    out = np.empty((h, w, 2), np.uint8) if out is None else out
    out[:, :, 0] = yuv[:, :, 0]
    out[:, :, 1].reshape(h, w // 2, 2)[:] = half[:, :, 1:]  # a view: U at even, V at odd pixels
    return out
