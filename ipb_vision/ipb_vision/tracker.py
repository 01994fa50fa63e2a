"""Blue-marker tracker: frame -> cart position ``x`` [m] and pendulum angle ``theta`` [rad].

Method (thesis section 6.2, made sub-pixel and cheap):

1. Each marker (coupler at the pivot, bob) is searched in a ``roi_size``
   square around where it is predicted (last centroid + last pixel velocity),
   then in a second square further ahead in the direction of motion; only if
   both miss is the whole frame searched (at half resolution for seeds, each
   then measured at full resolution in a window).  HSV ``inRange`` mask,
   8-connected components, the component nearest the prediction with a
   plausible area wins; its moment centroid is the marker position [px].
   A blob cut by the window edge is re-searched in a window centred on it.
2. Centroids are undistorted (``cv2.undistortPoints``) and mapped by the
   track-plane homography to ``(X, Y)`` [m] in the pendulum plane.
3. ``x = X_coupler``; ``theta = atan2(dX, -dY)`` of the bob relative to the
   coupler, which is the contract's convention (0 hanging down, CCW positive
   seen from the camera), unwrapped against the previous estimate when it is
   recent, else in ``[-pi/2, 3pi/2)``.
4. With a rolling shutter (``camera.readout_time`` > 0) each centroid is
   first moved back along its pixel velocity to the middle row's time.
5. Identity: the coupler is bolted to the cart, so it is the marker on the
   track line (``|Y| <= plane.track_tolerance``; never "the higher one"), and
   the bob is the marker at ``pendulum_length`` from it (within
   ``length_tolerance``).  Acquisition picks the pair by that rule; with the
   rod along the track both fit, and no estimate is given until a frame
   tells them apart (the marker that stays on the line is the coupler).
   Every frame is checked: a tracked pair with the coupler off the line or
   the wrong distance is a swap or a wrong blob, so the frame is searched
   again from scratch (:attr:`MarkerTracker.reacquisitions`); a pair that
   fails is never returned as an estimate.

A missing marker yields ``ok=False`` and a reason, never a guessed angle.
All image buffers (window and half-resolution HSV, mask, labels) are allocated once.

Frames are ``bgr8``, ``rgb8`` or ``yuv422_yuy2`` (YUYV, what a UVC camera such
as the ZED 2 delivers natively, 2 bytes/pixel): YUYV is converted to colour
only inside the windows, so a tracked frame never gets a full-size colour
conversion (only a full-frame search converts the whole image, into a buffer
allocated once).
"""
import math
from dataclasses import dataclass

import cv2
import numpy as np

from .calibration import apply_homography, undistort_pixels
from ipb_msgs.errors import IpbError

#: sensor_msgs/Image encoding of YUYV 4:2:2 (Y0 U Y1 V per pixel pair).
YUYV = "yuv422_yuy2"
#: ROS sensor_msgs/Image encodings the tracker reads, and bytes per pixel of each.
ENCODINGS = {"bgr8": 3, "rgb8": 3, YUYV: 2}
_TO_HSV = {"bgr8": cv2.COLOR_BGR2HSV, "rgb8": cv2.COLOR_RGB2HSV, YUYV: cv2.COLOR_BGR2HSV}
COUPLER, BOB = 0, 1
#: Most blobs a full-frame search measures (largest first); bounds its cost in a blue-cluttered scene.
MAX_SEEDS = 12
#: Frames without an estimate after which theta is no longer unwrapped against the last one
#: (10 frames at 60 fps is 167 ms: half a turn at 1080 deg/s).
UNWRAP_MAX_FRAMES = 10


class BadFrameError(IpbError, ValueError):
    """The frame cannot be processed (empty, wrong size, wrong encoding or dtype)."""


@dataclass
class TrackResult:
    """Outcome of one frame.

    ``ok`` True: ``x`` [m], ``theta`` [rad] and both centroids [px] (as seen in the
    image, before any rolling-shutter compensation) are set.
    ``ok`` False: they are None and ``reason`` says why.  ``search`` names the
    window that found each marker: ``"roi"``, ``"ahead"``, ``"full"`` or ``"lost"``.
    ``reacquired``, when not empty, is why the tracked markers were dropped and
    searched for again in this frame (a swap or a wrong blob).
    """

    ok: bool
    x: float = None
    theta: float = None
    coupler_px: np.ndarray = None
    bob_px: np.ndarray = None
    reason: str = ""
    search: tuple = ("lost", "lost")
    reacquired: str = ""


