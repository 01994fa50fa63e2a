"""Render the bench as the camera sees it, from a plant state ``[x, theta, x_dot, theta_dot]``.

The static part (cluttered background, rails, end blocks) is drawn once.  Per
frame only the moving part (cart, rod, coupler and bob markers) is drawn, into
the region of interest it covers, at several instants across the exposure and
averaged, which is motion blur.  Then sensor noise and the optional lighting
drift are applied to the whole frame.  Polygons are sampled densely and pushed
through :func:`ipb_sim.camera.model.project`, so edges bend with the lens
distortion, and filled anti-aliased with 1/16 px vertex precision.

The frame's capture time is the middle of the exposure; the returned ground
truth is the projection of the marker centres at that instant.
"""
from dataclasses import dataclass

import cv2
import numpy as np

from .model import CameraConfigError, marker_positions, plane_points, project

_SHIFT = 4  # fractional bits of the polygon vertices handed to cv2.fillPoly
_SCALE = float(1 << _SHIFT)
_CIRCLE_VERTICES = 48
_EDGE_VERTICES = 8


@dataclass
class RenderTruth:
    """Ground truth of one frame: marker centres [px, distorted image] and state."""

    coupler_px: np.ndarray
    bob_px: np.ndarray
    x: float
    theta: float
    substeps: int


def _circle(center, radius, n=_CIRCLE_VERTICES):
    ang = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.column_stack([center[0] + radius * np.cos(ang), center[1] + radius * np.sin(ang)])


def _quad(corners, n=_EDGE_VERTICES):
    """Closed polygon through ``corners`` with ``n`` samples per edge (edges bend under distortion)."""
    pts = []
    for a, b in zip(corners, np.roll(corners, -1, axis=0)):
        s = np.linspace(0.0, 1.0, n, endpoint=False)[:, None]
        pts.append(a + s * (b - a))
    return np.vstack(pts)


def _hsv_colour(rng, avoid_blue):
    """A random BGR clutter colour; with ``avoid_blue`` never inside the marker hue band."""
    while True:
        h = int(rng.integers(0, 180))
        s = int(rng.integers(0, 256))
        v = int(rng.integers(40, 256))
        if not avoid_blue or not (85 <= h <= 140 and s > 60):
            break
    bgr = cv2.cvtColor(np.uint8([[[h, s, v]]]), cv2.COLOR_HSV2BGR)[0, 0]
    return tuple(int(c) for c in bgr)


