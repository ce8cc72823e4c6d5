"""The VideoExplorer panel: its controls redraw what they should (no browser needed)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

from pegtutor.demo import load_truth, shipped_demo
from pegtutor.widgets.video import VideoExplorer, tracking_summary


@pytest.fixture(scope="module")
def panel():
    return VideoExplorer()


def test_scrubbing_shows_the_chosen_frame_and_the_path_so_far(panel):
    panel.video.value = "good"
    panel.frame.value = 30
    left = panel.figure.axes[0]
    frames = panel.frames_of("good")
    np.testing.assert_array_equal(left.images[0].get_array(), frames[30])
    tracked = next(ln for ln in left.lines if ln.get_label() == "tracked")
    assert len(tracked.get_xdata()) == 31  # frames 0..30
    assert "frame 30" in left.get_title()


def test_switching_video_resizes_the_frame_slider(panel):
    panel.video.value = "poor"
    assert panel.frame.max == len(load_truth(shipped_demo("poor"))["pixels"]) - 1
    panel.frame.value = panel.frame.max
    panel.video.value = "good"
    assert panel.frame.max == len(panel.frames_of("good")) - 1
    assert panel.frame.value == panel.frame.max
    assert panel.message == ""


def test_threshold_changes_the_track_and_the_reported_error(panel):
    panel.video.value = "occluded"
    panel.threshold.value = 0.5
    panel.min_area.value = 0.8
    track, _, _ = panel.tracked()
    truth = load_truth(shipped_demo("occluded"))["pixels"]
    s = tracking_summary(track, truth)
    assert s["lost"] == 6 and s["mean_px"] < 1
    assert f"mean {s['mean_px']:.2f} px" in panel.figure._suptitle.get_text()
    # accepting any scrap of the block reports centres of half-hidden blocks: bigger errors
    panel.min_area.value = 0.1
    loose = tracking_summary(panel.tracked()[0], truth)
    assert loose["lost"] < s["lost"] and loose["max_px"] > s["max_px"]
    assert f"{loose['lost']} of 70 frames lost" in panel.figure._suptitle.get_text()
    panel.min_area.value = 0.8


def test_mask_view_is_binary_and_backprojection_is_not(panel):
    panel.video.value = "good"
    panel.frame.value = 10
    panel.view.value = "mask"
    mask = np.asarray(panel.figure.axes[1].images[0].get_array())
    assert set(np.unique(mask)) <= {0.0, 1.0}
    panel.view.value = "back-projection"
    prob = np.asarray(panel.figure.axes[1].images[0].get_array())
    assert len(np.unique(prob)) > 2


def test_extra_videos_are_offered(tmp_path):
    path = shipped_demo("phone")
    box = load_truth(path)["init_box"]
    p = VideoExplorer(videos={"my phone video": (path, box)})
    p.video.value = "my phone video"
    assert "error" not in p.figure._suptitle.get_text()  # no ground truth for own videos
    assert p.n_draws >= 2
