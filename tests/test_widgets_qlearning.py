"""The Q-learning explorer of notebook 02, driven by setting its controls."""

import matplotlib
import numpy as np

from pegtutor.grid import PegGridEnv
from pegtutor.qlearning import q_learning
from pegtutor.widgets.qlearning import QLearningExplorer

matplotlib.use("Agg")


def test_controls_rerun_the_same_run_longer():
    panel = QLearningExplorer(size=10, n_episodes=5, seed=3)
    assert panel.n_draws == 1 and panel.result.n_episodes == 5
    first = panel.result.lengths.copy()
    panel.episodes.value = 30
    assert panel.n_draws == 2 and panel.result.n_episodes == 30
    assert np.array_equal(panel.result.lengths[:5], first)  # the same run, watched longer
    ref = q_learning(PegGridEnv(10), 30, alpha=0.5, gamma=0.99, epsilon=0.1, seed=3)
    assert np.array_equal(panel.result.Q, ref.Q)


def test_every_control_is_used():
    panel = QLearningExplorer(size=10, n_episodes=20)
    panel.alpha.value = 0.2
    assert panel.result.params["alpha"] == 0.2
    panel.epsilon.value = 0.5
    assert panel.result.params["epsilon"] == 0.5
    panel.gamma.value = 0.9
    assert panel.result.params["gamma"] == 0.9
    panel.seed.value = 7
    assert panel.result.params["seed"] == 7
    panel.size.value = 15
    assert panel.env.size == 15 and panel.result.Q.shape == (225, 4)
    assert "of (s, a) updated" in panel.figure.axes[0].get_title()
    assert panel.n_draws == 6
    panel.figure.canvas.draw()  # renders every text (mathtext errors show up only here)
