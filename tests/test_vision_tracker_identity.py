"""Issue 15: the coupler and bob markers never swap identity (ipb_vision.tracker on synthetic video).

The coupler is identified as the marker on the track line, checked on every
frame; these runs use the synthetic camera (ZED 2 distortion, 8 ms motion
blur, 2 DN noise, a cluttered background) with both markers painted the same
size, so marker area cannot tell them apart (the issue's independent video).
A *swapped* frame is an estimate whose coupler centroid is not at the true
coupler (> 3 px): 0 are allowed; the angle error of every estimate stays as in
test_vision_tracker.py (0.5 deg on moving frames).
"""
import dataclasses
import math

import cv2
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ipb_sim.camera import model, render
from ipb_vision import config, tracker

FPS = 60.0
#: Small-swing rate of the thesis pendulum, m g l_c / (I + m l_c^2) [1/s^2] (tables 3.9/4.1).
OMEGA0_SQ = 0.085 * 9.81 * 0.2585 / (0.005 + 0.085 * 0.2585 ** 2)


@pytest.fixture(scope="module")
def cfg():
    return config.load_config()


@pytest.fixture(scope="module")
def camera():
    setup = model.load_setup()
    equal = dataclasses.replace(setup.scene, bob_marker_radius=setup.scene.coupler_marker_radius)
    return render.BenchRenderer(dataclasses.replace(setup, scene=equal), exposure=0.008, noise_sigma=2.0, seed=7)


def free_swing(theta0_deg, seconds):
    """States ``[x, theta, x_dot, theta_dot]`` at 60 fps of a pendulum released from rest (no friction)."""
    t = np.arange(0.0, seconds, 1.0 / FPS)
    sol = solve_ivp(lambda _, y: [y[1], -OMEGA0_SQ * math.sin(y[0])], (0.0, t[-1]), [math.radians(theta0_deg), 0.0],
                    t_eval=t, rtol=1e-9, atol=1e-12)
    return t, sol.y.T


def run(cfg, camera, x, thetas, rates, xdots=None, paint=None):
    """Track a rendered sequence; returns (estimates, swapped, angle errors [deg], tracker)."""
    trk = tracker.MarkerTracker(cfg)
    xs = np.broadcast_to(x, len(thetas))
    xdots = np.zeros(len(thetas)) if xdots is None else xdots
    estimates, swapped, errors = 0, 0, []
    for k, (xk, th, om, xd) in enumerate(zip(xs, thetas, rates, xdots)):
        frame, truth = camera.render([xk, th, xd, om], t=k / FPS)
        if paint is not None:
            paint(frame, truth, k)
        res = trk.process(frame, stamp=k / FPS)
        if not res.ok:
            assert res.x is None and res.theta is None
            continue
        estimates += 1
        swapped += int(np.hypot(*(res.coupler_px - truth.coupler_px)) > 3.0)
        errors.append(math.degrees(math.remainder(res.theta - truth.theta, 2 * math.pi)))
    return estimates, swapped, np.abs(errors), trk


@pytest.mark.parametrize("x", [-0.7, 0.0, 0.7])
@pytest.mark.parametrize("theta0", [80.0, 89.0, 90.0, 91.0, 100.0, -90.0])
def test_release_near_horizontal_never_swaps(cfg, camera, x, theta0):
    _, states = free_swing(theta0, 1.5)
    n, swapped, errors, trk = run(cfg, camera, x, states[:, 0], states[:, 1])
    assert swapped == 0
    assert n >= len(states) - 6  # only frames with both markers on the track line wait (rod within ~0.6 deg)
    assert errors.max() < 0.5
    assert trk.reacquisitions == 0


@pytest.mark.parametrize("x", [-0.7, 0.7])
def test_release_from_upright_never_swaps(cfg, camera, x):
    _, states = free_swing(179.0, 2.0)  # falls over and swings through both horizontals
    n, swapped, errors, _ = run(cfg, camera, x, states[:, 0], states[:, 1])
    assert swapped == 0 and n == len(states)
    assert errors.max() < 0.5