def check_frame(frame, encoding, width, height):
    """Return the image to track (the left half of a ZED side-by-side frame) or raise BadFrameError."""
    if encoding not in ENCODINGS:
        raise BadFrameError(f"unsupported encoding {encoding!r} (want one of {sorted(ENCODINGS)})")
    if not isinstance(frame, np.ndarray) or frame.size == 0:
        raise BadFrameError("empty frame")
    c = ENCODINGS[encoding]
    if frame.dtype != np.uint8 or frame.ndim != 3 or frame.shape[2] != c:
        raise BadFrameError(f"{encoding} frame must be HxWx{c} uint8, got shape {frame.shape} dtype {frame.dtype}")
    h, w = frame.shape[:2]
    if (h, w) == (height, 2 * width):
        return frame[:, :width]  # ZED side-by-side stereo: left image, a view (no copy)
    if (h, w) != (height, width):
        raise BadFrameError(f"frame is {w}x{h}, tracker is configured for {width}x{height}")
    return frame


class _Marker:
    """Last centroid [px] and pixel velocity [px/frame] of one marker."""

    def __init__(self):
        self.pos = None
        self.vel = np.zeros(2)

    def found(self, pos, consecutive):
        self.vel = pos - self.pos if (consecutive and self.pos is not None) else np.zeros(2)
        self.pos = pos

    def lose(self):
        self.pos = None
        self.vel = np.zeros(2)


