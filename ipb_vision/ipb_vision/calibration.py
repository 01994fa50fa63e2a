"""Pixel <-> pendulum-plane geometry: undistortion and the track-plane homography.

A plane seen through a pinhole is a homography of the *undistorted* image, so
pixels are first undistorted with the intrinsics (``cv2.undistortPoints``,
to normalised coordinates) and then mapped by a 3x3 ``H`` to ``(X, Y)`` [m].
``H`` is fitted from a few points whose plane position is known, e.g. the
coupler and bob markers with the pendulum hanging and the cart at three
measured positions (6 points; 4 non-collinear are the minimum).
"""
import cv2
import numpy as np
from ipb_msgs.errors import IpbError

#: Iterative undistortion to 1e-10 (the default 5 iterations leave ~0.05 px at the ZED 2's corners).
UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 1e-10)


class PlaneCalibrationError(IpbError, ValueError):
    """Too few, degenerate or inconsistent calibration points."""


def undistort_pixels(cfg, pixels):
    """Distorted pixels ``(N, 2)`` to undistorted normalised image coordinates ``(N, 2)``."""
    pts = np.asarray(pixels, dtype=np.float64).reshape(-1, 1, 2)
    return cv2.undistortPoints(pts, cfg.camera_matrix, cfg.dist_coeffs,
                               criteria=UNDISTORT_CRITERIA).reshape(-1, 2)


def apply_homography(h, xy):
    """Apply a 3x3 homography to points ``(N, 2)``."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    num = xy @ h[:, :2].T + h[:, 2]
    return num[:, :2] / num[:, 2:3]


def pixels_to_plane(cfg, pixels):
    """Distorted pixels ``(N, 2)`` to pendulum-plane points ``(N, 2)`` [m]."""
    return apply_homography(cfg.homography, undistort_pixels(cfg, pixels))


def calibrate_plane(cfg, pixels, plane_xy, max_rms=0.01):
    """Fit the normalised-image -> plane homography from known points.

    Parameters
    ----------
    cfg : ipb_vision.config.TrackerConfig
        Supplies the intrinsics used to undistort ``pixels``.
    pixels : array_like, shape (N, 2)
        Marker centroids in the distorted image [px].
    plane_xy : array_like, shape (N, 2)
        Their known pendulum-plane positions [m].
    max_rms : float
        Largest acceptable RMS residual [m]; above it the points disagree
        (a wrong blob, a mistyped position) and :class:`PlaneCalibrationError` is raised.

    Returns
    -------
    homography : numpy.ndarray, shape (3, 3)
        Normalised so ``H[2, 2] == 1``.
    rms_m : float
        RMS distance between the mapped pixels and ``plane_xy`` [m].
    """
    px = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
    xy = np.asarray(plane_xy, dtype=np.float64).reshape(-1, 2)
    if len(px) != len(xy):
        raise PlaneCalibrationError(f"{len(px)} pixels but {len(xy)} plane points")
    if len(px) < 4:
        raise PlaneCalibrationError(f"need at least 4 points, got {len(px)}")
    if not (np.all(np.isfinite(px)) and np.all(np.isfinite(xy))):
        raise PlaneCalibrationError("points must be finite")
    centred = xy - xy.mean(axis=0)
    if np.linalg.matrix_rank(centred, tol=1e-6) < 2:
        raise PlaneCalibrationError("plane points are collinear; add points off the line (e.g. the hanging bob)")
    norm = undistort_pixels(cfg, px)
    h, _ = cv2.findHomography(norm, xy, 0)
    if h is None:
        raise PlaneCalibrationError("homography fit failed (degenerate points)")
    h = h / h[2, 2]
    rms = float(np.sqrt(np.mean(np.sum((apply_homography(h, norm) - xy) ** 2, axis=1))))
    if not rms <= max_rms:
        raise PlaneCalibrationError(f"points disagree: RMS residual {rms * 1e3:.1f} mm > {max_rms * 1e3:.1f} mm")
    return h, rms