@pytest.mark.parametrize("start_deg", [90.0, -90.0, 0.3])
def test_spinning_over_the_top_never_swaps(cfg, camera, start_deg):
    t = np.arange(0.0, 1.5, 1.0 / FPS)
    omega = math.radians(600.0)
    x, xdot = 0.45 * np.sin(2.0 * t), 0.9 * np.cos(2.0 * t)
    n, swapped, errors, _ = run(cfg, camera, x, math.radians(start_deg) + omega * t, np.full_like(t, omega), xdot)
    assert swapped == 0 and n >= len(t) - 1  # a start with the rod along the track waits one frame
    assert errors.max() < 0.7  # the tracker before issue 15 had 0.58 deg on these frames (cart at 0.9 m/s, blur)


@pytest.mark.parametrize("near", ["coupler", "bob"])
def test_blue_object_crossing_near_a_marker_never_swaps(cfg, camera, near):
    """A marker-sized blue disc sweeps past a marker, 20-40 px from it, through its tracking window."""
    _, states = free_swing(30.0, 1.5)

    def paint(frame, truth, k):
        centre = getattr(truth, near + "_px")
        u = int(centre[0] - 120 + 3 * k)  # crosses the window left to right
        v = int(centre[1] - 26 if near == "coupler" else centre[1] + 30)
        cv2.circle(frame, (u, v), 8, (200, 60, 20), -1, cv2.LINE_AA)

    n, swapped, errors, _ = run(cfg, camera, 0.3, states[:, 0], states[:, 1], paint=paint)
    assert swapped == 0 and n >= 0.9 * len(states)
    assert errors.max() < 0.5


def test_a_swap_is_caught_counted_and_never_published(cfg, camera):
    """The issue's failure: the bob taken for the coupler (injected), then the pendulum hangs."""
    trk = tracker.MarkerTracker(cfg)
    assert trk.process(camera.render([0.2, math.radians(91.0)])[0]).ok
    trk._markers = trk._markers[::-1]  # the swapped identities of the frame 0
    frame, truth = camera.render([0.2, math.radians(89.0)])
    res = trk.process(frame)
    assert res.ok and "off the track line" in res.reacquired and trk.reacquisitions == 1
    np.testing.assert_allclose(res.coupler_px, truth.coupler_px, atol=0.5)
    assert res.theta == pytest.approx(math.radians(89.0), abs=0.01)


def test_coupler_hijacked_by_a_blob_off_the_track_is_reacquired(cfg, camera):
    trk = tracker.MarkerTracker(cfg)
    assert trk.process(camera.render([0.0, 0.5])[0]).ok
    frame, truth = camera.render([0.0, 0.52])
    u, v = (int(round(c)) for c in truth.coupler_px)
    hidden = frame.copy()
    hidden[v - 14:v + 14, u - 14:u + 14] = camera.background[v - 14:v + 14, u - 14:u + 14]
    cv2.circle(hidden, (u, v - 30), 8, (200, 60, 20), -1)  # a blue blob 30 px above where the coupler was
    cv2.circle(hidden, (u + 300, v), 8, (200, 60, 20), -1)  # and the coupler itself moved 300 px right
    res = trk.process(hidden)
    assert not res.ok and trk.reacquisitions == 1  # no pair with a coupler on the track: nothing published
    res = trk.process(frame)
    assert res.ok and res.theta == pytest.approx(0.52, abs=0.01)


def test_track_tolerance_is_validated(cfg):
    data = cfg.to_dict()
    with pytest.raises(config.TrackerConfigError, match="track_tolerance"):
        config.config_from_dict({**data, "plane": {**data["plane"], "track_tolerance": 0.0}})
    assert config.config_from_dict(data).track_tolerance == cfg.track_tolerance == 0.005
