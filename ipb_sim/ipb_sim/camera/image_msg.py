"""numpy BGR frame -> sensor_msgs/Image (imported lazily: the renderer needs no ROS)."""
import array

import numpy as np

from ipb_msgs.units import seconds_to_stamp


def frame_to_image(frame, t, frame_id="camera_left", encoding="bgr8"):
    """A ``bgr8`` Image of ``frame`` (H, W, 3 uint8) stamped ``t`` [s] (capture time).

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
