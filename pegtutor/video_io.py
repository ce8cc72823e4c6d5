"""Cameras and video files: the recording side of the demonstration pipeline.

The first two steps of the pipeline in :mod:`pegtutor.video` (source section 3-2-1), before
anything is tracked:

1. **Cameras.**  A :class:`~pegtutor.render.Camera` is a homography between the scene's plane
   (metres) and the image (pixels).  :func:`tilted_camera` builds a perspective view, as a phone
   on a stand would see the table.
2. **Video files.**  :func:`write_video` writes RGB frames ``(T, height, width, 3)`` ``uint8``
   with OpenCV and reads the file back to make sure every frame arrived; :func:`video_info`,
   :func:`iter_frames` (lazily, one frame at a time) and :func:`read_frames` (into one array)
   read a file, and a file shorter than its container declares gives a
   :class:`TruncatedVideoWarning`.

Everything here is re-exported by :mod:`pegtutor.video`.

Taught in ``03_demo_videos_and_tracking.ipynb``.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path

import cv2
import numpy as np

from pegtutor import validation as check
from pegtutor.render import Camera
from pegtutor.scene import Scene
from pegtutor.storage import atomic_path

__all__ = [
    "TruncatedVideoWarning",
    "iter_frames",
    "read_frames",
    "tilted_camera",
    "video_info",
    "write_video",
]

# -- 1. cameras ------------------------------------------------------------------------------


def tilted_camera(
    scene: Scene,
    yaw_deg: float = 18.0,
    pitch_deg: float = 10.0,
    roll_deg: float = 2.0,
    size: tuple[int, int] = (320, 240),
    margin: float = 0.06,
) -> Camera:
    """A perspective camera looking at the scene's plane from an angle, like a phone on a stand.

    The camera sits in front of the plane, turned by ``yaw_deg`` about the vertical axis,
    ``pitch_deg`` about the horizontal one and ``roll_deg`` about its own axis.  Its picture of
    the plane is the homography ``H = K_cam [r1 r2 t]`` (``K_cam`` the intrinsics, then the
    first two columns of the rotation and the translation of a pinhole camera); the result is scaled and shifted so that the
    workspace plus ``margin`` metres fills the image of ``size = (width, height)`` pixels.

    Returns a :class:`~pegtutor.render.Camera`; its ``pixel_to_world`` undoes the perspective.
    """
    w, h = (int(v) for v in size)
    if w <= 0 or h <= 0:
        raise ValueError(f"size must be positive (width, height), got {size}")
    for name, angle in (("yaw_deg", yaw_deg), ("pitch_deg", pitch_deg), ("roll_deg", roll_deg)):
        if not abs(angle) < 60:
            raise ValueError(f"{name} must lie in (-60, 60) degrees, got {angle}")
    a, b, c = np.radians([yaw_deg, pitch_deg, roll_deg])
    ry = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    rx = np.array([[1, 0, 0], [0, np.cos(b), -np.sin(b)], [0, np.sin(b), np.cos(b)]])
    rz = np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])
    R = rz @ rx @ ry
    # World plane point (x, y, 0) relative to the scene's centre, camera 2 m in front of it;
    # camera axes: u right, v down, z forward (into the plane).
    centre = np.array([scene.width / 2, scene.height / 2])
    flip = np.diag([1.0, -1.0, 1.0])  # world y up -> camera v down
    t = np.array([0.0, 0.0, 2.0])
    P = R @ flip
    H0 = np.column_stack([P[:, 0], P[:, 1], t - P[:, :2] @ centre])
    corners = np.array(
        [
            [-margin, -margin],
            [scene.width + margin, -margin],
            [scene.width + margin, scene.height + margin],
            [-margin, scene.height + margin],
        ]
    )
    hom = corners @ H0[:, :2].T + H0[:, 2]
    pix = hom[:, :2] / hom[:, 2:3]
    lo, hi = pix.min(axis=0), pix.max(axis=0)
    s = min((w - 2) / (hi[0] - lo[0]), (h - 2) / (hi[1] - lo[1]))
    offset = np.array([w, h]) / 2 - s * (lo + hi) / 2
    A = np.array([[s, 0, offset[0]], [0, s, offset[1]], [0, 0, 1.0]])
    return Camera(A @ H0, (w, h))


# -- 2. video files --------------------------------------------------------------------------

_CODECS = {".mp4": "mp4v", ".webm": "VP90", ".avi": "MJPG", ".mkv": "FFV1"}


def _as_frames(frames: np.ndarray | Sequence[np.ndarray]) -> np.ndarray:
    arr = np.asarray(frames)
    if arr.ndim != 4 or arr.shape[-1] != 3:
        raise ValueError(
            f"frames must have shape (T, height, width, 3) of RGB values, got {arr.shape}"
        )
    if arr.dtype != np.uint8:
        raise TypeError(f"frames must be uint8 (0..255), got {arr.dtype}")
    if len(arr) == 0:
        raise ValueError("there are no frames to write")
    return arr


def write_video(
    path: str | Path, frames: np.ndarray | Sequence[np.ndarray], fps: float = 12.0
) -> Path:
    """Write RGB frames ``(T, height, width, 3)`` uint8 to a video file; return the path.

    The codec follows the extension: ``.mp4`` -> ``mp4v``, ``.webm`` -> ``VP90`` (plays in
    browsers), ``.avi`` -> ``MJPG``, ``.mkv`` -> ``FFV1`` (lossless).  OpenCV silently drops
    frames of the wrong size, so the file is read back and a ``RuntimeError`` is raised unless
    every frame is there.  Width and height must be even (the codecs store colour at half
    resolution).
    """
    path = Path(path)
    arr = _as_frames(frames)
    codec = _CODECS.get(path.suffix.lower())
    if codec is None:
        raise ValueError(f"unknown video extension {path.suffix!r}; use one of {sorted(_CODECS)}")
    t, h, w, _ = arr.shape
    if h % 2 or w % 2:
        raise ValueError(f"width and height must be even for {codec}, got {w} x {h}")
    fps = check.positive("fps", fps)
    with atomic_path(path) as tmp:  # the file appears complete, or not at all
        writer = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*codec), fps, (w, h))
        if not writer.isOpened():
            raise RuntimeError(f"OpenCV cannot write {codec} video to {path}")
        try:
            for frame in arr:
                writer.write(np.ascontiguousarray(frame[..., ::-1]))  # OpenCV wants BGR
        finally:
            writer.release()
        n = sum(1 for _ in iter_frames(tmp))
        if n != t:
            raise RuntimeError(f"wrote {t} frames to {path} but {n} came back")
    return path


def _open(path: str | Path) -> cv2.VideoCapture:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no video file at {str(path)!r}")
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        cap.release()
        raise ValueError(f"{str(path)!r} is not a video OpenCV can read")
    return cap


def video_info(path: str | Path) -> dict:
    """Frame count, frame rate and size of a video: ``{"frames", "fps", "width", "height"}``.

    Raises ``FileNotFoundError`` for a missing file and ``ValueError`` for one that is not a
    readable video.  The frame count is the container's claim (exact for the course's files).
    """
    cap = _open(path)
    try:
        ok, frame = cap.read()
        if not ok:
            raise ValueError(f"{str(path)!r} has no readable frames")
        return {
            "frames": int(cap.get(cv2.CAP_PROP_FRAME_COUNT)),
            "fps": float(cap.get(cv2.CAP_PROP_FPS)) or float("nan"),
            "width": int(frame.shape[1]),
            "height": int(frame.shape[0]),
        }
    finally:
        cap.release()


class TruncatedVideoWarning(UserWarning):
    """A video delivered fewer frames than its container declares (a cut or damaged file)."""


def iter_frames(path: str | Path, strict: bool = False) -> Iterator[np.ndarray]:
    """Yield the frames of a video one by one as RGB ``uint8`` arrays (height, width, 3).

    Reads lazily, so a long phone video never has to fit in memory.  Raises like
    :func:`video_info` for missing or unreadable files.  If the file ends before the frame
    count its container declares (a truncated or damaged file), a
    :class:`TruncatedVideoWarning` says how many frames came; with ``strict=True`` it is a
    ``ValueError`` instead.
    """
    cap = _open(path)
    try:
        declared = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
        n = 0
        while True:
            ok, frame = cap.read()
            if not ok:
                if n == 0:
                    raise ValueError(f"{str(path)!r} has no readable frames")
                if 0 < n < declared:
                    msg = (
                        f"{str(path)!r} delivered {n} of the {declared} frames its container "
                        "declares: the file is truncated or damaged"
                    )
                    if strict:
                        raise ValueError(msg)
                    warnings.warn(msg, TruncatedVideoWarning, stacklevel=2)
                return
            n += 1
            yield frame[..., ::-1].copy()
    finally:
        cap.release()


def read_frames(
    path: str | Path, step: int = 1, max_frames: int | None = None, strict: bool = False
) -> np.ndarray:
    """All frames of a video (every ``step``-th, at most ``max_frames``), shape (T, H, W, 3).

    ``strict`` as in :func:`iter_frames` (a truncated file warns, or raises if True).
    """
    step = check.integer("step", step, minimum=1)
    if max_frames is not None:
        max_frames = check.integer("max_frames", max_frames, minimum=1)
    out = []
    for i, frame in enumerate(iter_frames(path, strict=strict)):
        if i % step == 0:
            out.append(frame)
            if max_frames is not None and len(out) >= max_frames:
                break
    return np.stack(out)
