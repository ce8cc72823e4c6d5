"""``MomentMatchingPanel``: input mean and variance sliders redrawing the source's Fig 3-2.

Used in ``07_moment_matching.ipynb``.  The panel draws with
:func:`pegtutor.moment_matching.plot_figure_3_2` on the toy problem's fitted GP
(:func:`figure_3_2_gp`).
"""

from __future__ import annotations

import functools

import ipywidgets as W
import matplotlib.pyplot as plt

from pegtutor.gp import GaussianProcess
from pegtutor.moment_matching import MomentMatch, moment_match, plot_figure_3_2
from pegtutor.systems import toy_regression
from pegtutor.widgets.base import FigurePanel

__all__ = ["MomentMatchingPanel", "figure_3_2_gp"]


@functools.cache
def figure_3_2_gp(n_points: int = 20, seed: int = 0) -> GaussianProcess:
    """A GP fitted (evidence maximisation) to ``n_points`` of the toy problem."""
    X, Y = toy_regression(n_points, noise_std=0.1, seed=seed)
    return GaussianProcess(seed=seed).fit(X, Y)


class MomentMatchingPanel(FigurePanel):
    """Sliders for the input mean m and the input standard deviation s of x ~ N(m, s²)."""

    def __init__(self, gp: GaussianProcess | None = None, n_samples: int = 20000, seed: int = 0):
        self.gp = gp if gp is not None else figure_3_2_gp()
        self.n_samples = n_samples
        self.seed = seed
        self.mean = W.FloatSlider(value=0.6, min=-3, max=3, step=0.05, description="input mean")
        self.sd = W.FloatSlider(value=0.35, min=0.02, max=1.5, step=0.01, description="input sd")
        self.result: MomentMatch | None = None
        super().__init__([self.mean, self.sd])

    def draw(self):
        m, s2 = self.mean.value, self.sd.value**2
        self.result = moment_match(self.gp, [m], [[s2]])
        fig = plt.figure(figsize=(9, 6.5))
        return plot_figure_3_2(
            self.gp, m, s2, n_samples=self.n_samples, seed=self.seed, xlim=(-3.8, 3.8), fig=fig
        )
