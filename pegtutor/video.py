"""From a demonstration video to a guided path: read frames, track the block, map it to cells.

The source (section 3-2-1) turns recorded demonstrations into *guided paths* for
Q-learning.  This module is that pipeline, one step after the other:

1. **Cameras.**  A :class:`~pegtutor.render.Camera` is a homography between the scene's plane
   (metres) and the image (pixels).  :func:`tilted_camera` builds a perspective view, as a phone
   on a stand would see the table; a learner's own camera is calibrated from four or more
   clicked points with :meth:`Camera.from_point_pairs <pegtutor.render.Camera.from_point_pairs>`.
2. **Video files.**  :func:`write_video` writes RGB frames with OpenCV (``.mp4`` with the
   ``mp4v`` codec, ``.webm`` with ``VP90``, ``.avi`` with ``MJPG``) and reads the file back to
   make sure every frame arrived; :func:`read_frames` reads a file into an array.
3. **Tracking.**  :class:`ColorModel` learns the object's colours from a box drawn around it
   in the first frame (a hue-saturation histogram of the box against the rest of the frame)
   and turns any frame into a *back-projection*: the probability that each pixel shows the
   object.  :class:`Tracker` thresholds it near the predicted position, keeps the connected
   blob that looks like the object, and returns its centre from image moments.
   :func:`track_object` runs it over a video file.
4. **Cleaning the track.**  :func:`lost_runs`, :func:`fill_gaps`, :func:`smooth_track`.
5. **Pixels -> world -> cells.**  ``camera.pixel_to_world`` then :func:`path_to_cells`, which
   returns a 4-connected, loop-free path of free grid cells from the start cell to the goal
   cell: the input of the guided Q-learning of ``04_guided_q_learning.ipynb``.

Steps 1 and 2 are in :mod:`pegtutor.video_io`, the figures in :mod:`pegtutor.video_plots`; this
module re-exports both, so every name of the pipeline is importable from here.

Pixel coordinates follow OpenCV (integer ``(u, v)`` -- ``(xi, eta)`` in the notebooks, whose
``u`` is the arm's command -- is the centre of column ``u``, row
``v``); frames are RGB ``uint8`` arrays of shape (height, width, 3).

Taught in ``03_demo_videos_and_tracking.ipynb``.
"""

from __future__ import annotations

import warnings
from collections import deque
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from scipy import ndimage

from pegtutor import validation as check
from pegtutor.render import Camera
from pegtutor.scene import Scene
from pegtutor.video_io import (
    TruncatedVideoWarning,
    iter_frames,
    read_frames,
    tilted_camera,
    video_info,
    write_video,
)
from pegtutor.video_plots import (
    figure_3_1_indices,
    plot_backprojection,
    plot_cell_path,
    plot_color_model,
    plot_four_frames,
    plot_frame_grid,
    plot_track,
    plot_track_vs_time,
)

__all__ = [
    "ColorModel",
    "Detection",
    "Tracker",
    "TruncatedVideoWarning",
    "figure_3_1_indices",
    "fill_gaps",
    "iter_frames",
    "lost_runs",
    "path_to_cells",
    "plot_backprojection",
    "plot_cell_path",
    "plot_color_model",
    "plot_four_frames",
    "plot_frame_grid",
    "plot_track",
    "plot_track_vs_time",
    "read_frames",
    "smooth_track",
    "tilted_camera",
    "track_baseline",
    "track_frames",
    "track_object",
    "video_info",
    "video_to_cells",
    "write_video",
]

# Steps 1 (cameras) and 2 (video files) live in pegtutor.video_io; the plots in
# pegtutor.video_plots.  Both are re-exported here, so `from pegtutor.video import ...` keeps
# working for every name.


# -- 3. tracking -----------------------------------------------------------------------------