class BenchRenderer:
    """Synthetic camera frames of the bench.

    Parameters
    ----------
    setup : ipb_sim.camera.model.CameraSetup
        Intrinsics, pose and scene geometry.
    exposure : float
        Exposure time [s]; 0 disables motion blur.
    noise_sigma : float
        Standard deviation of the additive Gaussian sensor noise [DN].
    lighting_drift : float
        Relative amplitude of a slow global brightness oscillation (0 = off).
    drift_period : float
        Period of the lighting oscillation [s].
    clutter : int
        Number of random background objects.
    distractors : int
        Blue objects in the background, placed where the pendulum never goes.
    seed : int
        Seed of the background, noise and drift.
    max_substeps : int
        Upper bound of the exposure sub-samples (blur quality vs cost).
    substep_px : float
        Bob travel between exposure sub-samples [px]; below the ~1 px anti-aliased
        edge width the average of the copies is a smooth streak.
    readout_time : float
        Rolling-shutter readout, first to last row [s]; 0 is a global shutter.
        The capture time is that of the middle row.
    """

    def __init__(self, setup, exposure=0.008, noise_sigma=2.0, lighting_drift=0.0,
                 drift_period=7.0, clutter=60, distractors=1, seed=0, max_substeps=24, substep_px=0.75,
                 readout_time=0.0):
        if exposure < 0 or noise_sigma < 0 or max_substeps < 1 or readout_time < 0:
            raise CameraConfigError("exposure, noise_sigma, readout_time must be >= 0 and max_substeps >= 1")
        self.setup = setup
        self.exposure = float(exposure)
        self.noise_sigma = float(noise_sigma)
        self.lighting_drift = float(lighting_drift)
        self.drift_period = float(drift_period)
        self.max_substeps = int(max_substeps)
        self.substep_px = float(substep_px)
        self.readout_time = float(readout_time)
        self._rng = np.random.default_rng(seed)
        intr = setup.intrinsics
        self.shape = (intr.height, intr.width, 3)
        self.background = self._draw_static(clutter, distractors)
        self._noise_pad = 64
        if self.noise_sigma > 0:
            # Noise bank read at a random row offset per frame; split into positive and negative
            # uint8 parts because saturating uint8 add/subtract is ~10x faster than a mixed-type add.
            bank = np.rint(self._rng.standard_normal(
                (2, intr.height + self._noise_pad, intr.width, 3), dtype=np.float32) * self.noise_sigma)
            self._noise_plus = np.clip(bank, 0, 255).astype(np.uint8)
            self._noise_minus = np.clip(-bank, 0, 255).astype(np.uint8)
        self._accumulator = np.zeros(self.shape, np.float32)
        self._templates = self._moving_templates()
        self._tpl_x = np.concatenate([poly[:, 0] for poly, _, _ in self._templates])
        self._tpl_y = np.concatenate([poly[:, 1] for poly, _, _ in self._templates])
        self._tpl_swings = np.concatenate([np.full(len(poly), swings) for poly, swings, _ in self._templates])
        self._tpl_cuts = np.cumsum([len(poly) for poly, _, _ in self._templates])[:-1]

    # -- static part --------------------------------------------------------------------------
    def _fill(self, image, plane_xy, bgr, z=None):
        """Fill a pendulum-plane (or depth ``z``) polygon, projected through the lens."""
        px = project(self.setup, plane_points(self.setup, plane_xy, z))
        cv2.fillPoly(image, [np.rint(px * _SCALE).astype(np.int32)], bgr, cv2.LINE_AA, _SHIFT)

    def _draw_static(self, clutter, distractors):
        rng = self._rng
        h, w, _ = self.shape
        img = np.empty(self.shape, np.uint8)
        # Wall with a vertical brightness gradient and low-frequency texture.
        ramp = np.linspace(150, 105, h, dtype=np.float32)[:, None, None]
        texture = cv2.resize(rng.normal(0.0, 12.0, (h // 40, w // 40, 1)).astype(np.float32), (w, h),
                             interpolation=cv2.INTER_CUBIC)[:, :, None]
        tint = np.array([0.92, 1.0, 1.05], np.float32)  # warm wall
        img[:] = np.clip((ramp + texture) * tint, 0, 255).astype(np.uint8)
        for _ in range(clutter):
            colour = _hsv_colour(rng, avoid_blue=True)
            cx, cy = rng.uniform(0, w), rng.uniform(0, h)
            size = rng.uniform(8, 90)
            kind = rng.integers(0, 3)
            if kind == 0:
                cv2.rectangle(img, (int(cx), int(cy)), (int(cx + size), int(cy + 0.6 * size)), colour, -1,
                              cv2.LINE_AA)
            elif kind == 1:
                cv2.circle(img, (int(cx), int(cy)), int(size / 2), colour, -1, cv2.LINE_AA)
            else:
                cv2.line(img, (int(cx), int(cy)), (int(cx + rng.uniform(-150, 150)), int(cy + size)), colour,
                         int(rng.integers(1, 6)), cv2.LINE_AA)
        scene = self.setup.scene
        reach = scene.pendulum_length + 2.5 * scene.bob_marker_radius
        half = scene.track_length / 2.0
        # Blue distractors (a mug, a book...) outside the pendulum's reach, at the image top.
        for i in range(distractors):
            u = (i + 0.5) * w / max(distractors, 1) * 0.8 + 0.1 * w
            top = project(self.setup, plane_points(self.setup, [[0.0, reach]]))[0, 1]
            v = min(top - 40.0, 60.0)
            if v > 15:
                cv2.circle(img, (int(u), int(v)), 12, self.setup.scene.marker_bgr, -1, cv2.LINE_AA)
        # Table edge below the bench, then the rails and end blocks behind the pendulum plane.
        table_y = -reach - 0.1
        self._fill(img, _quad(np.array([[-3.0, table_y], [3.0, table_y], [3.0, table_y - 2.0],
                                        [-3.0, table_y - 2.0]])), (60, 85, 110), z=scene.track_z)
        for rail_y in (0.012, -0.028):
            self._fill(img, _quad(np.array([[-half, rail_y + 0.01], [half, rail_y + 0.01], [half, rail_y - 0.01],
                                            [-half, rail_y - 0.01]]), n=40), scene.track_bgr, z=scene.track_z)
        for end in (-half, half):
            block = np.array([[end - 0.05, 0.05], [end + 0.05, 0.05], [end + 0.05, table_y],
                              [end - 0.05, table_y]])
            self._fill(img, _quad(block), (90, 110, 120), z=scene.track_z)
        return img

    # -- moving part --------------------------------------------------------------------------
    def _moving_templates(self):
        """Painter-ordered (polygon [m] at x=0 hanging, swings with theta?, BGR) of the moving parts."""
        scene = self.setup.scene
        cw, ch, rw = scene.cart_width / 2.0, scene.cart_height / 2.0, scene.rod_width / 2.0
        length = scene.pendulum_length
        return [(_quad(np.array([[-cw, ch], [cw, ch], [cw, -ch], [-cw, -ch]])), False, scene.cart_bgr),
                (_quad(np.array([[-rw, 0.0], [-rw, -length], [rw, -length], [rw, 0.0]])), True, scene.rod_bgr),
                (_circle((0.0, 0.0), scene.coupler_marker_radius), False, scene.marker_bgr),
                (_circle((0.0, -length), scene.bob_marker_radius), True, scene.marker_bgr)]

    def _substep_states(self, state):
        x, theta = float(state[0]), float(state[1])
        xd = float(state[2]) if len(state) > 2 else 0.0
        thd = float(state[3]) if len(state) > 3 else 0.0
        if self.exposure <= 0:
            return np.array([[x, theta]])
        scene = self.setup.scene
        # Bob travel over the exposure in pixels sets the number of sub-samples (substep_px apart).
        ends = [marker_positions(scene, x + s * xd * self.exposure / 2, theta + s * thd * self.exposure / 2)[1]
                for s in (-1.0, 1.0)]
        travel_m = np.hypot(*(ends[1] - ends[0]))
        depth = max(abs(self.setup.pose.position[2] - scene.pendulum_plane_z), 1e-3)
        travel_px = travel_m * self.setup.intrinsics.fx / depth
        n = int(np.clip(np.ceil(travel_px / self.substep_px) + 1, 1, self.max_substeps))
        offsets = (np.arange(n) + 0.5) / n - 0.5 if n > 1 else np.zeros(1)
        dt = offsets * self.exposure
        return np.column_stack([x + xd * dt, theta + thd * dt])

    def render(self, state, t=0.0, out=None):
        """Render one frame.

        Parameters
        ----------
        state : sequence of float
            ``[x m, theta rad]`` or ``[x, theta, x_dot m/s, theta_dot rad/s]`` at the capture time
            (middle of the exposure); velocities drive the motion blur.
        t : float
            Capture time [s], used by the lighting drift.
        out : numpy.ndarray, optional
            ``(H, W, 3) uint8`` buffer to render into.

        Returns
        -------
        frame : numpy.ndarray
            BGR8 image ``(H, W, 3)``.
        truth : RenderTruth
        """
        if len(state) < 2 or not np.all(np.isfinite(np.asarray(state, dtype=float))):
            raise CameraConfigError(f"state must be finite [x, theta, ...], got {state!r}")
        frame = np.empty(self.shape, np.uint8) if out is None else out
        frame[:] = self.background
        subs = self._substep_states(state)
        x_dot, theta_dot = (float(state[k]) if len(state) > k else 0.0 for k in (2, 3))
        polys, colours = self._project_substeps(subs, x_dot, theta_dot)
        allpts = np.vstack([p for group in polys for p in group]) / _SCALE
        h, w, _ = self.shape
        x0 = int(np.clip(np.floor(allpts[:, 0].min()) - 3, 0, w))
        x1 = int(np.clip(np.ceil(allpts[:, 0].max()) + 4, 0, w))
        y0 = int(np.clip(np.floor(allpts[:, 1].min()) - 3, 0, h))
        y1 = int(np.clip(np.ceil(allpts[:, 1].max()) + 4, 0, h))
        if x1 > x0 and y1 > y0:
            roi_bg = self.background[y0:y1, x0:x1]
            acc = self._accumulator[: y1 - y0, : x1 - x0]
            acc[:] = 0.0
            layer = np.empty_like(roi_bg)
            offset = np.array([x0, y0], np.int32) * int(_SCALE)
            for group in polys:
                layer[:] = roi_bg
                for pts, colour in zip(group, colours):
                    cv2.fillPoly(layer, [pts - offset], colour, cv2.LINE_AA, _SHIFT)
                cv2.accumulate(layer, acc)
            frame[y0:y1, x0:x1] = np.clip(acc * (1.0 / len(polys)) + 0.5, 0, 255).astype(np.uint8)
        self._apply_lighting_and_noise(frame, t)
        scene = self.setup.scene
        truth_px = project(self.setup, plane_points(self.setup, marker_positions(scene, state[0], state[1])))
        return frame, RenderTruth(truth_px[0], truth_px[1], float(state[0]), float(state[1]), len(polys))

    def _plane_vertices(self, xs, thetas):
        """Pendulum-plane vertices ``(n, M, 2)`` of all moving parts for per-vertex states ``(n, M)``.

        Parts that swing are the hanging template rotated by theta (CCW), which
        puts the bob at ``(x + l sin theta, -l cos theta)`` as the contract says.
        """
        tx, ty, swings = self._tpl_x, self._tpl_y, self._tpl_swings
        c, s = np.cos(thetas), np.sin(thetas)
        return np.stack([np.where(swings, c * tx - s * ty, tx) + xs, np.where(swings, s * tx + c * ty, ty)
                         + 0.0 * xs], axis=2)

    def _project_substeps(self, subs, x_dot=0.0, theta_dot=0.0):
        """All sub-step polygons projected in one call: list (per sub-step) of int32 vertex arrays.

        With a rolling shutter each vertex is drawn where the bench is when its
        row is exposed: ``(v - v_ref) * readout_time / H`` after the reference
        (middle) row, found from a first projection at the sub-step's instant.
        """
        n, m = len(subs), len(self._tpl_x)
        xs = np.broadcast_to(subs[:, 0:1], (n, m))
        thetas = np.broadcast_to(subs[:, 1:2], (n, m))
        flat = self._plane_vertices(xs, thetas)
        pix = project(self.setup, plane_points(self.setup, flat.reshape(-1, 2))).reshape(n, m, 2)
        if self.readout_time > 0 and (x_dot or theta_dot):
            h = self.shape[0]
            delay = (pix[:, :, 1] - 0.5 * (h - 1)) * (self.readout_time / h)
            flat = self._plane_vertices(xs + x_dot * delay, thetas + theta_dot * delay)
            pix = project(self.setup, plane_points(self.setup, flat.reshape(-1, 2))).reshape(n, m, 2)
        pix = np.rint(pix * _SCALE).astype(np.int32)
        return [np.split(step, self._tpl_cuts) for step in pix], [colour for _, _, colour in self._templates]

    def _apply_lighting_and_noise(self, frame, t):
        if self.lighting_drift:
            gain = 1.0 + self.lighting_drift * np.sin(2.0 * np.pi * t / self.drift_period)
            cv2.convertScaleAbs(frame, frame, alpha=gain)
        if self.noise_sigma > 0:
            h = self.shape[0]
            k = int(self._rng.integers(0, 2))
            dy = int(self._rng.integers(0, self._noise_pad))
            cv2.add(frame, self._noise_plus[k, dy:dy + h], frame)
            cv2.subtract(frame, self._noise_minus[k, dy:dy + h], frame)
