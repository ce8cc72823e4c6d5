"""The GP posterior panel redraws from its controls and its fit button maximises the evidence."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np

from pegtutor.gp import log_evidence
from pegtutor.systems import toy_regression
from pegtutor.widgets.gp import GPPosteriorPanel, posterior_gp


def mean_line(fig):
    """The (x, y) data of the posterior-mean line in the panel's figure."""
    (line,) = [ln for ln in fig.axes[0].get_lines() if ln.get_label() == "posterior mean"]
    return line.get_xdata(), line.get_ydata()


def test_sliders_redraw_the_posterior_of_the_chosen_hyperparameters():
    panel = GPPosteriorPanel()
    before = panel.n_draws
    panel.lengthscale.value = 0.3
    panel.n_points.value = 25
    assert panel.n_draws == before + 2
    xs, ys = mean_line(panel.figure)
    gp = posterior_gp(25, 0.3, panel.signal_var.value, panel.noise_var.value)
    np.testing.assert_allclose(ys, gp.predict(xs[:, None])[0][:, 0], atol=1e-12)
    X, Y = toy_regression(25, noise_std=0.1, seed=0)
    lml = log_evidence(X, Y[:, 0], [0.3], panel.signal_var.value, panel.noise_var.value)
    assert f"log evidence {lml:.1f}" in panel.figure.axes[0].get_title()


def test_maximise_evidence_button_moves_sliders_to_a_better_fit():
    panel = GPPosteriorPanel()
    panel.lengthscale.value = 0.1  # a poor start
    X, Y = toy_regression(panel.n_points.value, noise_std=0.1, seed=0)

    def evidence():
        return log_evidence(
            X, Y[:, 0], [panel.lengthscale.value], panel.signal_var.value, panel.noise_var.value
        )

    poor = evidence()
    panel.fit_button.click()
    assert evidence() > poor + 1.0
    assert 0.3 < panel.lengthscale.value < 3.0
    assert panel.message == ""


def test_fit_with_one_point_explains_instead_of_failing():
    panel = GPPosteriorPanel()
    panel.n_points.value = 1
    panel.fit_button.click()
    assert "at least 2" in panel.label.value
