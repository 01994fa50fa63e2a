"""Benchmark: tracker angle/cart error on the synthetic camera (ZED 2 distortion on), by pendulum speed.

Each case renders ``--seconds`` of 60 fps video (8 ms exposure motion blur,
2 DN sensor noise, +-10 % lighting drift, cluttered background with a blue
distractor, cart sweeping +-0.45 m so all three regions are seen) and tracks
it with the shipped config, whose plane homography was calibrated from
rendered frames (not copied from the renderer).  Cases: the pendulum at
rest (noise floor), swings with peak rates 100/300/600 deg/s and a constant
600 deg/s spin (full turns).  Truth is the state at the frame's capture time
(mid-exposure).

``--mismatch`` adds the 600 deg/s swing seen by a camera whose intrinsics
differ from the ones the tracker assumes (fx, fy +0.5 %, principal point
+3/-2 px, k1 +10 %, k2 -10 %: a plausible calibration error); the plane
homography is then fitted from rendered hanging-pendulum frames of that
camera with ``ipb vision-calibrate``'s method, as a user would.

``--rolling`` adds the 600 deg/s swing through a rolling shutter with a
15 ms readout, tracked without and with the tracker's compensation.

    python benchmarks/vision_accuracy.py [--seconds 10] [--mismatch] [--rolling] [--json out.json]
"""
import argparse
import json
import math

import dataclasses

import numpy as np

from ipb_sim.camera import model, render
from ipb_vision import calibration, cli_calibrate, config, tracker

CASES = (("still", 0.0), ("swing", 100.0), ("swing", 300.0), ("swing", 600.0), ("spin", 600.0))


def states(kind, peak_deg, t):
    rate = math.radians(peak_deg)
    x, xd = 0.45 * np.sin(0.9 * t), 0.405 * np.cos(0.9 * t)
    if kind == "still":  # noise floor: the estimate's scatter with nothing moving
        return np.tile([0.2, 0.4, 0.0, 0.0], (len(t), 1))
    if kind == "spin":
        return np.column_stack([x, 0.3 + rate * t, xd, np.full_like(t, rate)])
    w = 2 * math.pi * 1.1
    amp = rate / w
    return np.column_stack([x, amp * np.sin(w * t), xd, amp * w * np.cos(w * t)])


def mismatched_setup():
    """The shipped camera with intrinsics off by a plausible calibration error."""
    setup = model.load_setup()
    i = setup.intrinsics
    wrong = dataclasses.replace(i, fx=i.fx * 1.005, fy=i.fy * 1.005, cx=i.cx + 3.0, cy=i.cy - 2.0,
                                k1=i.k1 * 1.1, k2=i.k2 * 0.9)
    return dataclasses.replace(setup, intrinsics=wrong)


def calibrated_config(setup, seed):
    """Tracker config (nominal intrinsics) with the homography fitted from hanging frames of ``setup``."""
    cfg = config.load_config()
    cam = render.BenchRenderer(setup, seed=seed + 100)
    pixels, plane = [], []
    for x in (-0.6, 0.0, 0.6):
        pixels += list(cli_calibrate.hanging_markers(cfg, cam.render([x, 0.0])[0]))
        plane += [(x, 0.0), (x, -cfg.pendulum_length)]
    homography, _ = calibration.calibrate_plane(cfg, np.array(pixels), np.array(plane))
    return cfg.with_homography(homography)


def run_case(kind, peak_deg, seconds, seed, setup=None, readout=0.0, compensate=False):
    cfg = config.load_config() if setup is None else calibrated_config(setup, seed)
    if compensate:
        cfg = config.config_from_dict({**cfg.to_dict(), "camera": {**cfg.to_dict()["camera"], "readout_time": readout}})
    cam = render.BenchRenderer(setup or model.load_setup(), exposure=0.008, noise_sigma=2.0, lighting_drift=0.1,
                               drift_period=4.0, seed=seed, readout_time=readout)
    trk = tracker.MarkerTracker(cfg)
    t = np.arange(0.0, seconds, 1 / 60.0)
    st = states(kind, peak_deg, t)
    frame = np.empty(cam.shape, np.uint8)
    ang, cart, lost = [], [], 0
    for k in range(len(t)):
        cam.render(st[k], t=t[k], out=frame)
        res = trk.process(frame, stamp=t[k])
        if not res.ok:
            lost += 1
            continue
        ang.append(math.degrees(math.remainder(res.theta - st[k, 1], 2 * math.pi)))
        cart.append(1e3 * (res.x - st[k, 0]))
    a, c = np.abs(ang), np.abs(cart)
    label = kind + (" (intrinsics off)" if setup is not None else "")
    if readout:
        label += f" (rolling {readout * 1e3:g} ms, {'compensated' if compensate else 'uncompensated'})"
    return {"motion": label, "peak_rate_deg_s": peak_deg,
            "frames": len(t), "lost": lost, "full_searches": trk.full_searches,
            "angle_error_deg": {"mean": float(a.mean()), "p95": float(np.percentile(a, 95)), "max": float(a.max()),
                                "bias": float(np.mean(ang)), "std": float(np.std(ang))},
            "cart_error_mm": {"mean": float(c.mean()), "p95": float(np.percentile(c, 95)), "max": float(c.max())}}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--mismatch", action="store_true", help="add the intrinsics-mismatch case")
    ap.add_argument("--rolling", action="store_true", help="add the rolling-shutter cases")
    ap.add_argument("--json")
    args = ap.parse_args()
    results = [run_case(kind, peak, args.seconds, args.seed) for kind, peak in CASES]
    if args.mismatch:
        results.append(run_case("swing", 600.0, args.seconds, args.seed, mismatched_setup()))
    if args.rolling:
        for compensate in (False, True):
            results.append(run_case("swing", 600.0, args.seconds, args.seed, readout=0.015, compensate=compensate))
    for r in results:
        a, c = r["angle_error_deg"], r["cart_error_mm"]
        print(f"{r['motion']:48s} {r['peak_rate_deg_s']:5.0f} deg/s: angle mean {a['mean']:.3f} p95 {a['p95']:.3f} "
              f"max {a['max']:.3f} std {a['std']:.3f} deg; cart mean {c['mean']:.2f} p95 {c['p95']:.2f} mm; "
              f"lost {r['lost']}/{r['frames']}, full searches {r['full_searches']}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=2)


if __name__ == "__main__":
    main()