def _check_box(box: Sequence[float], shape: tuple[int, ...]) -> tuple[int, int, int, int]:
    try:
        x, y, w, h = (float(v) for v in box)
    except (TypeError, ValueError):
        raise ValueError(f"init_box must be four numbers (x, y, w, h), got {box!r}") from None
    height, width = shape[:2]
    if not (w >= 2 and h >= 2):
        raise ValueError(f"init_box must be at least 2 x 2 pixels, got w={w}, h={h}")
    if x < 0 or y < 0 or x + w > width or y + h > height:
        raise ValueError(
            f"init_box (x={x}, y={y}, w={w}, h={h}) is not inside the {width} x {height} frame"
        )
    return round(x), round(y), round(w), round(h)


class ColorModel:
    """What the object looks like: a hue-saturation histogram learned from a box.

    The box around the object in the first frame holds the object and, near its rim, some
    background (or the hand holding the object).  The model compares two histograms of (hue,
    saturation): in the core of the box (its central ``core`` fraction), ``p_in``, and in the
    rest of the frame, ``p_out`` (each normalised by its number of pixels).  Colours that are
    common in the box and rare elsewhere belong to the object:

    ``P(object | colour) = p_in / (p_in + p_out)``,

    a ratio histogram (Swain and Ballard's colour indexing); ``p_out`` gets a small uniform
    floor so that colours never seen anywhere do not count as the object.  Hue and saturation hardly change
    when the light gets brighter or dimmer, so the model survives lighting changes; pixels
    too grey (saturation < ``s_min``) or too dark (value < ``v_min``) have no reliable hue and
    get probability 0.  A distractor of another colour falls in bins the box never saw.

    Parameters
    ----------
    frame
        RGB ``uint8`` frame (H, W, 3).
    box
        ``(x, y, w, h)`` in pixels, inside the frame.
    bins
        Number of hue and saturation bins.
    s_min, v_min
        Pixels below these saturation/value levels (0..255) are ignored.
    blur
        Standard deviations (hue bins, saturation bins) of the smoothing applied to both
        histograms, so nearby colours (noise, a colour cast, the paler edge of a blurred
        object) are recognised too.
    core
        Fraction of the box's width and height, around its centre, taken as the object.
    """

    def __init__(
        self,
        frame: np.ndarray,
        box: Sequence[float],
        bins: tuple[int, int] = (30, 16),
        s_min: int = 50,
        v_min: int = 30,
        blur: tuple[float, float] = (1.0, 2.5),
        core: float = 0.6,
    ):
        frame = _check_frame(frame)
        if not 0 < core <= 1:
            raise ValueError(f"core must lie in (0, 1], got {core}")
        x, y, w, h = _check_box(box, frame.shape)
        self.bins = (int(bins[0]), int(bins[1]))
        self.s_min, self.v_min = int(s_min), int(v_min)
        hb, sb, valid = self._bin(frame)
        # the centre of the box is the object; the box's rim may hold background or the hand
        # that carries it, so only the inner ``core`` fraction of the box counts as object
        dx, dy = round(w * (1 - core) / 2), round(h * (1 - core) / 2)
        inside = np.zeros(valid.shape, dtype=bool)
        inside[y + dy : y + h - dy, x + dx : x + w - dx] = True
        n_h, n_s = self.bins
        flat = hb * n_s + sb
        h_in = np.bincount(flat[inside & valid], minlength=n_h * n_s).reshape(n_h, n_s)
        h_out = np.bincount(flat[~inside & valid], minlength=n_h * n_s).reshape(n_h, n_s)
        # hue is circular (red sits at both ends), saturation is not
        smooth = {"sigma": blur, "mode": ("wrap", "nearest")}
        p_in = ndimage.gaussian_filter(h_in / max(h_in.sum(), 1), **smooth)
        p_out = ndimage.gaussian_filter(h_out / max(h_out.sum(), 1), **smooth)
        # a small uniform floor: any colour may turn up in the background one day
        p_bg = 0.9 * p_out + 0.1 / p_out.size
        ratio = p_in / (p_in + p_bg)
        #: P(object | hue bin, saturation bin), shape (hue bins, saturation bins)
        self.table = ratio.astype(np.float32)
        self.box = (x, y, w, h)

    def _bin(self, frame: np.ndarray):
        hsv = cv2.cvtColor(frame, cv2.COLOR_RGB2HSV)  # H in 0..179, S and V in 0..255
        n_h, n_s = self.bins
        hb = hsv[..., 0].astype(np.int32) * n_h // 180
        s = hsv[..., 1].astype(np.int32)
        sb = np.clip((s - self.s_min) * n_s // (256 - self.s_min), 0, n_s - 1)
        valid = (s >= self.s_min) & (hsv[..., 2] >= self.v_min)
        return hb, sb, valid

    def backproject(self, frame: np.ndarray) -> np.ndarray:
        """Probability that each pixel shows the object, float32 (H, W) in [0, 1]."""
        hb, sb, valid = self._bin(_check_frame(frame))
        return np.where(valid, self.table[hb, sb], np.float32(0.0))


def _check_frame(frame: np.ndarray) -> np.ndarray:
    frame = np.asarray(frame)
    if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
        raise ValueError(
            f"a frame must be an RGB uint8 array (H, W, 3), got {frame.shape} {frame.dtype}"
        )
    return frame


@dataclass(frozen=True)
class Detection:
    """What the tracker saw in one frame.

    ``centre`` is ``(u, v)`` in pixels (NaN if lost); ``area`` the blob's size in pixels;
    ``status`` is ``"ok"``, ``"partial"`` (a blob too small: the object is partly hidden) or
    ``"lost"`` (nothing of the object's colour near where it should be); ``window`` the search
    window ``(x0, y0, x1, y1)`` that was used.
    """

    centre: np.ndarray
    area: float
    status: str
    window: tuple[int, int, int, int]


class Tracker:
    """A colour-blob tracker: back-projection, threshold, largest blob, centre of mass.

    Every frame:

    1. predict where the object is (last position plus last velocity);
    2. back-project the colour model inside a search window around the prediction (its
       half-size is ``search`` times the box size; it grows while the object is lost, so the
       tracker finds it again after an occlusion) and keep the connected regions of pixels
       with ``P(object | colour) >= threshold / 2`` that hold at least one pixel above
       ``threshold`` (a hysteresis: the paler, blurred rim of a moving object stays in);
    3. take the largest such blob; if it is smaller than ``min_area`` times the
       object's usual size (the median of recent frames), the object is hidden: report NaN
       rather than a biased centre;
    4. the centre is the probability-weighted centroid of the blob from image moments,
       ``(m10 / m00, m01 / m00)``, which is accurate to a fraction of a pixel.

    Parameters
    ----------
    threshold
        Back-projection level (0..1) above which a pixel counts as the object.
    min_area
        Smallest blob, as a fraction of the usual size, accepted as the whole object.
    search
        Half-size of the search window in box sizes.
    model_kwargs
        Passed to :class:`ColorModel` (``bins``, ``s_min``, ``v_min``, ``blur``).
    """

    def __init__(
        self,
        threshold: float = 0.5,
        min_area: float = 0.8,
        search: float = 2.0,
        **model_kwargs,
    ):
        if not 0 < threshold < 1:
            raise ValueError(f"threshold must lie in (0, 1), got {threshold}")
        if not 0 < min_area <= 1:
            raise ValueError(f"min_area must lie in (0, 1], got {min_area}")
        if not search > 0:
            raise ValueError(f"search must be positive, got {search}")
        self.threshold, self.min_area, self.search = float(threshold), float(min_area), search
        self.model_kwargs = model_kwargs
        self.model: ColorModel | None = None

    def start(self, frame: np.ndarray, box: Sequence[float]) -> Detection:
        """Learn the object's colours from ``box`` in ``frame`` and find it there."""
        frame = _check_frame(frame)
        self.model = ColorModel(frame, box, **self.model_kwargs)
        x, y, w, h = self.model.box
        self.size = float(max(w, h))
        self.areas: deque[float] = deque(maxlen=15)
        self.last = np.array([x + (w - 1) / 2, y + (h - 1) / 2])
        self.velocity = np.zeros(2)
        self.n_lost = 0
        det = self._detect(frame, (x, y, x + w, y + h), min_area=None)
        if det.status != "ok":
            raise ValueError(
                f"no object of a distinctive colour inside init_box {tuple(box)}: draw the box "
                "tightly around the object"
            )
        return det

    def update(self, frame: np.ndarray) -> Detection:
        """Find the object in the next frame."""
        if self.model is None:
            raise RuntimeError("call start(frame, box) before update(frame)")
        frame = _check_frame(frame)
        guess = self.last + self.velocity
        half = self.search * self.size * (1.5 ** min(self.n_lost, 8))
        H, W = frame.shape[:2]
        window = (
            max(int(guess[0] - half), 0),
            max(int(guess[1] - half), 0),
            min(int(guess[0] + half) + 1, W),
            min(int(guess[1] + half) + 1, H),
        )
        return self._detect(frame, window, min_area=self.min_area)

    def _detect(self, frame: np.ndarray, window, min_area: float | None) -> Detection:
        x0, y0, x1, y1 = window
        nan = np.full(2, np.nan)
        if x1 <= x0 or y1 <= y0:  # the prediction left the frame
            return self._lost(nan, 0.0, "lost", window)
        prob = self.model.backproject(frame[y0:y1, x0:x1])
        # hysteresis: blobs of pixels above threshold / 2 that hold a pixel above threshold
        mask = (prob >= self.threshold / 2).astype(np.uint8)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        if n <= 1:
            return self._lost(nan, 0.0, "lost", window)
        strong = np.zeros(n, dtype=bool)
        strong[labels[prob >= self.threshold]] = True
        strong[0] = False
        if not strong.any():
            return self._lost(nan, 0.0, "lost", window)
        areas = np.where(strong, stats[:, cv2.CC_STAT_AREA], 0)
        best = int(np.argmax(areas))
        area = float(areas[best])
        usual = float(np.median(self.areas)) if self.areas else area
        if min_area is not None and area < min_area * usual:
            status = "partial" if area >= 0.1 * usual else "lost"
            return self._lost(nan, area, status, window)
        weights = np.where(labels == best, prob, np.float32(0.0))
        m = cv2.moments(weights)
        centre = np.array([x0 + m["m10"] / m["m00"], y0 + m["m01"] / m["m00"]])
        if self.n_lost == 0 and self.areas:
            self.velocity = 0.5 * self.velocity + 0.5 * (centre - self.last)
        else:
            self.velocity = np.zeros(2)
        self.last, self.n_lost = centre, 0
        self.areas.append(area)
        return Detection(centre, area, "ok", window)

    def _lost(self, nan, area, status, window) -> Detection:
        self.n_lost += 1
        return Detection(nan, area, status, window)


def lost_runs(track: np.ndarray) -> list[tuple[int, int]]:
    """Runs of frames where the track is NaN, as ``(first, last)`` frame indices (inclusive)."""
    lost = ~np.all(np.isfinite(np.asarray(track, dtype=float)), axis=1)
    runs, start = [], None
    for i, bad in enumerate(lost):
        if bad and start is None:
            start = i
        elif not bad and start is not None:
            runs.append((start, i - 1))
            start = None
    if start is not None:
        runs.append((start, len(lost) - 1))
    return runs


def _frames_with_progress(frames, total: int | None, progress: bool | None):
    if progress is None:
        progress = total is not None and total > 600
    if not progress:
        return frames
    from tqdm.auto import tqdm

    return tqdm(frames, total=total, desc="tracking", unit="frame")


def track_frames(
    frames: np.ndarray | Iterator[np.ndarray],
    init_box: Sequence[float],
    *,
    tracker: Tracker | None = None,
    total: int | None = None,
    progress: bool | None = None,
    warn_after: int = 12,
    detections: list | None = None,
) -> np.ndarray:
    """Track the object through frames (an array (T, H, W, 3) or an iterator of frames).

    Returns pixel centres (T, 2), NaN where the object is lost.  Lost stretches longer than
    ``warn_after`` frames raise a ``UserWarning`` naming their frame ranges.  If a list is
    given as ``detections``, every :class:`Detection` is appended to it.  See
    :func:`track_object` for the rest.
    """
    tracker = tracker or Tracker()
    if total is None and hasattr(frames, "__len__"):
        total = len(frames)
    out = []
    for i, frame in enumerate(_frames_with_progress(frames, total, progress)):
        det = tracker.start(frame, init_box) if i == 0 else tracker.update(frame)
        out.append(det.centre)
        if detections is not None:
            detections.append(det)
    if not out:
        raise ValueError("there are no frames to track")
    track = np.array(out, dtype=float)
    long = [(a, b) for a, b in lost_runs(track) if b - a + 1 > warn_after]
    if long:
        ranges = ", ".join(f"{a}-{b}" for a, b in long)
        warnings.warn(
            f"the object was lost for more than {warn_after} frames in frames {ranges}",
            UserWarning,
            stacklevel=2,
        )
    return track


def track_object(
    video_path: str | Path,
    init_box: Sequence[float],
    *,
    threshold: float = 0.5,
    min_area: float = 0.8,
    search: float = 2.0,
    progress: bool | None = None,
    warn_after: int = 12,
    strict: bool = False,
) -> np.ndarray:
    """Track one object through a video; its pixel centre in every frame, shape (T, 2).

    The object's appearance is learned from ``init_box = (x, y, w, h)`` (pixels, top-left
    corner and size) in the first frame; draw it snugly around the object.  Frames where
    the object is hidden or not found are NaN.  See :class:`Tracker` for how it works and
    what ``threshold``, ``min_area`` and ``search`` do.

    Raises ``FileNotFoundError`` (missing file), ``ValueError`` (not a readable video, or a
    box outside the first frame or with no distinctive colour in it).  Warns (``UserWarning``)
    with the frame ranges if the object is lost for more than ``warn_after`` frames in a row.
    A progress bar is shown for long videos (over 600 frames) unless ``progress=False``.
    A file that ends before the frame count its container declares warns
    (:class:`TruncatedVideoWarning`), or raises ``ValueError`` with ``strict=True``.
    """
    info = video_info(video_path)
    first = next(iter_frames(video_path))
    _check_box(init_box, first.shape)
    tracker = Tracker(threshold=threshold, min_area=min_area, search=search)
    return track_frames(
        iter_frames(video_path, strict=strict),
        init_box,
        tracker=tracker,
        total=info["frames"] or None,
        progress=progress,
        warn_after=warn_after,
    )


# -- other trackers, measured against ours in the notebook and tests/benchmarks/bench_video.py


def track_baseline(
    frames: np.ndarray, init_box: Sequence[float], method: str = "mil"
) -> np.ndarray:
    """Simpler or off-the-shelf trackers, for comparison with :class:`Tracker`; (T, 2) pixels.

    ``method``:

    - ``"mil"``: OpenCV's ``TrackerMIL`` (multiple-instance learning on grey-level
      features), the one learned tracker in the main OpenCV wheel; the centre of its box;
    - ``"camshift"``: OpenCV's ``CamShift`` on our colour model's back-projection (mean shift
      with an adaptive window); the centre of its rotated rectangle;
    - ``"inrange"``: a fixed HSV range around the median colour of the box's core
      (``cv2.inRange``), the largest contour near the last position, its moments.
    """
    frames = np.asarray(frames)
    box = _check_box(init_box, frames[0].shape)
    x, y, w, h = box
    out = np.full((len(frames), 2), np.nan)
    if method == "mil":
        tracker = cv2.TrackerMIL.create()
        tracker.init(np.ascontiguousarray(frames[0][..., ::-1]), box)
        out[0] = (x + (w - 1) / 2, y + (h - 1) / 2)
        for i in range(1, len(frames)):
            ok, (bx, by, bw, bh) = tracker.update(np.ascontiguousarray(frames[i][..., ::-1]))
            if ok:
                out[i] = (bx + (bw - 1) / 2, by + (bh - 1) / 2)
    elif method == "camshift":
        model = ColorModel(frames[0], box)
        window = box
        crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 10, 0.5)
        for i, frame in enumerate(frames):
            prob = np.round(model.backproject(frame) * 255).astype(np.uint8)
            ((cx, cy), _, _), window = cv2.CamShift(prob, window, crit)
            if window[2] <= 0 or window[3] <= 0:
                window = box
                continue
            out[i] = (cx, cy)
    elif method == "inrange":
        hsv0 = cv2.cvtColor(frames[0], cv2.COLOR_RGB2HSV)
        core = hsv0[y + h // 4 : y + h - h // 4, x + w // 4 : x + w - w // 4].reshape(-1, 3)
        med = np.median(core, axis=0)
        tol = np.array([10, 60, 90])
        lo = np.clip(med - tol, 0, 255).astype(np.uint8)
        hi = np.clip(med + tol, 0, 255).astype(np.uint8)
        last = np.array([x + (w - 1) / 2, y + (h - 1) / 2])
        for i, frame in enumerate(frames):
            mask = cv2.inRange(cv2.cvtColor(frame, cv2.COLOR_RGB2HSV), lo, hi)
            contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
            best, best_d = None, np.inf
            for c in contours:
                m = cv2.moments(c)
                if m["m00"] < 0.2 * w * h:
                    continue
                centre = np.array([m["m10"] / m["m00"], m["m01"] / m["m00"]])
                d = np.linalg.norm(centre - last)
                if d < best_d and d < 3 * max(w, h):
                    best, best_d = centre, d
            if best is not None:
                out[i] = last = best
    else:
        raise ValueError(f"method must be 'mil', 'camshift' or 'inrange', got {method!r}")
    return out


# -- 4. cleaning the track -------------------------------------------------------------------


def _as_track(track: np.ndarray) -> np.ndarray:
    t = np.array(track, dtype=float)
    if t.ndim != 2 or t.shape[1] != 2:
        raise ValueError(f"a track must have shape (T, 2), got {t.shape}")
    return t


def fill_gaps(track: np.ndarray, max_gap: int | None = None) -> np.ndarray:
    """Fill lost frames inside the track by straight lines between the frames around them.

    Only gaps of at most ``max_gap`` frames are filled (all if None); frames lost before the
    first or after the last detection stay NaN (there is nothing to interpolate from).
    Input and output (T, 2).
    """
    if max_gap is not None:
        max_gap = check.integer("max_gap", max_gap, minimum=0)
    t = _as_track(track)
    for a, b in lost_runs(t):
        if a == 0 or b == len(t) - 1 or (max_gap is not None and b - a + 1 > max_gap):
            continue
        w = np.arange(1, b - a + 2)[:, None] / (b - a + 2)  # k / (gap + 1), k = 1..gap
        t[a : b + 1] = (1 - w) * t[a - 1] + w * t[b + 1]
    return t


def smooth_track(track: np.ndarray, sigma: float = 1.0) -> np.ndarray:
    """Gaussian smoothing along time (``sigma`` in frames), run by run between NaN gaps.

    Smoothing removes the last bits of jitter (sensor noise, the hand's tremor) before the
    path is cut into cells; ``sigma=0`` returns a copy.  Input and output (T, 2).
    """
    t = _as_track(track)
    sigma = check.nonnegative("sigma", sigma)
    if sigma == 0:
        return t
    out = t.copy()
    good = np.all(np.isfinite(t), axis=1)
    labels, n = ndimage.label(good)
    for k in range(1, n + 1):
        idx = np.flatnonzero(labels == k)
        out[idx] = ndimage.gaussian_filter1d(t[idx], sigma, axis=0, mode="nearest")
    return out


# -- 5. world -> cells -----------------------------------------------------------------------

_STEPS = ((1, 0), (-1, 0), (0, 1), (0, -1))


def _bfs(free: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> list[tuple[int, int]]:
    """Shortest 4-connected path of free cells from a to b (both included); cells are (ix, iy)."""
    n_y, n_x = free.shape
    prev = {a: None}
    queue = deque([a])
    while queue:
        c = queue.popleft()
        if c == b:
            break
        for dx, dy in _STEPS:
            nxt = (c[0] + dx, c[1] + dy)
            if 0 <= nxt[0] < n_x and 0 <= nxt[1] < n_y and free[nxt[1], nxt[0]] and nxt not in prev:
                prev[nxt] = c
                queue.append(nxt)
    if b not in prev:
        raise ValueError(f"cell {b} cannot be reached from cell {a} through free cells")
    path = [b]
    while path[-1] != a:
        path.append(prev[path[-1]])
    return path[::-1]


def path_to_cells(world_xy: np.ndarray, scene: Scene, n: int) -> np.ndarray:
    """A guided path on the N x N grid: 4-connected, loop-free, from start cell to goal cell.

    Steps: drop NaN rows of ``world_xy`` (T, 2) (metres); find each point's cell
    (:meth:`Scene.to_cell`); move points that land in a blocked cell to the nearest free
    cell; put the start cell first and the goal cell (the target's) last; join consecutive
    cells that are not neighbours by a shortest path through free cells; finally cut out
    every loop (when a cell comes back, everything since its first visit is dropped).

    Returns int array (k, 2) of ``(ix, iy)``, ``iy = 0`` the bottom row, with every step
    moving to one of the four neighbours and no cell twice.  Taught in
    ``03_demo_videos_and_tracking.ipynb``; used by ``pegtutor.guidance``.
    """
    p = np.asarray(world_xy, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"world_xy must have shape (T, 2) in metres, got {p.shape}")
    p = p[np.all(np.isfinite(p), axis=1)]
    if len(p) == 0:
        raise ValueError("world_xy has no finite points: the object was never found")
    blocked = scene.occupancy(n)
    free = ~blocked
    cells = scene.to_cell(p, n)
    # nearest free cell of every cell (identity on free cells)
    _, (near_y, near_x) = ndimage.distance_transform_edt(blocked, return_indices=True)
    cells = np.stack([near_x[cells[:, 1], cells[:, 0]], near_y[cells[:, 1], cells[:, 0]]], axis=1)
    start = tuple(int(v) for v in scene.to_cell(scene.start_xy, n))
    goal = tuple(int(v) for v in scene.to_cell(scene.target, n))
    seq = [start, *(tuple(int(v) for v in c) for c in cells), goal]
    path: list[tuple[int, int]] = [start]
    for c in seq[1:]:
        if c == path[-1]:
            continue
        if abs(c[0] - path[-1][0]) + abs(c[1] - path[-1][1]) == 1:
            path.append(c)
        else:
            path.extend(_bfs(free, path[-1], c)[1:])
    simple: list[tuple[int, int]] = []
    where: dict[tuple[int, int], int] = {}
    for c in path:
        if c in where:  # a loop: go back to the first visit
            del simple[where[c] + 1 :]
            where = {cell: i for i, cell in enumerate(simple)}
        else:
            where[c] = len(simple)
            simple.append(c)
    return np.array(simple, dtype=int).reshape(-1, 2)


def video_to_cells(
    video_path: str | Path,
    init_box: Sequence[float],
    camera: Camera,
    scene: Scene,
    n: int,
    sigma: float = 1.0,
    max_gap: int | None = None,
) -> np.ndarray:
    """The whole pipeline in one call: video file -> guided cell path (k, 2) of ``(ix, iy)``.

    :func:`track_object` from ``init_box``, :func:`fill_gaps` (gaps up to ``max_gap``
    frames), :func:`smooth_track` (``sigma`` frames), ``camera.pixel_to_world``, then
    :func:`path_to_cells` on the N x N grid of ``scene``.
    """
    track = track_object(video_path, init_box)
    world = camera.pixel_to_world(smooth_track(fill_gaps(track, max_gap), sigma))
    return path_to_cells(world, scene, n)
