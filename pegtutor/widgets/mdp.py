"""``ValueIterationExplorer``: step through value iteration on the peg grid.

Sliders for the grid size, the discount ``gamma``, the slip probability and the iteration
``k``; buttons to take one more step or jump ahead.  The figure shows ``V_k`` over the grid
with the greedy arrows of ``Q_k = bellman_backup(V_k)``, and how much each iteration still
changes ``V``.  Used in ``01_mdps_and_bellman.ipynb``.
"""

from __future__ import annotations

from functools import lru_cache

import ipywidgets as W
import matplotlib.pyplot as plt
import numpy as np

from pegtutor.grid import PegGridEnv, greedy_path, plot_greedy_arrows, plot_path, plot_values
from pegtutor.mdp import FiniteMDP, bellman_backup, value_iteration_history
from pegtutor.widgets.base import FigurePanel

MAX_ITER = 150


@lru_cache(maxsize=16)
def _grid_and_history(
    size: int, gamma: float, slip: float, moves: int
) -> tuple[PegGridEnv, FiniteMDP, np.ndarray]:
    env = PegGridEnv(size=size, slip=slip, moves=moves)
    mdp = env.to_mdp(gamma)
    return env, mdp, value_iteration_history(mdp, MAX_ITER)


def draw_value_iteration(size: int, gamma: float, slip: float, k: int, moves: int = 4):
    """The figure of the explorer: ``V_k`` with greedy arrows, and the change per iteration.

    Returns ``(fig, info)`` where ``info`` holds ``env``, ``V`` (S,), ``Q`` (S, A) and
    ``reaches_goal`` (whether the greedy path of ``Q_k`` gets to the goal).
    """
    if not 0 <= k <= MAX_ITER:
        raise ValueError(f"iteration must be in 0..{MAX_ITER}, got {k}")
    env, mdp, history = _grid_and_history(int(size), float(gamma), float(slip), int(moves))
    V = history[k]
    Q = bellman_backup(mdp, V)
    path = greedy_path(env, Q)
    reaches = path[-1] == env.goal_state
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.6), width_ratios=(1.15, 1))
    low = history[-1][env.free].min()
    plot_values(env, V, ax=ax, vmin=low, vmax=0.0)
    plot_greedy_arrows(env, Q, ax=ax, color="w")
    plot_path(env, path, ax=ax, color="tab:orange")
    verdict = (
        f"greedy path reaches the goal in {len(path) - 1} steps"
        if reaches
        else ("greedy path does not reach the goal yet")
    )
    ax.set_title(f"$V_{{{k}}}$ and its greedy arrows\n{verdict}", fontsize=10)
    change = np.abs(np.diff(history, axis=0)).max(axis=1)
    its = np.arange(1, MAX_ITER + 1)
    ax2.semilogy(
        its, np.maximum(change, 1e-16), color="tab:blue", label=r"$\max_s |V_k - V_{k-1}|$"
    )
    ax2.semilogy(
        its,
        change[0] * gamma ** (its - 1),
        "k:",
        lw=1,
        label=r"$\gamma^{k-1}$ (the contraction bound)",
    )
    if k > 0:
        ax2.axvline(k, color="tab:orange", lw=1.5, label=f"k = {k}")
    ax2.axvline(env.optimal_length, color="tab:green", ls="--", lw=1, label="shortest path length")
    ax2.set_xlabel("iteration k")
    ax2.set_ylabel("largest change of V")
    ax2.set_ylim(1e-8, 2)
    ax2.set_title(f"{size}×{size} grid, γ = {gamma:.2f}, slip = {slip:.2f}", fontsize=10)
    ax2.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    return fig, {"env": env, "V": V, "Q": Q, "reaches_goal": bool(reaches)}


class ValueIterationExplorer(FigurePanel):
    """Controls: grid size, gamma, slip, iteration k; buttons: "next iteration", "+10"."""

    def __init__(self, size: int = 15, gamma: float = 0.95, slip: float = 0.0, k: int = 0):
        self.size = W.Dropdown(options=[10, 15, 20, 30], value=size, description="grid N")
        self.gamma = W.FloatSlider(
            value=gamma, min=0.5, max=0.99, step=0.01, description="γ", continuous_update=False
        )
        self.slip = W.FloatSlider(
            value=slip, min=0.0, max=0.6, step=0.05, description="slip", continuous_update=False
        )
        self.k = W.IntSlider(value=k, min=0, max=MAX_ITER, description="iteration k")
        self.step = W.Button(description="next iteration")
        self.jump = W.Button(description="+10 iterations")
        self.step.on_click(lambda _b: self._advance(1))
        self.jump.on_click(lambda _b: self._advance(10))
        self.info: dict = {}
        super().__init__([self.size, self.gamma, self.slip, self.k], [self.step, self.jump])

    def _advance(self, n: int) -> None:
        self.k.value = min(MAX_ITER, self.k.value + n)  # fires the redraw

    def draw(self):
        fig, self.info = draw_value_iteration(
            self.size.value, self.gamma.value, self.slip.value, self.k.value
        )
        return fig
