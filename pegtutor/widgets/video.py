"""``VideoExplorer``: pick a demo video, scrub through its frames, tune the tracker.

Used in ``03_demo_videos_and_tracking.ipynb``.  The drawing is :func:`draw_explorer`, a pure
function of the frames, the track and the tracker's detections; the panel only caches
videos and tracks and calls it.
"""

from __future__ import annotations

from pathlib import Path

import ipywidgets as W
import matplotlib.pyplot as plt
import numpy as np

from pegtutor.demo import DEMOS, load_truth, shipped_demo
from pegtutor.video import (
    Detection,
    Tracker,
    plot_backprojection,
    plot_track,
    read_frames,
    track_frames,
)
from pegtutor.widgets.base import FigurePanel

VIEWS = ("back-projection", "mask")


def tracking_summary(track: np.ndarray, truth: np.ndarray | None) -> dict:
    """Frames lost and, with a ground truth (T, 2), the mean and max error in pixels."""
    found = np.all(np.isfinite(track), axis=1)
    out = {"frames": len(track), "lost": int(np.sum(~found))}
    if truth is not None:
        err = np.linalg.norm(track[found] - truth[found], axis=1)
        out["mean_px"] = float(err.mean()) if len(err) else float("nan")
        out["max_px"] = float(err.max()) if len(err) else float("nan")
    return out


def draw_explorer(
    frames: np.ndarray,
    track: np.ndarray,
    detections: list[Detection],
    tracker: Tracker,
    i: int,
    view: str = "back-projection",
    truth: np.ndarray | None = None,
    box=None,
):
    """Frame ``i`` with the track so far (left) and what the tracker saw in it (right)."""
    if view not in VIEWS:
        raise ValueError(f"view must be one of {VIEWS}, got {view!r}")
    if not 0 <= i < len(frames):
        raise ValueError(f"frame {i} does not exist: the video has {len(frames)} frames")
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 4.2))
    det = detections[i]
    s = tracking_summary(track, truth)
    err = ""
    if truth is not None and np.all(np.isfinite(track[i])):
        err = f", error {np.linalg.norm(track[i] - truth[i]):.2f} px"
    plot_track(
        frames[i],
        track,
        ax=a,
        upto=i,
        box=box if i == 0 else None,
        title=f"frame {i}: {det.status}{err}",
    )
    prob = tracker.model.backproject(frames[i])
    if view == "mask":
        prob = (prob >= tracker.threshold).astype(float)
    plot_backprojection(
        prob,
        ax=b,
        threshold=tracker.threshold if view != "mask" else None,
        window=det.window,
        title=f"{view} (dashed: search window)",
    )
    line = f"{s['lost']} of {s['frames']} frames lost"
    if "mean_px" in s:
        line += f"; error vs ground truth: mean {s['mean_px']:.2f} px, max {s['max_px']:.2f} px"
    fig.suptitle(line, fontsize=10)
    fig.tight_layout()
    return fig


class VideoExplorer(FigurePanel):
    """Choose a video, scrub its frames, and tune the tracker's threshold and minimum area.

    Parameters
    ----------
    videos
        ``{label: (video path, init_box)}`` to offer besides the shipped demos (for example
        your own phone video); the shipped demos take their box from their ground truth.
    """

    def __init__(self, videos: dict[str, tuple[str | Path, tuple]] | None = None):
        self.sources: dict[str, tuple[Path, tuple, np.ndarray | None]] = {}
        for name in DEMOS:
            path = shipped_demo(name)
            truth = load_truth(path)
            self.sources[name] = (path, truth["init_box"], truth["pixels"])
        for label, (path, box) in (videos or {}).items():
            self.sources[label] = (Path(path), tuple(box), None)
        self._frames: dict[str, np.ndarray] = {}
        self._tracks: dict[tuple, tuple] = {}
        first = next(iter(self.sources))
        self.video = W.Dropdown(options=list(self.sources), value=first, description="video")
        self.frame = W.IntSlider(
            value=0,
            min=0,
            max=len(self.frames_of(first)) - 1,
            description="frame",
            continuous_update=False,
        )
        self.threshold = W.FloatSlider(
            value=0.5,
            min=0.05,
            max=0.95,
            step=0.05,
            description="threshold",
            continuous_update=False,
        )
        self.min_area = W.FloatSlider(
            value=0.8, min=0.1, max=1.0, step=0.05, description="min area", continuous_update=False
        )
        self.view = W.Dropdown(options=VIEWS, value=VIEWS[0], description="show")
        self.video.observe(self._new_video, names="value")
        super().__init__([self.video, self.frame, self.view, self.threshold, self.min_area])

    def frames_of(self, label: str) -> np.ndarray:
        if label not in self._frames:
            self._frames[label] = read_frames(self.sources[label][0])
        return self._frames[label]

    def tracked(self) -> tuple[np.ndarray, list[Detection], Tracker]:
        """The track, detections and tracker for the current video and settings (cached)."""
        key = (self.video.value, self.threshold.value, self.min_area.value)
        if key not in self._tracks:
            tracker = Tracker(threshold=self.threshold.value, min_area=self.min_area.value)
            dets: list[Detection] = []
            frames = self.frames_of(self.video.value)
            track = track_frames(
                frames,
                self.sources[self.video.value][1],
                tracker=tracker,
                detections=dets,
                warn_after=len(frames),
            )
            self._tracks[key] = (track, dets, tracker)
        return self._tracks[key]

    def _new_video(self, _change) -> None:
        # shrink or grow the frame slider before the redraw that the dropdown triggers
        n = len(self.frames_of(self.video.value))
        self.frame.value = min(self.frame.value, n - 1)
        self.frame.max = n - 1

    def draw(self):
        track, dets, tracker = self.tracked()
        _, box, truth = self.sources[self.video.value]
        frames = self.frames_of(self.video.value)
        return draw_explorer(
            frames, track, dets, tracker, self.frame.value, self.view.value, truth, box
        )
