"""Plots of the demonstration pipeline: frames, tracks, back-projections, cell paths.

The figures of ``03_demo_videos_and_tracking.ipynb`` that show what :mod:`pegtutor.video`
computes: a frame with its tracked path (:func:`plot_track`), the back-projection a tracker
thresholds (:func:`plot_backprojection`), a learned colour model (:func:`plot_color_model`),
a frame with pixel coordinates (:func:`plot_frame_grid`), tracks against time
(:func:`plot_track_vs_time`), the source's Fig 3-1 (:func:`figure_3_1_indices`,
:func:`plot_four_frames`) and a cell path on the grid (:func:`plot_cell_path`).  Each takes an
optional ``ax`` and returns the axes.

Everything here is re-exported by :mod:`pegtutor.video`.

Taught in ``03_demo_videos_and_tracking.ipynb``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from pegtutor.scene import Scene

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from pegtutor.video import ColorModel

__all__ = [
    "figure_3_1_indices",
    "plot_backprojection",
    "plot_cell_path",
    "plot_color_model",
    "plot_four_frames",
    "plot_frame_grid",
    "plot_track",
    "plot_track_vs_time",
]


def plot_track(
    frame: np.ndarray,
    track: np.ndarray | None = None,
    ax: Axes | None = None,
    upto: int | None = None,
    box: Sequence[float] | None = None,
    truth: np.ndarray | None = None,
    title: str | None = None,
) -> Axes:
    """Show a frame with the tracked path (up to frame ``upto``) drawn over it; return the axes.

    ``track`` and ``truth`` are pixel paths (T, 2); ``box`` an ``(x, y, w, h)`` rectangle.
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    if ax is None:
        _, ax = plt.subplots(figsize=(4.5, 4))
    ax.imshow(frame)
    end = None if upto is None else upto + 1
    if truth is not None:
        ax.plot(*np.asarray(truth)[:end].T, "-", color="w", lw=2.5, alpha=0.8, label="ground truth")
    if track is not None:
        tr = np.asarray(track)[:end]
        ax.plot(*tr.T, "-", color="#e8175d", lw=1.3, label="tracked")
        if len(tr) and np.all(np.isfinite(tr[-1])):
            ax.plot(*tr[-1], "+", color="#e8175d", ms=12, mew=2)
    if box is not None:
        x, y, w, h = box
        ax.add_patch(Rectangle((x - 0.5, y - 0.5), w, h, fill=False, ec="yellow", lw=1.5))
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def plot_backprojection(
    prob: np.ndarray,
    ax: Axes | None = None,
    threshold: float | None = None,
    window: Sequence[int] | None = None,
    title: str | None = None,
) -> Axes:
    """Show a back-projection (H, W) (or a piece of one at ``window``'s corner) as an image.

    With ``threshold`` the pixels the tracker keeps are outlined; ``window = (x0, y0, x1,
    y1)`` draws the search window.  Returns the axes.
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    if ax is None:
        _, ax = plt.subplots(figsize=(4.5, 4))
    ax.imshow(prob, cmap="magma", vmin=0, vmax=1, interpolation="nearest")
    if threshold is not None:
        ax.contour(prob >= threshold, levels=[0.5], colors="cyan", linewidths=0.8)
    if window is not None:
        x0, y0, x1, y1 = window
        ax.add_patch(
            Rectangle((x0 - 0.5, y0 - 0.5), x1 - x0, y1 - y0, fill=False, ec="w", ls="--", lw=1)
        )
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def plot_color_model(model: ColorModel, ax: Axes | None = None, title: str | None = None) -> Axes:
    """The learned ``P(object | hue, saturation)`` table as an image; return the axes."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(4.5, 3.5))
    n_h, n_s = model.bins
    extent = (model.s_min, 255, 180, 0)
    im = ax.imshow(model.table, cmap="magma", vmin=0, vmax=1, aspect="auto", extent=extent)
    ax.figure.colorbar(im, ax=ax, label="P(object | colour)")
    ax.set_xlabel("saturation")
    ax.set_ylabel("hue (OpenCV: 0..180)")
    ax.set_title(title or f"colour model ({n_h} hue x {n_s} saturation bins)", fontsize=9)
    return ax


