"""Run the marker tracker over a video file; per-frame CSV, and errors against a ground-truth CSV.

Frames are numbered from 0 and timed ``index / fps`` (``--fps``, default the
file's rate).  ZED side-by-side video is cut to the left image.  The output
CSV has frame, t [s], ok, x [m], theta [rad], both centroids [px] and the
reason for frames without an estimate.  With ``--truth`` (the CSV ``ipb
render`` writes) the angle and cart errors are printed (and written with
``--json``).
"""
import contextlib
import csv
import json
import math
import os
import sys

import numpy as np

from ipb_msgs.arguments import number
from ipb_msgs.outputs import Outputs

from .config import load_config
from .tracker import BadFrameError, MarkerTracker

COLUMNS = ("frame", "t", "ok", "x", "theta", "coupler_u", "coupler_v", "bob_u", "bob_v", "reason")


def add_arguments(parser):
    parser.add_argument("video", help="video file (e.g. from ipb render)")
    parser.add_argument("--config", help="tracker YAML (default: synthetic ZED 2 camera)")
    parser.add_argument("--out", help="per-frame CSV (default: VIDEO with .track.csv)")
    parser.add_argument("--truth", help="ground truth CSV with columns frame,x,theta")
    parser.add_argument("--fps", type=number(0, 1000, low_open=True), help="frame rate [1/s] (default: from the file)")
    parser.add_argument("--json", help="write the error summary here")


def _truth(path):
    try:
        data = np.genfromtxt(path, delimiter=",", names=True)
    except (OSError, ValueError) as exc:
        raise BadFrameError(f"cannot read truth CSV {path}: {exc}") from None
    if not {"frame", "x", "theta"} <= set(data.dtype.names or ()):
        raise BadFrameError(f"{path}: need columns frame,x,theta")
    data = np.atleast_1d(data)
    for name in ("frame", "x", "theta"):
        bad = np.flatnonzero(~np.isfinite(data[name].astype(float)))
        if bad.size:
            raise BadFrameError(f"{path}: column {name} of data row {bad[0] + 1} is not a number "
                                f"({bad.size} such rows)")
    return {int(f): (x, th) for f, x, th in zip(data["frame"], data["x"], data["theta"])}


@contextlib.contextmanager
def quiet_stderr():
    """Send file descriptor 2 (C libraries' stderr: FFmpeg, OpenCV) to /dev/null meanwhile."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def _summary(errors, frames, lost):
    ang = np.abs(np.degrees([e[1] for e in errors]))
    cart = np.abs(1e3 * np.array([e[0] for e in errors]))
    stats = {"frames": frames, "lost": lost, "compared": len(errors)}
    for key, a in (("angle_error_deg", ang), ("cart_error_mm", cart)):
        stats[key] = ({"mean": float(a.mean()), "p95": float(np.percentile(a, 95)), "max": float(a.max())}
                      if len(a) else None)
    return stats


def track_video(args, out=None):
    """Track every frame of ``args.video`` into the CSV ``out`` (default: ``args.out`` or VIDEO.track.csv)."""
    import cv2

    cfg = load_config(args.config)
    truth = _truth(args.truth) if args.truth else None
    with quiet_stderr():  # FFmpeg prints its own complaint about a broken file before ours
        cap = cv2.VideoCapture(args.video)
    if not cap.isOpened():
        raise BadFrameError(f"cannot open video {args.video}")
    fps = args.fps or cap.get(cv2.CAP_PROP_FPS) or 60.0
    if not (math.isfinite(fps) and fps > 0):
        fps = 60.0
    trk = MarkerTracker(cfg)
    out = out or default_csv(args)
    errors, lost, k = [], 0, 0
    frame = None
    with open(out, "w", newline="") as fh:
        rows = csv.writer(fh)
        rows.writerow(COLUMNS)
        while True:
            ok, frame = cap.read(frame)
            if not ok:
                break
            res = trk.process(frame)
            if res.ok:
                rows.writerow([k, f"{k / fps:.6f}", 1, f"{res.x:.6f}", f"{res.theta:.6f}",
                               *(f"{v:.3f}" for v in (*res.coupler_px, *res.bob_px)), ""])
                if truth is not None and k in truth:
                    x, th = truth[k]
                    errors.append((res.x - x, math.remainder(res.theta - th, 2 * math.pi)))
            else:
                lost += 1
                rows.writerow([k, f"{k / fps:.6f}", 0, "", "", "", "", "", "", res.reason])
            k += 1
    cap.release()
    if k == 0:
        raise BadFrameError(f"{args.video}: no frames")
    summary = _summary(errors, k, lost)
    summary["reacquisitions"] = trk.reacquisitions
    return summary, out


def default_csv(args):
    """The per-frame CSV path: ``--out`` or VIDEO with ``.track.csv``."""
    return args.out or args.video.rsplit(".", 1)[0] + ".track.csv"


def main(args):
    with Outputs(inputs=[args.video, args.config, args.truth], out=default_csv(args), json=args.json) as outs:
        summary, _ = track_video(args, outs.out)
        if outs.json:
            with open(outs.json, "w") as fh:
                json.dump(summary, fh, indent=2)
    out = outs.final("out")
    print(f"ipb track: {summary['frames']} frames, {summary['lost']} without estimate, "
          f"{summary['reacquisitions']} re-acquisitions (a swap or a wrong blob caught) -> {out}")
    if summary["angle_error_deg"]:
        a, c = summary["angle_error_deg"], summary["cart_error_mm"]
        print(f"angle error mean {a['mean']:.3f} p95 {a['p95']:.3f} max {a['max']:.3f} deg; "
              f"cart error mean {c['mean']:.2f} p95 {c['p95']:.2f} max {c['max']:.2f} mm")
    return 0
