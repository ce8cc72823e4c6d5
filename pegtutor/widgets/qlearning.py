"""``QLearningExplorer``: run Q-learning on the peg grid and watch the Q-table fill in.

Sliders for the step size ``alpha``, ``gamma``, ``epsilon``, the grid size, the number of
episodes and the seed.  Because the first ``k`` episodes of a run do not depend on how
many follow (see :mod:`pegtutor.qlearning`), moving the episode slider (or pressing play)
shows one and the same run after more and more episodes.  Used in ``02_q_learning.ipynb``.
"""

from __future__ import annotations

import ipywidgets as W
import matplotlib.pyplot as plt
import numpy as np

from pegtutor.grid import PegGridEnv, greedy_path, plot_greedy_arrows, plot_path, plot_values
from pegtutor.qlearning import QLearningResult, plot_learning_curve, q_learning
from pegtutor.widgets.base import FigurePanel


def draw_q_learning(
    size: int,
    n_episodes: int,
    alpha: float = 0.5,
    gamma: float = 0.99,
    epsilon: float = 0.1,
    seed: int = 0,
) -> tuple[plt.Figure, QLearningResult, PegGridEnv]:
    """Run Q-learning and draw ``max_a Q`` with greedy arrows and path, and the learning
    curve.  Cells never updated keep their initial value 0 and are left blank."""
    env = PegGridEnv(size=int(size))
    res = q_learning(env, int(n_episodes), alpha=alpha, gamma=gamma, epsilon=epsilon, seed=seed)
    visited = res.visits.sum(axis=1) > 0
    V = np.where(visited, res.Q.max(axis=1), np.nan)
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.6), width_ratios=(1.15, 1))
    plot_values(env, V, ax=ax)
    plot_greedy_arrows(env, res.Q, ax=ax, color="w")
    path = greedy_path(env, res.Q)
    plot_path(env, path, ax=ax, color="tab:orange")
    filled = (res.visits[env.free] > 0).mean()
    reached = path[-1] == env.goal_state
    verdict = (
        f"greedy path: {len(path) - 1} steps (shortest {env.optimal_length})"
        if reached
        else "greedy path: does not reach the goal"
    )
    ax.set_title(
        f"$\\mathrm{{max}}_a\\, Q$ after {n_episodes} episodes; {filled:.0%} of (s, a) updated\n{verdict}",
        fontsize=10,
    )
    plot_learning_curve(res, ax=ax2, window=min(10, int(n_episodes)))
    ax2.set_title(f"α = {alpha:.2f}, γ = {gamma:.2f}, ε = {epsilon:.2f}, seed {seed}", fontsize=10)
    fig.tight_layout()
    return fig, res, env


class QLearningExplorer(FigurePanel):
    """Controls: alpha, gamma, epsilon, grid size, episodes (with a play button), seed."""

    def __init__(self, size: int = 15, n_episodes: int = 50, seed: int = 0):
        opts = {"continuous_update": False}
        self.alpha = W.FloatSlider(value=0.5, min=0.05, max=1.0, step=0.05, description="α", **opts)
        self.gamma = W.FloatSlider(
            value=0.99,
            min=0.8,
            max=0.999,
            step=0.001,
            description="γ",
            readout_format=".3f",
            **opts,
        )
        self.epsilon = W.FloatSlider(
            value=0.1, min=0.0, max=1.0, step=0.05, description="ε", **opts
        )
        self.size = W.Dropdown(options=[10, 15, 20, 30, 40], value=size, description="grid N")
        self.episodes = W.IntSlider(
            value=n_episodes, min=1, max=1000, description="episodes", **opts
        )
        self.seed = W.IntText(value=seed, description="seed")
        self.play = W.Play(
            value=n_episodes, min=1, max=1000, step=5, interval=400, description="play"
        )
        W.jslink((self.play, "value"), (self.episodes, "value"))
        self.result: QLearningResult | None = None
        self.env: PegGridEnv | None = None
        super().__init__(
            [self.alpha, self.gamma, self.epsilon, self.size, self.episodes, self.seed]
        )
        self.widget.children = (self.play, *self.widget.children)

    def draw(self):
        fig, self.result, self.env = draw_q_learning(
            self.size.value,
            self.episodes.value,
            self.alpha.value,
            self.gamma.value,
            self.epsilon.value,
            int(self.seed.value),
        )
        return fig
