"""Render synthetic camera video of the bench plus a ground-truth CSV.

Motions: ``swing`` (theta = A sin(2 pi f t) with the cart on a slow sine; A
from ``--peak-rate-deg``), ``spin`` (constant rate, full turns), ``still``
(``--x``, ``--theta-deg``; one frame is enough for calibration images) or
``--states CSV`` with columns t,x,theta[,x_dot,theta_dot] (SI units), read at
the frame times by linear interpolation.  ``.mkv``/``.avi`` are written
lossless (FFV1), ``.mp4`` with mp4v (lossy), ``.png`` writes the first frame.
The CSV has per frame: index, capture time [s], x [m], theta [rad], x_dot,
theta_dot, and the distorted pixel centres of the coupler and bob markers.
"""
import csv
import math
from pathlib import Path

import numpy as np

from ipb_msgs.arguments import number
from ipb_msgs.errors import IpbError
from ipb_msgs.outputs import Outputs

from .model import load_setup
from .render import BenchRenderer

_FOURCC = {".mkv": "FFV1", ".avi": "FFV1", ".mp4": "mp4v"}
#: Most frames one run renders (28 min at 60 fps; a frame is ~2.8 MB before encoding).
MAX_FRAMES = 100_000
TRUTH_COLUMNS = ("frame", "t", "x", "theta", "x_dot", "theta_dot", "coupler_u", "coupler_v", "bob_u", "bob_v")


class RenderInputError(IpbError, ValueError):
    """Bad command-line input of ``ipb render``."""


def add_arguments(parser):
    parser.add_argument("out", help="output video (.mkv/.avi lossless, .mp4) or .png (first frame)")
    parser.add_argument("--truth", help="ground-truth CSV (default: OUT with .csv)")
    parser.add_argument("--motion", choices=("swing", "spin", "still"), default="swing")
    parser.add_argument("--states", help="CSV t,x,theta[,x_dot,theta_dot] to render instead of --motion")
    parser.add_argument("--seconds", type=number(0, low_open=True), default=5.0, help="duration [s]")
    parser.add_argument("--fps", type=number(0, 1000, low_open=True), default=60.0, help="frame rate [1/s]")
    parser.add_argument("--peak-rate-deg", type=number(-1e5, 1e5), default=600.0,
                        help="swing/spin peak rate [deg/s]")
    parser.add_argument("--swing-hz", type=number(0, 100, low_open=True), default=1.0,
                        help="swing frequency [Hz]")
    parser.add_argument("--x", type=number(-100, 100), default=0.0, help="still: cart position [m]")
    parser.add_argument("--theta-deg", type=number(-1e6, 1e6), default=0.0, help="still: pendulum angle [deg]")
    parser.add_argument("--config", help="camera/scene YAML (default: shipped ZED 2 bench)")
    parser.add_argument("--exposure", type=number(0, 1), default=0.008, help="exposure time [s]")
    parser.add_argument("--noise", type=number(0, 255), default=2.0, help="sensor noise sigma [DN]")
    parser.add_argument("--lighting-drift", type=number(0, 1), default=0.0,
                        help="relative brightness drift amplitude")
    parser.add_argument("--readout-time", type=number(0, 1), default=0.0,
                        help="rolling-shutter readout, first to last row [s] (0: global shutter)")
    parser.add_argument("--seed", type=number(0, 2**32 - 1, integer=True), default=0)


def motion_states(args, t):
    """``(n, 4)`` states [x, theta, x_dot, theta_dot] at the frame times ``t`` [s]."""
    if args.states:
        return _states_from_csv(args.states, t)
    if args.motion == "still":
        return np.tile([args.x, math.radians(args.theta_deg), 0.0, 0.0], (len(t), 1))
    rate = math.radians(args.peak_rate_deg)
    x, xd = 0.4 * np.sin(0.6 * t), 0.24 * np.cos(0.6 * t)
    if args.motion == "spin":
        return np.column_stack([x, rate * t, xd, np.full_like(t, rate)])
    w = 2.0 * math.pi * args.swing_hz
    amp = rate / w
    return np.column_stack([x, amp * np.sin(w * t), xd, amp * w * np.cos(w * t)])


def _states_from_csv(path, t):
    try:
        data = np.genfromtxt(path, delimiter=",", names=True)
    except (OSError, ValueError) as exc:
        raise RenderInputError(f"cannot read states CSV {path}: {exc}") from None
    names = data.dtype.names or ()
    if not {"t", "x", "theta"} <= set(names) or data.size < 2:
        raise RenderInputError(f"{path}: need columns t,x,theta and at least 2 rows")
    cols = [np.interp(t, data["t"], data[c]) if c in names else None for c in ("x", "theta", "x_dot", "theta_dot")]
    for k, src in ((2, "x"), (3, "theta")):
        if cols[k] is None:  # no velocity column: differentiate the given positions
            cols[k] = np.interp(t, data["t"], np.gradient(data[src], data["t"]))
    return np.column_stack(cols)


def render_files(args):
    """Render and write; returns the number of frames."""
    out = Path(args.out)
    if out.suffix not in (*_FOURCC, ".png"):
        raise RenderInputError(f"unknown output type {out.suffix!r} (use .mkv, .avi, .mp4 or .png)")
    if not args.fps > 0 or not args.seconds > 0:
        raise RenderInputError("--fps and --seconds must be positive")
    n = 1 if out.suffix == ".png" else max(1, int(round(args.seconds * args.fps)))
    if n > MAX_FRAMES:
        raise RenderInputError(f"--seconds {args.seconds:g} at --fps {args.fps:g} is {n:.3g} frames; "
                               f"at most {MAX_FRAMES} per run")
    truth_path = Path(args.truth) if args.truth else out.with_suffix(".csv")
    with Outputs(inputs=[args.states, args.config], out=str(out), truth=str(truth_path),
                 labels={"out": "OUT"}) as outs:
        _render(args, outs, n)
    return n


def _render(args, outs, n):
    """Render ``n`` frames into the temporary ``outs.out`` and ``outs.truth``."""
    import cv2

    suffix = Path(outs.final("out")).suffix
    setup = load_setup(args.config)
    cam = BenchRenderer(setup, exposure=args.exposure, noise_sigma=args.noise,
                        lighting_drift=args.lighting_drift, seed=args.seed, readout_time=args.readout_time)
    t = np.arange(n) / args.fps
    states = motion_states(args, t)
    out = outs.out
    writer = None
    if suffix != ".png":
        size = (setup.intrinsics.width, setup.intrinsics.height)
        writer = cv2.VideoWriter(out, cv2.VideoWriter_fourcc(*_FOURCC[suffix]), args.fps, size)
        if not writer.isOpened():
            raise RenderInputError(f"cannot open video writer for {outs.final('out')}")
    frame = np.empty(cam.shape, np.uint8)
    with open(outs.truth, "w", newline="") as fh:
        rows = csv.writer(fh)
        rows.writerow(TRUTH_COLUMNS)
        for k in range(n):
            _, truth = cam.render(states[k], t=t[k], out=frame)
            if writer is None:
                if not cv2.imwrite(out, frame):
                    raise RenderInputError(f"cannot write {outs.final('out')}")
            else:
                writer.write(frame)
            rows.writerow([k, f"{t[k]:.6f}", *(f"{v:.9g}" for v in states[k]),
                           *(f"{v:.4f}" for v in (*truth.coupler_px, *truth.bob_px))])
    if writer is not None:
        writer.release()


def main(args):
    n = render_files(args)
    print(f"ipb render: {n} frames -> {args.out}")
    return 0
