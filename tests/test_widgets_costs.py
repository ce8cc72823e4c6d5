"""The live Fig 3-3 of notebook 09, driven by setting its sliders."""

import matplotlib
import numpy as np
import pytest

from pegtutor.costs import figure_3_3_cost
from pegtutor.widgets.costs import ConstrainedCostPanel

matplotlib.use("Agg")


def argmin_of(panel) -> float:
    ax = panel.figure.axes[0]
    total = next(line for line in ax.lines if line.get_linewidth() == 2)
    x, y = total.get_data()
    return float(x[np.argmin(y)])


def test_penalty_next_to_the_goal_pushes_the_optimum_away():
    panel = ConstrainedCostPanel()
    panel.iota.value = 0.0  # no penalty: the optimum is the goal
    assert argmin_of(panel) == pytest.approx(0.0, abs=0.02)
    panel.iota.value = 2.0
    assert argmin_of(panel) < -0.1  # penalty 1 sits at +1: the optimum moves left
    panel.near.value = -1.0  # move that penalty to the other side
    assert argmin_of(panel) > 0.1
    assert panel.n_draws == 4


def test_the_solid_curve_is_eq_3_20():
    panel = ConstrainedCostPanel()
    panel.goal_width.value = 0.8
    ax = panel.figure.axes[0]
    total = next(line for line in ax.lines if line.get_linewidth() == 2)
    x, y = total.get_data()
    cost = figure_3_3_cost(0.0, 0.8, (-2.0, 1.0), 0.5, 1.0)
    np.testing.assert_allclose(y, cost(np.asarray(x)[:, None]))
