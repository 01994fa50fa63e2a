"""Benchmark: frames to reacquire after a marker is occluded for 10 frames.

The occluded marker (bob, coupler or both) is painted over with the
background for 10 consecutive frames while the pendulum keeps moving (swings
of 100-600 deg/s peak, occlusions at several phases, 60 fps).  Counted: the
frames after the occlusion ends until the tracker reports an estimate again
(1 = the first visible frame), the error of that first estimate, and whether
any estimate was (wrongly) produced during the occlusion.

    python benchmarks/vision_reacquire.py [--json out.json]
"""
import argparse
import json
import math

import numpy as np

from ipb_sim.camera import model, render
from ipb_vision import config, tracker

OCCLUDED = 10


def hide(frame, px, background, radius=14):
    u, v = (int(round(c)) for c in px)
    frame[v - radius:v + radius, u - radius:u + radius] = background[v - radius:v + radius, u - radius:u + radius]


def trial(cam, which, peak_deg, start):
    trk = tracker.MarkerTracker(config.load_config())
    w = 2 * math.pi * 1.1
    amp = math.radians(peak_deg) / w
    frame = np.empty(cam.shape, np.uint8)
    during, frames_to_reacquire, first_error = 0, None, None
    for k in range(start + OCCLUDED + 10):
        t = k / 60.0
        st = [0.3 * math.sin(0.9 * t), amp * math.sin(w * t), 0.27 * math.cos(0.9 * t), amp * w * math.cos(w * t)]
        _, truth = cam.render(st, t=t, out=frame)
        if start <= k < start + OCCLUDED:
            for name in (("bob", "coupler") if which == "both" else (which,)):
                hide(frame, getattr(truth, name + "_px"), cam.background)
        res = trk.process(frame)
        if start <= k < start + OCCLUDED and res.ok:
            during += 1
        if k >= start + OCCLUDED and res.ok and frames_to_reacquire is None:
            frames_to_reacquire = k - (start + OCCLUDED) + 1
            first_error = abs(math.degrees(res.theta - st[1]))
    return frames_to_reacquire, first_error, during


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json")
    args = ap.parse_args()
    cam = render.BenchRenderer(model.load_setup(), seed=4)
    rows = []
    for which in ("bob", "coupler", "both"):
        for peak in (100.0, 300.0, 600.0):
            for start in (10, 23, 37):
                n, err, during = trial(cam, which, peak, start)
                rows.append({"occluded": which, "peak_rate_deg_s": peak, "start_frame": start,
                             "frames_to_reacquire": n, "first_error_deg": err, "estimates_while_occluded": during})
    worst = max(r["frames_to_reacquire"] or 10 ** 6 for r in rows)
    print(f"{len(rows)} trials; worst frames to reacquire: {worst}; "
          f"estimates while occluded: {sum(r['estimates_while_occluded'] for r in rows)}; "
          f"worst first-estimate error {max(r['first_error_deg'] or 0 for r in rows):.3f} deg")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)


if __name__ == "__main__":
    main()
