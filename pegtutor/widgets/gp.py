"""``GPPosteriorPanel``: length scale, signal and noise sliders redrawing a GP posterior.

Used in ``06_gaussian_processes.ipynb``.  The panel draws with :func:`posterior_figure`, a
pure function of its controls; the "maximise evidence" button fits the hyperparameters
(:meth:`pegtutor.gp.GaussianProcess.fit`) and moves the sliders there.
"""

from __future__ import annotations

import ipywidgets as W
import matplotlib.pyplot as plt
import numpy as np

from pegtutor.gp import GaussianProcess, plot_gp_1d
from pegtutor.systems import toy_function, toy_regression
from pegtutor.widgets.base import FigurePanel

__all__ = ["GPPosteriorPanel", "posterior_figure", "posterior_gp"]


def posterior_gp(
    n_points: int, lengthscale: float, signal_var: float, noise_var: float, seed: int = 0
) -> GaussianProcess:
    """The toy problem's GP with ``n_points`` data and the given hyperparameters."""
    X, Y = toy_regression(n_points, noise_std=0.1, seed=seed)
    gp = GaussianProcess().set_data(X, Y)
    gp.lengthscales = lengthscale
    gp.signal_var = signal_var
    gp.noise_var = noise_var
    return gp


def posterior_figure(
    n_points: int,
    lengthscale: float,
    signal_var: float,
    noise_var: float,
    seed: int = 0,
    n_samples: int = 3,
):
    """Posterior of the toy problem (data, mean, 2-sd band of f, samples); returns the Figure.

    The title gives the log evidence, so the learner can watch it while moving sliders.
    """
    gp = posterior_gp(n_points, lengthscale, signal_var, noise_var, seed)
    fig, ax = plt.subplots(figsize=(8, 3.8))
    plot_gp_1d(
        gp,
        xs=np.linspace(-4.5, 4.5, 300),
        ax=ax,
        n_samples=n_samples,
        seed=seed,
        truth=toy_function,
        title=f"{n_points} points, ℓ = {lengthscale:.2f}, α² = {signal_var:.2f}, "
        f"σ² = {noise_var:.3f}:  log evidence {gp.log_marginal_likelihood():.1f}",
    )
    ax.set_ylim(-3, 3)
    return fig


class GPPosteriorPanel(FigurePanel):
    """Sliders for the number of data points, ℓ, α² and σ² (log scale); a fit button."""

    def __init__(self, seed: int = 0):
        self.seed = seed
        self.n_points = W.IntSlider(value=12, min=1, max=60, description="data points")
        self.lengthscale = W.FloatLogSlider(
            value=1.0, base=10, min=-1.5, max=1, step=0.01, description="length ℓ"
        )
        self.signal_var = W.FloatLogSlider(
            value=1.0, base=10, min=-2, max=1, step=0.01, description="signal α²"
        )
        self.noise_var = W.FloatLogSlider(
            value=0.01, base=10, min=-6, max=0, step=0.01, description="noise σ²"
        )
        self.fit_button = W.Button(description="maximise evidence")
        self.fit_button.on_click(lambda _b: self.maximise_evidence())
        super().__init__(
            [self.n_points, self.lengthscale, self.signal_var, self.noise_var],
            buttons=[self.fit_button],
        )

    def maximise_evidence(self) -> None:
        """Fit ℓ, α², σ² to the current data and move the sliders to them."""
        X, Y = toy_regression(self.n_points.value, noise_std=0.1, seed=self.seed)
        if X.shape[0] < 2:
            self.label.value = "<b>Need at least 2 points to fit.</b>"
            return
        gp = GaussianProcess(seed=self.seed).fit(X, Y)
        # each assignment redraws; the last one shows the fitted posterior
        self.lengthscale.value = float(gp.lengthscales[0, 0])
        self.signal_var.value = float(gp.signal_var[0])
        self.noise_var.value = float(gp.noise_var[0])

    def draw(self):
        return posterior_figure(
            self.n_points.value,
            self.lengthscale.value,
            self.signal_var.value,
            self.noise_var.value,
            seed=self.seed,
        )
