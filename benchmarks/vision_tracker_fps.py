"""Benchmark: tracker frames per second at 1280x720 on one core (OpenCV single-threaded, pinned).

Pre-renders ``--frames`` frames of a 600 deg/s swing with the synthetic
camera, then times :meth:`MarkerTracker.process` on them: tracking mode (ROI
windows; the normal case) and, for reference, full-frame search on every
frame (tracker reset before each frame, the cost while a marker is lost).  ``fps`` is from wall time per
call (includes being descheduled on a busy machine), ``cpu_fps`` from the
thread's CPU time over the whole loop.  ``--encoding yuv422_yuy2`` tracks
YUYV frames (what the ZED 2 sends over UVC; colour conversion only inside the
windows) and also times the full-frame YUYV -> BGR conversion of a 2560x720
side-by-side frame, which OpenCV does per frame with ``CAP_PROP_CONVERT_RGB``
on and the tracker's ``raw_yuyv`` path skips.

    python benchmarks/vision_tracker_fps.py [--frames 600] [--encoding bgr8|yuv422_yuy2] [--json out.json]
"""
import argparse
import json
import math
import os
import time

import cv2
import numpy as np

from ipb_sim.camera import model, render
from ipb_sim.camera.image_msg import bgr_to_yuyv
from ipb_vision import config, tracker


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=600)
    ap.add_argument("--encoding", choices=("bgr8", tracker.YUYV), default="bgr8")
    ap.add_argument("--json")
    args = ap.parse_args()
    os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    cv2.setNumThreads(1)
    cam = render.BenchRenderer(model.load_setup(), seed=3)
    w = 2 * math.pi * 1.1
    amp = math.radians(600.0) / w
    t = np.arange(args.frames) / 60.0
    frames = [cam.render([0.45 * math.sin(0.9 * ti), amp * math.sin(w * ti), 0.4 * math.cos(0.9 * ti),
                          amp * w * math.cos(w * ti)], t=ti)[0] for ti in t]
    if args.encoding == tracker.YUYV:
        frames = [bgr_to_yuyv(f) for f in frames]
    out = {"frames": args.frames, "encoding": args.encoding, "cpu": "1 core (sched_setaffinity), cv2.setNumThreads(1)",
           "load_average_1min_at_start": os.getloadavg()[0]}
    for mode in ("tracking", "full_search"):
        trk = tracker.MarkerTracker(config.load_config())
        trk.process(frames[0], args.encoding)
        dt = np.empty(len(frames))
        cpu0 = time.thread_time()
        for k, f in enumerate(frames):
            if mode == "full_search":
                trk.reset()
            t0 = time.perf_counter()
            res = trk.process(f, args.encoding)
            dt[k] = time.perf_counter() - t0
            assert res.ok, res.reason
        cpu = time.thread_time() - cpu0
        ms = dt * 1e3
        out[mode] = {"fps": float(1.0 / dt.mean()), "cpu_fps": float(len(frames) / cpu), "mean_ms": float(ms.mean()),
                     "p50_ms": float(np.percentile(ms, 50)), "p99_ms": float(np.percentile(ms, 99))}
    if args.encoding == tracker.YUYV:
        sbs = np.concatenate([frames[0], frames[1]], axis=1)  # 2560x720 side by side
        bgr = np.empty(sbs.shape[:2] + (3,), np.uint8)
        dt = np.empty(min(200, len(frames)))
        for k in range(len(dt)):
            t0 = time.perf_counter()
            cv2.cvtColor(sbs, cv2.COLOR_YUV2BGR_YUYV, dst=bgr)
            dt[k] = time.perf_counter() - t0
        out["full_frame_yuyv_to_bgr_2560x720_ms"] = {"p50": float(np.percentile(dt * 1e3, 50)),
                                                     "p99": float(np.percentile(dt * 1e3, 99))}
    out["load_average_1min_at_end"] = os.getloadavg()[0]
    print(json.dumps(out, indent=2))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)


if __name__ == "__main__":
    main()