class MarkerTracker:
    """Stateful tracker of the two markers; call :meth:`process` once per frame in order.

    Parameters
    ----------
    cfg : ipb_vision.config.TrackerConfig
    unwrap_gap : float
        Longest gap [s] (with stamps) or :data:`UNWRAP_MAX_FRAMES` frames
        without an estimate across which theta is unwrapped continuously;
        after a longer one the pendulum may have turned by more than half a
        turn, so theta restarts in ``[-pi/2, 3pi/2)``.
    """

    def __init__(self, cfg, unwrap_gap=0.15):
        self.cfg = cfg
        s = cfg.roi_size
        if cfg.width < s or cfg.height < s:
            raise BadFrameError("image smaller than the tracking window")
        self._low = np.array(cfg.hsv_low, np.uint8)
        self._high = np.array(cfg.hsv_high, np.uint8)
        self._hsv_roi = np.empty((s, s, 3), np.uint8)
        self._bgr_roi = np.empty((s, s, 3), np.uint8)  # a YUYV window in colour
        self._bgr_full = None  # a YUYV frame in colour, for a full-frame search (allocated once)
        self._mask_roi = np.empty((s, s), np.uint8)
        self._labels_roi = np.empty((s, s), np.int32)
        self._small_size = (cfg.width // 2, cfg.height // 2)
        self._small = np.empty((cfg.height // 2, cfg.width // 2, 3), np.uint8)
        self._hsv_small = np.empty_like(self._small)
        self._mask_small = np.empty(self._small.shape[:2], np.uint8)
        self._markers = (_Marker(), _Marker())
        self._theta = None
        self._frame = 0
        self._last_ok_frame = 0
        self._last_ok_stamp = None
        self._prev_stamp = None
        self.unwrap_gap = float(unwrap_gap)
        self.full_searches = 0
        self.reacquisitions = 0
        self._provisional = False  # identities acquired with both markers on the track, not yet confirmed

    def reset(self):
        """Forget both markers (next frame searches the whole image)."""
        for m in self._markers:
            m.lose()
        self._theta = None
        self._provisional = False

    # -- blob search ----------------------------------------------------------------------------
    def _components(self, image, enc, hsv, mask, labels):
        if enc == YUYV:
            image = cv2.cvtColor(image, cv2.COLOR_YUV2BGR_YUYV, dst=self._bgr_roi)
        cv2.cvtColor(image, _TO_HSV[enc], dst=hsv)
        cv2.inRange(hsv, self._low, self._high, dst=mask)
        n, _, stats, cents = cv2.connectedComponentsWithStats(mask, labels=labels, connectivity=8,
                                                              ltype=cv2.CV_32S)
        area = stats[1:n, cv2.CC_STAT_AREA]
        keep = (area >= self.cfg.min_area_px) & (area <= self.cfg.max_area_px)
        return stats[1:n][keep], cents[1:n][keep]

    def _search_window(self, image, enc, center, recentred=False):
        """``(centroid [px], area [px])`` of the blob nearest ``center`` in the window around it, or None."""
        s = self.cfg.roi_size
        h, w = image.shape[:2]
        x0 = int(min(max(round(center[0]) - s // 2, 0), w - s))
        if enc == YUYV:
            x0 -= x0 % 2  # a YUYV window starts on a pixel pair
        y0 = int(min(max(round(center[1]) - s // 2, 0), h - s))
        stats, cents = self._components(image[y0:y0 + s, x0:x0 + s], enc, self._hsv_roi, self._mask_roi,
                                        self._labels_roi)
        if len(cents) == 0:
            return None
        local = np.asarray(center, float) - (x0, y0)
        i = int(np.argmin(np.sum((cents - local) ** 2, axis=1)))
        left, top, bw, bh = stats[i, :4]
        cut = ((left == 0 and x0 > 0) or (top == 0 and y0 > 0) or (left + bw == s and x0 + s < w)
               or (top + bh == s and y0 + s < h))
        if cut and not recentred:
            return self._search_window(image, enc, cents[i] + (x0, y0), recentred=True)
        return None if cut else (cents[i] + (x0, y0), int(stats[i, cv2.CC_STAT_AREA]))

    def _track_marker(self, image, enc, marker):
        if marker.pos is None:
            return None, "lost"
        ahead = marker.pos + marker.vel
        found = self._search_window(image, enc, ahead)
        if found is not None:
            return found[0], "roi"
        if np.hypot(*marker.vel) > 2.0:
            found = self._search_window(image, enc, marker.pos + 2.5 * marker.vel)
            if found is not None:
                return found[0], "ahead"
        return None, "lost"

    def _full_frame_blobs(self, image, enc):
        """Centroids ``(n, 2)`` and areas of the marker-coloured blobs anywhere in the frame.

        Seeds come from external contours of the mask of a half-resolution copy
        (cheap on a mostly empty mask); each is then measured at full
        resolution in a window, exactly as when tracking.
        """
        cv2.resize(image, self._small_size, dst=self._small, interpolation=cv2.INTER_NEAREST)
        cv2.cvtColor(self._small, _TO_HSV[enc], dst=self._hsv_small)
        cv2.inRange(self._hsv_small, self._low, self._high, dst=self._mask_small)
        contours, _ = cv2.findContours(self._mask_small, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        boxes = sorted((cv2.boundingRect(c) for c in contours), key=lambda b: -b[2] * b[3])[:MAX_SEEDS]
        cents, areas = [], []
        for x, y, w, h in boxes:
            found = self._search_window(image, enc, (2.0 * x + w - 0.5, 2.0 * y + h - 0.5))
            if found is not None and all(np.hypot(*(found[0] - c)) > 1.0 for c in cents):
                cents.append(found[0])
                areas.append(found[1])
        return np.array(cents, float).reshape(-1, 2), np.array(areas, float)

    def _full_search(self, image, enc, known):
        """Find the missing markers in the whole frame; ``known`` holds centroids already found.

        Acquisition rule: the coupler is a blob on the track line (``|Y| <=
        track_tolerance`` in the plane, within the track's length), the bob a
        blob at ``pendulum_length`` from it; the pair with the smallest
        ``|distance - length| + |Y_coupler|`` wins.  Returns ``(found,
        ambiguous)``: ``ambiguous`` is True when the bob lies on the track
        too (the rod along it), so the swapped pair fits as well and the
        identities wait for a frame that tells them apart.
        """
        self.full_searches += 1
        cents, area = self._full_frame_blobs(image, enc)
        if len(cents) == 0:
            return known, False
        plane = apply_homography(self.cfg.homography, undistort_pixels(self.cfg, cents))
        length, tol = self.cfg.pendulum_length, self.cfg.length_tolerance * self.cfg.pendulum_length
        on_line = np.abs(plane[:, 1]) <= self.cfg.track_tolerance
        on_track = on_line & (np.abs(plane[:, 0]) < self.cfg.track_half_length + tol)
        best, best_cost, ambiguous = None, math.inf, False
        for c in np.flatnonzero(on_track):
            if known[COUPLER] is not None and np.hypot(*(cents[c] - known[COUPLER])) > 1.0:
                continue
            for b in range(len(cents)):
                if b == c or (known[BOB] is not None and np.hypot(*(cents[b] - known[BOB])) > 1.0):
                    continue
                miss = abs(np.hypot(*(plane[b] - plane[c])) - length)
                cost = miss + abs(plane[c, 1])
                if miss <= tol and cost < best_cost:
                    best, best_cost, ambiguous = (cents[c], cents[b]), cost, bool(on_track[b])
        if best is None:
            return known, False
        return list(best), ambiguous and known[COUPLER] is None

    def _acquire(self, image, enc, found, search):
        """Full-frame search for the markers ``found`` lacks (all of them if the partial search fails)."""
        if enc == YUYV:  # the whole frame is searched in colour
            if self._bgr_full is None:
                self._bgr_full = np.empty(image.shape[:2] + (3,), np.uint8)
            image, enc = cv2.cvtColor(image, cv2.COLOR_YUV2BGR_YUYV, dst=self._bgr_full), "bgr8"
        kept = list(found)
        new, ambiguous = self._full_search(image, enc, kept)
        if (new[COUPLER] is None or new[BOB] is None) and any(f is not None for f in kept):
            kept = [None, None]  # a kept marker may itself be a wrong blob: search for both
            new, ambiguous = self._full_search(image, enc, kept)
        if ambiguous:
            self._provisional = True
        search = [search[k] if kept[k] is not None else ("full" if new[k] is not None else "lost")
                  for k in (COUPLER, BOB)]
        return new, search

    def _frame_period(self, stamp):
        """Time since the previous frame [s]: from the stamps, else the configured frame rate."""
        prev, self._prev_stamp = self._prev_stamp, stamp
        if stamp is not None and prev is not None and stamp > prev:
            return stamp - prev
        return 1.0 / self.cfg.fps

    def _at_capture_time(self, found, search, period):
        """Centroids moved back to the capture time of the middle row (rolling-shutter compensation).

        A marker on row ``v`` was exposed ``(v - v_mid) * readout / H`` later; it is
        moved back along its pixel velocity.  Markers just (re)acquired have no
        velocity yet and are used as seen.
        """
        pts = np.array(found, dtype=float)
        if self.cfg.readout_time <= 0:
            return pts
        h = self.cfg.height
        for k, marker in enumerate(self._markers):
            if search[k] != "full":
                delay = (pts[k, 1] - 0.5 * (h - 1)) * self.cfg.readout_time / h
                pts[k] -= marker.vel / period * delay
        return pts

    # -- per frame ----------------------------------------------------------------------------
    def _to_plane(self, found, search, period):
        return apply_homography(self.cfg.homography,
                                undistort_pixels(self.cfg, self._at_capture_time(found, search, period)))

    def _check(self, plane):
        """Why this coupler/bob pair cannot be an estimate ("" if it can)."""
        off = abs(plane[COUPLER, 1])
        if off > self.cfg.track_tolerance:
            return f"coupler {off * 1e3:.1f} mm off the track line"
        dist = math.hypot(*(plane[BOB] - plane[COUPLER]))
        if abs(dist - self.cfg.pendulum_length) > self.cfg.length_tolerance * self.cfg.pendulum_length:
            return f"marker distance {dist:.3f} m does not match pendulum length {self.cfg.pendulum_length:.3f} m"
        return ""

    def _commit(self, found, search):
        for k, marker in enumerate(self._markers):
            if found[k] is None:
                marker.lose()
            else:
                marker.found(np.asarray(found[k], float), consecutive=search[k] != "full")

    def process(self, frame, encoding="bgr8", stamp=None):
        """Track one frame; returns a :class:`TrackResult` (never raises on bad frames).

        ``stamp`` [s], the capture time, lets the angle unwrapping notice
        frames that never reached the tracker.  Every pair is checked: a
        coupler off the track line or a wrong marker distance from tracked
        windows means a swap or a wrong blob; the frame is then searched
        again from scratch (counted in :attr:`reacquisitions`, named in
        ``TrackResult.reacquired``), and an estimate is only returned for a
        pair that passes.
        """
        self._frame += 1
        period = self._frame_period(stamp)
        try:
            image = check_frame(frame, encoding, self.cfg.width, self.cfg.height)
        except BadFrameError as exc:
            return TrackResult(False, reason=f"bad frame: {exc}")
        enc = encoding
        if enc == YUYV and self.cfg.roi_size % 2:
            return TrackResult(False, reason=f"bad frame: {YUYV} needs an even tracking.roi_size")
        found, search = [None, None], ["lost", "lost"]
        for k, marker in enumerate(self._markers):
            found[k], search[k] = self._track_marker(image, enc, marker)
        if found[COUPLER] is None or found[BOB] is None:
            found, search = self._acquire(image, enc, found, search)
        problem, reacquired, plane = "", "", None
        if found[COUPLER] is not None and found[BOB] is not None:
            plane = self._to_plane(found, search, period)
            problem = self._check(plane)
            if problem and self._provisional and abs(plane[BOB, 1]) <= self.cfg.track_tolerance:
                # Acquired with the rod along the track: the marker that stayed on it is the coupler.
                found, search, plane = found[::-1], search[::-1], plane[::-1]
                self._markers = self._markers[::-1]
                problem = self._check(plane)
            if problem and tuple(search) != ("full", "full"):
                reacquired = problem  # a tracked window took a wrong blob, or the identities are swapped
                self.reacquisitions += 1
                self.reset()
                found, search = self._acquire(image, enc, [None, None], ["lost", "lost"])
                if found[COUPLER] is not None and found[BOB] is not None:
                    plane = self._to_plane(found, search, period)
                    problem = self._check(plane)
        if problem:
            self.reset()
            return TrackResult(False, reason=problem, search=tuple(search), reacquired=reacquired)
        self._commit(found, search)
        if found[COUPLER] is None or found[BOB] is None:
            missing = [n for n, f in zip(("coupler", "bob"), found) if f is None]
            return TrackResult(False, reason=f"marker lost: {' and '.join(missing)}", search=tuple(search),
                               reacquired=reacquired)
        if self._provisional:
            if abs(plane[BOB, 1]) <= self.cfg.track_tolerance:
                return TrackResult(False, reason="ambiguous: both markers on the track line, coupler not yet "
                                                 "identified", search=tuple(search), reacquired=reacquired)
            self._provisional = False
        d = plane[BOB] - plane[COUPLER]
        theta = math.atan2(d[0], -d[1])
        gap_frames = self._frame - self._last_ok_frame
        gap_s = None if stamp is None or self._last_ok_stamp is None else stamp - self._last_ok_stamp
        if self._theta is not None and gap_frames <= UNWRAP_MAX_FRAMES and (gap_s is None or gap_s <= self.unwrap_gap):
            theta = self._theta + math.remainder(theta - self._theta, 2.0 * math.pi)
        else:
            # After a long gap the turn count is unknowable: principal value in [-pi/2, 3pi/2),
            # whose cut (rod horizontal to the left) is away from both hanging (0) and upright (pi).
            theta = (theta + 0.5 * math.pi) % (2.0 * math.pi) - 0.5 * math.pi
        self._theta, self._last_ok_frame, self._last_ok_stamp = theta, self._frame, stamp
        return TrackResult(True, float(plane[COUPLER, 0]), theta, np.array(found[COUPLER], float),
                           np.array(found[BOB], float), search=tuple(search), reacquired=reacquired)
