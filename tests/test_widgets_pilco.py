"""The trial viewer and the replay panel, driven by setting their controls."""

import matplotlib
import numpy as np
import pytest

from pegtutor.pilco import TrialRecord
from pegtutor.policies import LinearPolicy
from pegtutor.puck import PuckEnv
from pegtutor.widgets.pilco import ReplayPanel, TrialViewer

matplotlib.use("Agg")


def record(trial, kind, y):
    states = np.column_stack([np.linspace(0.2, 0.7, 5), np.full(5, y), np.zeros(5), np.zeros(5)])
    pred = kind == "policy"
    return TrialRecord(
        trial,
        kind,
        3.0 - trial,
        2.5 if pred else None,
        0.3 if pred else None,
        trial == 2,
        0,
        20,
        1.0,
        states.tolist(),
        (states + 0.01).tolist() if pred else [],
        np.tile(1e-4 * np.eye(4), (5, 1, 1)).tolist() if pred else [],
    )


def test_trial_slider_shows_each_trial():
    history = [record(0, "random", 0.5), record(1, "policy", 0.6), record(2, "policy", 0.7)]
    viewer = TrialViewer(history)
    assert "trial 2" in viewer.figure.axes[0].get_title()
    assert "success" in viewer.figure.axes[0].get_title()
    viewer.trial.value = 0
    ax = viewer.figure.axes[0]
    assert "random" in ax.get_title()
    real = next(line for line in ax.lines if line.get_label().startswith("real"))
    np.testing.assert_allclose(real.get_ydata(), 0.5)
    viewer.trial.value = 1  # a learned trial also draws its prediction's ellipses
    assert len(viewer.figure.axes[0].patches) >= 5
    with pytest.raises(ValueError, match="empty"):
        TrialViewer([])


def test_replay_button_runs_the_policy_and_slider_steps():
    env = PuckEnv(render_mode="rgb_array", noise_std=0.0)
    panel = ReplayPanel(env, LinearPolicy(np.zeros((2, 4)), [1.0, 0.0]), steps=5)
    assert "nothing replayed" in panel.message
    panel.button.click()
    assert panel.message == "" and len(panel.frames) == 6
    panel.t.value = 5
    x_end = panel.states[5][0]
    assert x_end > env.start[0] + 0.01  # pushed to the right
    assert f"{x_end:.3f}" in panel.figure.axes[0].get_title()
