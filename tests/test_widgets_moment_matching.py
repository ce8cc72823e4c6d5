"""The Fig 3-2 panel redraws for the chosen input Gaussian and shows the exact moments."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np

from pegtutor.moment_matching import moment_match
from pegtutor.widgets.moment_matching import MomentMatchingPanel, figure_3_2_gp


def test_sliders_redraw_fig_3_2_with_the_exact_moments():
    panel = MomentMatchingPanel(n_samples=4000)
    before = panel.n_draws
    panel.mean.value = -1.0
    panel.sd.value = 0.5
    assert panel.n_draws == before + 2
    exact = moment_match(figure_3_2_gp(), [-1.0], [[0.25]])
    np.testing.assert_allclose(panel.result.mean, exact.mean)
    np.testing.assert_allclose(panel.result.cov, exact.cov)
    assert len(panel.figure.axes) == 4
    text = panel.figure.axes[3].texts[0].get_text()
    assert f"mean {exact.mean[0]:+.4f}" in text
    # the moment-matched curve is centred where the exact mean is
    lines = panel.figure.axes[0].get_lines()
    curve = next(ln for ln in lines if ln.get_label() == "moment matched")
    dens, ys = curve.get_xdata(), curve.get_ydata()
    assert abs(ys[np.argmax(dens)] - exact.mean[0]) < 0.02


def test_the_histogram_agrees_with_the_moments_within_monte_carlo_error():
    panel = MomentMatchingPanel(n_samples=4000)
    panel.mean.value = 0.8
    text = panel.figure.axes[3].texts[0].get_text()
    mc_mean = float(text.split("Monte Carlo")[1].split("mean")[1].split("±")[0])
    se = np.sqrt(panel.result.cov[0, 0] / 4000)
    assert abs(mc_mean - panel.result.mean[0]) < 5 * se