def plot_frame_grid(
    frame: np.ndarray, step: int = 20, ax: Axes | None = None, title: str | None = None
) -> Axes:
    """Show a frame with pixel coordinates and a grid every ``step`` pixels; return the axes.

    Use it to read off the pixels of reference points (for calibration) or a box around
    the object, when you cannot click on the picture.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 5.4))
    ax.imshow(frame)
    h, w = frame.shape[:2]
    ax.set_xticks(np.arange(0, w, step))
    ax.set_yticks(np.arange(0, h, step))
    ax.tick_params(labelsize=8)
    ax.tick_params(axis="x", labelrotation=90)
    ax.grid(True, color="k", lw=0.3, alpha=0.5)
    ax.set_xlabel("u (pixels)")
    ax.set_ylabel("v (pixels)")
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def plot_track_vs_time(
    tracks: dict[str, np.ndarray],
    fps: float,
    ax: Axes | None = None,
    shade: Sequence[tuple[int, int]] = (),
) -> Axes:
    """Both coordinates of pixel tracks (T, 2) against time, one line style per track.

    ``shade`` lists frame ranges ``(first, last)`` to grey out (the lost stretches).
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(8, 3))
    for a, b in shade:
        ax.axvspan((a - 0.5) / fps, (b + 0.5) / fps, color="0.85", zorder=0)
    styles = ["-", "--", ":", "-."]
    for k, (label, track) in enumerate(tracks.items()):
        t = np.arange(len(track)) / fps
        ls = styles[k % len(styles)]
        ax.plot(t, track[:, 0], ls, color="C0", label=f"u, {label}")
        ax.plot(t, track[:, 1], ls, color="C1", label=f"v, {label}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("pixels")
    ax.legend(fontsize=8, ncol=2)
    return ax


def figure_3_1_indices(world_xy: np.ndarray, scene: Scene) -> dict[str, int]:
    """The four moments of the source's Fig 3-1, as frame indices of a world track (T, 2).

    ``start``: the first frame the block is seen; ``edge``: the block passes the hole's edge
    (its bottom first drops below the table surface); ``inside``: half-way down the hole;
    ``target``: the first frame within 1 cm of the target (the last frame if it never gets
    there).
    """
    p = np.asarray(world_xy, dtype=float)
    ok = np.all(np.isfinite(p), axis=1)
    if not ok.any():
        raise ValueError("the track has no finite points")
    idx = np.flatnonzero(ok)
    half = scene.block_size / 2
    in_hole = ok & (np.abs(p[:, 0] - scene.hole_x) < scene.hole_width / 2)
    below = np.flatnonzero(in_hole & (p[:, 1] - half < scene.table_height))
    near = np.flatnonzero(ok & (np.linalg.norm(p - scene.target, axis=1) < 0.01))
    target = int(near[0]) if len(near) else int(idx[-1])
    edge = int(below[0]) if len(below) else target
    mid_y = (scene.table_height - half + scene.target[1]) / 2
    deeper = np.flatnonzero(in_hole & (p[:, 1] <= mid_y) & (np.arange(len(p)) >= edge))
    inside = int(deeper[0]) if len(deeper) else (edge + target) // 2
    return {"start": int(idx[0]), "edge": edge, "inside": inside, "target": target}


def plot_four_frames(
    frames: np.ndarray, track: np.ndarray, indices: dict[str, int], axes: np.ndarray | None = None
) -> np.ndarray:
    """The source's Fig 3-1: four frames of a demo with the tracked path so far drawn on each."""
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(2, 2, figsize=(7.5, 7))
    titles = {
        "start": "start",
        "edge": "passing the hole's edge",
        "inside": "inside the hole",
        "target": "at the target",
    }
    for ax, (key, i) in zip(np.ravel(axes), indices.items(), strict=False):
        plot_track(frames[i], track, ax=ax, upto=i, title=f"{titles.get(key, key)} (frame {i})")
    return axes


def plot_cell_path(
    scene: Scene, cells: np.ndarray, n: int, ax: Axes | None = None, world_xy=None, title=None
) -> Axes:
    """The grid of the scene with a cell path (k, 2) shaded and, optionally, the world track."""
    import matplotlib.pyplot as plt

    from pegtutor.scene import draw_scene

    if ax is None:
        _, ax = plt.subplots(figsize=(5, 5))
    draw_scene(scene, ax=ax, grid=n, show_start_target=True, title=title)
    img = np.full((n, n), np.nan)
    c = np.asarray(cells, dtype=int)
    img[c[:, 1], c[:, 0]] = np.arange(len(c))
    ax.imshow(
        img,
        origin="lower",
        extent=(0, scene.width, 0, scene.height),
        cmap="viridis",
        alpha=0.6,
        zorder=2,
    )
    centres = scene.cell_center(c, n)
    ax.plot(*centres.T, "-", color="k", lw=1, zorder=5, label=f"cell path ({len(c)} cells)")
    if world_xy is not None:
        ax.plot(*np.asarray(world_xy).T, "-", color="#e8175d", lw=1.2, zorder=6, label="tracked")
    ax.legend(loc="upper right", fontsize=8)
    return ax
