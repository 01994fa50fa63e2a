"""Fit the tracker's track-plane homography from images or points at known positions.

``--image FRAME X`` (repeatable): a frame with the pendulum hanging at rest
and the cart at ``X`` [m] (measured along the track, 0 at the centre, + right
seen from the camera); the two largest blobs in the marker colour are the
coupler (upper) at ``(X, 0)`` and the bob (lower) at ``(X, -pendulum_length)``.
Two images are the minimum, three spread along the track are better.
``--points CSV`` adds rows ``u,v,X,Y`` (distorted pixels, plane metres).
Writes the input config with the new ``plane.homography`` to ``--out``.
"""
import numpy as np

from ipb_msgs.outputs import Outputs

from .calibration import PlaneCalibrationError, calibrate_plane
from .config import load_config, save_config


def add_arguments(parser):
    parser.add_argument("--image", nargs=2, action="append", default=[], metavar=("FRAME", "X"),
                        help="frame with the pendulum hanging, cart at X [m]")
    parser.add_argument("--points", help="CSV with header u,v,X,Y")
    parser.add_argument("--config", help="tracker YAML to start from (default: shipped)")
    parser.add_argument("--out", required=True, help="tracker YAML to write")


def hanging_markers(cfg, frame):
    """``(coupler_px, bob_px)`` in a frame with the pendulum hanging at rest.

    Of the blobs in the marker colour, the closest pair one above the other
    (horizontal offset under a fifth of the vertical one) is the coupler
    (upper) and the bob; other blue things in view are ignored unless they
    hang closer below a marker than the bob does.
    """
    import cv2

    if frame is None or frame.ndim != 3:
        raise PlaneCalibrationError("unreadable image")
    if frame.shape[1] == 2 * cfg.width:
        frame = frame[:, :cfg.width]  # ZED side by side: left image
    mask = cv2.inRange(cv2.cvtColor(frame, cv2.COLOR_BGR2HSV), np.array(cfg.hsv_low, np.uint8),
                       np.array(cfg.hsv_high, np.uint8))
    _, _, stats, cents = cv2.connectedComponentsWithStats(mask, connectivity=8)
    area = stats[1:, cv2.CC_STAT_AREA]
    blobs = cents[1:][(area >= cfg.min_area_px) & (area <= cfg.max_area_px)]
    best, best_dv = None, np.inf
    for upper in blobs:
        for lower in blobs:
            du, dv = lower - upper
            if dv > 10.0 and abs(du) < 0.2 * dv and dv < best_dv:
                best, best_dv = (upper, lower), dv
    if best is None:
        raise PlaneCalibrationError(f"no hanging coupler/bob pair among {len(blobs)} marker blobs")
    return best


def collect_points(cfg, images, points_csv):
    """Pixel and plane arrays from ``--image`` pairs and a ``--points`` CSV."""
    import cv2

    pixels, plane = [], []
    for path, x in images:
        try:
            x = float(x)
        except ValueError:
            raise PlaneCalibrationError(f"cart position {x!r} is not a number") from None
        try:
            coupler, bob = hanging_markers(cfg, cv2.imread(path, cv2.IMREAD_COLOR))
        except PlaneCalibrationError as exc:
            raise PlaneCalibrationError(f"{path}: {exc}") from None
        pixels += [coupler, bob]
        plane += [(x, 0.0), (x, -cfg.pendulum_length)]
    if points_csv:
        try:
            data = np.genfromtxt(points_csv, delimiter=",", names=True)
        except (OSError, ValueError) as exc:
            raise PlaneCalibrationError(f"cannot read {points_csv}: {exc}") from None
        if not {"u", "v", "X", "Y"} <= set(data.dtype.names or ()):
            raise PlaneCalibrationError(f"{points_csv}: need columns u,v,X,Y")
        data = np.atleast_1d(data)
        pixels += list(np.column_stack([data["u"], data["v"]]))
        plane += list(np.column_stack([data["X"], data["Y"]]))
    return np.array(pixels, float).reshape(-1, 2), np.array(plane, float).reshape(-1, 2)


def main(args):
    outs = Outputs(inputs=[args.config, args.points, *(path for path, _ in args.image)], out=args.out)
    cfg = load_config(args.config)
    pixels, plane = collect_points(cfg, args.image, args.points)
    homography, rms = calibrate_plane(cfg, pixels, plane)
    sources = ", ".join(f"{p} at x={x}" for p, x in args.image) or args.points
    with outs:
        save_config(cfg.with_homography(homography), outs.out,
                    header=f"plane.homography fitted by ipb vision-calibrate from {len(plane)} points "
                           f"({sources}); RMS residual {rms * 1e3:.3f} mm")
    print(f"ipb vision-calibrate: {len(plane)} points, RMS residual {rms * 1e3:.3f} mm -> {args.out}")
    return 0
