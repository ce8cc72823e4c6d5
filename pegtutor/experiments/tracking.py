"""Experiment ``tracking``: track the shipped demo videos and compare with their ground truth.

For every demo in ``assets/`` it tracks the block from the box stored with the video, reports
the pixel error against the recorded truth (mean, max, frames lost and where), and draws the
source's Fig 3-1 from the phone video (as notebook 03 does) and the guided cell paths that
notebook 04 starts from.  The paths are made exactly as notebook 03 makes them: gaps filled,
the track smoothed (``smooth_track``, sigma 1 frame), mapped to the world through the video's
camera, then ``path_to_cells`` -- so the report's path lengths are the notebooks' (34 cells for
the poor demo on the 20 x 20 grid).  The tracking errors are of the raw track, before filling
and smoothing.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from pegtutor.demo import DEMOS, load_truth, shipped_demo
from pegtutor.reproduce import Section, experiment
from pegtutor.scene import default_scene
from pegtutor.storage import save_figure
from pegtutor.video import (
    figure_3_1_indices,
    fill_gaps,
    lost_runs,
    path_to_cells,
    plot_cell_path,
    plot_four_frames,
    read_frames,
    smooth_track,
    track_frames,
)


@experiment("tracking", "Tracking the block in the demo videos", order=30)
def run(out: Path) -> Section:
    scene = default_scene()
    rows = [
        "| video | frames | mean error (px) | max error (px) | frames lost | lost where |",
        "|---|---|---|---|---|---|",
    ]
    results, worlds = {}, {}
    for name in sorted(DEMOS):
        path = shipped_demo(name)
        truth = load_truth(path)
        frames = read_frames(path)
        track = track_frames(frames, truth["init_box"], warn_after=10**9)
        err = np.linalg.norm(track - truth["pixels"], axis=1)
        ok = np.isfinite(err)
        runs = lost_runs(track)
        where = ", ".join(f"{a}-{b}" for a, b in runs) or "-"
        rows.append(
            f"| {name} | {len(frames)} | {err[ok].mean():.2f} | {err[ok].max():.2f} "
            f"| {int((~ok).sum())} | {where} |"
        )
        results[name] = {
            "frames": len(frames),
            "mean_px": float(err[ok].mean()),
            "max_px": float(err[ok].max()),
            "lost": int((~ok).sum()),
        }
        # the cleaned track, as notebook 03 builds the paths notebook 04 starts from
        worlds[name] = truth["camera"].pixel_to_world(smooth_track(fill_gaps(track)))
        if name == "phone":
            axes = plot_four_frames(frames, track, figure_3_1_indices(worlds[name], scene))
            axes.flat[0].figure.tight_layout()
            save_figure(axes.flat[0].figure, out / "tracking_fig31.png", dpi=100)
            plt.close(axes.flat[0].figure)
    fig, axes = plt.subplots(1, 2, figsize=(10, 5))
    for ax, name in zip(axes, ("good", "poor"), strict=True):
        finite = worlds[name][np.all(np.isfinite(worlds[name]), axis=1)]
        cells = path_to_cells(finite, scene, 20)
        plot_cell_path(scene, cells, 20, ax=ax, world_xy=finite, title=f"{name} demo: cell path")
        results[name]["cells_20x20"] = len(cells)
    fig.tight_layout()
    save_figure(fig, out / "tracking_cells.png", dpi=100)
    plt.close(fig)
    md = (
        "Colour back-projection tracking (`pegtutor.video.track_object`) against the ground truth "
        "recorded with each video; frames where the block is mostly hidden are reported as lost.\n\n"
        + "\n".join(rows)
        + "\n\n![Fig 3-1 of the source, from the phone video (as in notebook 03)](tracking_fig31.png)\n\n"
        "![the tracked paths as 4-connected cell paths on the 20 x 20 grid](tracking_cells.png)"
    )
    return Section(md, results)
