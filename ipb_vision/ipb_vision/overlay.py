"""Annotated view of a tracked frame (the thesis's fig. 6.2: boxes around the markers).

For humans setting up a real camera: the tracking windows, the centroids,
the rod between them and the estimate (or the reason there is none).  Drawn
on a copy in a caller-owned buffer, so it stays off the tracker's hot path.
"""
import math

import cv2
import numpy as np

_GREEN, _RED, _YELLOW = (60, 220, 60), (40, 40, 230), (0, 220, 230)


#: Conversion of each tracker encoding to the BGR an overlay is drawn on (None: already BGR).
_TO_BGR = {"bgr8": None, "rgb8": cv2.COLOR_RGB2BGR, "yuv422_yuy2": cv2.COLOR_YUV2BGR_YUYV}


def as_bgr(frame, encoding):
    """``frame`` as a BGR image (H, W, 3): itself for ``bgr8``, else a converted copy."""
    code = _TO_BGR[encoding]
    return frame if code is None else cv2.cvtColor(frame, code)


def draw_overlay(frame, result, roi_size=100, out=None):
    """Return ``out`` (or a new array): ``frame`` with the tracking result drawn on it.

    Parameters
    ----------
    frame : numpy.ndarray
        The BGR image that was tracked (H, W, 3 uint8).
    result : ipb_vision.tracker.TrackResult
    roi_size : int
        Side of the tracking windows [px].
    out : numpy.ndarray, optional
        Buffer of the same shape to draw into.
    """
    out = np.empty_like(frame) if out is None else out
    out[:] = frame
    if not result.ok:
        cv2.putText(out, result.reason[:90], (20, 40), cv2.FONT_HERSHEY_SIMPLEX, 0.8, _RED, 2, cv2.LINE_AA)
        return out
    half = roi_size // 2
    points = [tuple(int(round(v)) for v in p) for p in (result.coupler_px, result.bob_px)]
    for (u, v), mode in zip(points, result.search):
        colour = _GREEN if mode == "roi" else _YELLOW
        cv2.rectangle(out, (u - half, v - half), (u + half, v + half), colour, 1)
        cv2.drawMarker(out, (u, v), colour, cv2.MARKER_CROSS, 12, 1)
    cv2.line(out, points[0], points[1], _GREEN, 1, cv2.LINE_AA)
    text = f"x {result.x * 1e3:+7.1f} mm  theta {math.degrees(result.theta):+8.2f} deg"
    cv2.putText(out, text, (20, 40), cv2.FONT_HERSHEY_SIMPLEX, 0.8, _GREEN, 2, cv2.LINE_AA)
    return out
