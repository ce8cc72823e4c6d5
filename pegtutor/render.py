"""Pictures of the scene as RGB arrays: a camera model and a fast renderer.

A :class:`Camera` maps world points on the scene's plane (metres) to pixels with a 3 x 3
homography ``H``: ``[u, v, 1]^T ~ H [x, y, 1]^T``.  An orthographic camera is a scaling and a
flip (pixel rows grow downwards, world ``y`` grows upwards).  Pixel coordinates follow
OpenCV: integer ``(u, v)`` is the centre of pixel column ``u``, row ``v``; a camera that looks at the
table at an angle is a general homography; a learner's phone camera is calibrated from four
or more pixel/world point pairs (:meth:`Camera.from_point_pairs`).

:class:`SceneRenderer` draws the static scene once and then, per frame, the block (and
optionally the arm's links) on a copy.  The arm sandbox (``pegtutor.arm``) and the demo
videos (``pegtutor.video``, which adds texture, lighting, noise and blur) both use it, so a
sandbox recording looks like a demo video and the same tracker reads both.

Taught in ``03_demo_videos_and_tracking.ipynb`` and ``05_arm_sandbox.ipynb``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from pegtutor.scene import COLORS, Scene

__all__ = ["Camera", "SceneRenderer"]

_SHIFT = 4  # fractional bits for cv2 polygon vertices: 1/16 pixel precision
_MARGIN = 0.05  # metres shown beyond each side wall in the default camera


@dataclass(frozen=True)
class Camera:
    """A pinhole view of the scene's plane.

    Parameters
    ----------
    H
        Homography (3, 3) from world ``(x, y)`` in metres to pixel ``(u, v)``.
    size
        Image size ``(width, height)`` in pixels.
    """

    H: np.ndarray
    size: tuple[int, int]

    def __post_init__(self) -> None:
        H = np.asarray(self.H, dtype=float)
        if H.shape != (3, 3) or not np.all(np.isfinite(H)):
            raise ValueError(f"H must be a finite (3, 3) homography, got shape {H.shape}")
        if abs(np.linalg.det(H)) < 1e-12:
            raise ValueError("H is singular: it does not map the plane one-to-one")
        w, h = (int(v) for v in self.size)
        if w <= 0 or h <= 0:
            raise ValueError(f"image size must be positive, got {self.size}")
        object.__setattr__(self, "H", H / H[2, 2] if abs(H[2, 2]) > 1e-12 else H)
        object.__setattr__(self, "size", (w, h))

    @classmethod
    def orthographic(cls, scene: Scene, width_px: int = 320) -> Camera:
        """A camera looking straight at the scene: ``width_px`` pixels across the workspace
        plus a 5 cm margin on each side, square pixels, world ``y`` up."""
        span = scene.width + 2 * _MARGIN
        s = width_px / span
        height_px = round(scene.height * s)
        H = np.array([[s, 0.0, _MARGIN * s], [0.0, -s, scene.height * s], [0.0, 0.0, 1.0]])
        return cls(H, (int(width_px), int(height_px)))

    @classmethod
    def from_point_pairs(
        cls, world: np.ndarray, pixels: np.ndarray, size: tuple[int, int]
    ) -> Camera:
        """Calibrate a camera from N >= 4 world points ``(N, 2)`` and their pixels ``(N, 2)``.

        Solves for the homography by the direct linear transform (least squares when N > 4).
        Raises ``ValueError`` if fewer than four pairs are given or if they are degenerate
        (three or more on one line).
        """
        W = np.asarray(world, dtype=float)
        P = np.asarray(pixels, dtype=float)
        if W.ndim != 2 or W.shape[1] != 2 or P.shape != W.shape:
            raise ValueError(
                f"world and pixels must both have shape (N, 2), got {W.shape} and {P.shape}"
            )
        if len(W) < 4:
            raise ValueError(f"calibration needs at least 4 point pairs, got {len(W)}")
        if not (np.all(np.isfinite(W)) and np.all(np.isfinite(P))):
            raise ValueError("calibration points contain NaN or infinite values")
        H, _ = cv2.findHomography(W, P, method=0)
        if H is None:
            raise ValueError("the point pairs are degenerate (collinear?): no homography fits")
        return cls(H, size)

    def world_to_pixel(self, points: np.ndarray) -> np.ndarray:
        """Pixel coordinates ``(..., 2)`` (u to the right, v down) of world points ``(..., 2)``."""
        p = np.asarray(points, dtype=float)
        h = p @ self.H[:, :2].T + self.H[:, 2]
        return h[..., :2] / h[..., 2:3]

    def pixel_to_world(self, pixels: np.ndarray) -> np.ndarray:
        """World coordinates ``(..., 2)`` in metres of pixels ``(..., 2)``; NaN stays NaN."""
        p = np.asarray(pixels, dtype=float)
        Hinv = np.linalg.inv(self.H)
        h = p @ Hinv[:, :2].T + Hinv[:, 2]
        return h[..., :2] / h[..., 2:3]

    def metres_per_pixel(self, at: np.ndarray) -> float:
        """Approximate size of one pixel, in metres, near world point ``at (2,)``."""
        at = np.asarray(at, dtype=float)
        u = self.world_to_pixel(at)
        return float(np.linalg.norm(self.pixel_to_world(u + np.array([1.0, 0.0])) - at))


def _rgb(name: str) -> tuple[int, int, int]:
    r, g, b = COLORS[name]
    return (int(r), int(g), int(b))


class SceneRenderer:
    """Draws the scene through a camera as RGB ``uint8`` images of shape (height, width, 3).

    The static part (background, table, hole, walls, obstacles) is drawn once; each
    :meth:`frame` copies it and draws the moving parts.

    Parameters
    ----------
    scene
        The scene to draw.
    camera
        The camera; by default an orthographic one, 320 pixels wide.
    show_target
        Draw a small marker at the target on the floor of the hole.
    """

    def __init__(self, scene: Scene, camera: Camera | None = None, show_target: bool = True):
        self.scene = scene
        self.camera = camera or Camera.orthographic(scene)
        w, h = self.camera.size
        img = np.empty((h, w, 3), dtype=np.uint8)
        img[:] = _rgb("background")
        hole = scene.hole
        self._fill(img, self._rect_poly(hole.x0, hole.y0, hole.x1, hole.y1), "hole")
        for rect in scene.solids():
            self._fill(img, self._rect_poly(rect.x0, rect.y0, rect.x1, rect.y1), rect.kind)
        if show_target:
            t = scene.target
            r = scene.block_size / 2
            self._fill(
                img, self._rect_poly(t[0] - r, t[1] - r, t[0] + r, t[1] + r), "target", outline=True
            )
        self.background = img

    def _rect_poly(self, x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
        return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)

    def _fill(self, img: np.ndarray, world_poly: np.ndarray, color: str, outline: bool = False):
        pix = self.camera.world_to_pixel(world_poly)
        pts = np.round(pix * (1 << _SHIFT)).astype(np.int32).reshape(-1, 1, 2)
        if outline:
            cv2.polylines(img, [pts], True, _rgb(color), 1, cv2.LINE_AA, _SHIFT)
        else:
            cv2.fillPoly(img, [pts], _rgb(color), cv2.LINE_AA, _SHIFT)

    def frame(
        self,
        block_at: np.ndarray | None = None,
        polygons: Sequence[np.ndarray] = (),
        polygon_color: str = "arm",
    ) -> np.ndarray:
        """An RGB image (height, width, 3) with the block centred at ``block_at (2,)``.

        ``polygons`` are extra shapes in world coordinates, each (k, 2) (the arm's links),
        drawn under the block.  ``block_at=None`` draws no block.
        """
        img = self.background.copy()
        for poly in polygons:
            self._fill(img, np.asarray(poly, dtype=float), polygon_color)
        if block_at is not None:
            c = np.asarray(block_at, dtype=float)
            if c.shape != (2,) or not np.all(np.isfinite(c)):
                raise ValueError(f"block_at must be a finite (x, y) pair, got {block_at!r}")
            r = self.scene.block_size / 2
            self._fill(img, self._rect_poly(c[0] - r, c[1] - r, c[0] + r, c[1] + r), "block")
        return img
