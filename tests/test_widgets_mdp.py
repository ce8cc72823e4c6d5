"""The value-iteration explorer of notebook 01, driven by setting its controls."""

import matplotlib
import numpy as np
import pytest

from pegtutor.grid import PegGridEnv
from pegtutor.mdp import value_iteration_history
from pegtutor.widgets.mdp import MAX_ITER, ValueIterationExplorer, draw_value_iteration

matplotlib.use("Agg")


def test_stepping_shows_the_iterates_of_value_iteration():
    panel = ValueIterationExplorer(size=10, gamma=0.9)
    assert panel.n_draws == 1 and np.all(panel.info["V"] == 0)
    assert not panel.info["reaches_goal"]  # V_0 = 0 says nothing about where to go
    panel.step.click()
    assert panel.k.value == 1 and panel.n_draws == 2
    env = PegGridEnv(10)
    H = value_iteration_history(env.to_mdp(0.9), 12)
    assert np.allclose(panel.info["V"], H[1])
    panel.jump.click()
    assert panel.k.value == 11 and np.allclose(panel.info["V"], H[11])
    # after as many iterations as the shortest path is long, the greedy path is optimal
    panel.k.value = env.optimal_length
    assert panel.info["reaches_goal"]
    assert "reaches the goal in 10 steps" in panel.figure.axes[0].get_title()
    panel.figure.canvas.draw()  # renders every text (mathtext errors show up only here)


def test_gamma_and_slip_change_the_values():
    panel = ValueIterationExplorer(size=10, gamma=0.9, k=60)
    start = PegGridEnv(10).start_state
    v0 = panel.info["V"][start]
    panel.slip.value = 0.4
    v_slip = panel.info["V"][start]
    panel.gamma.value = 0.6
    v_short = panel.info["V"][start]
    assert v_slip < v0 < 0 and v_short > v_slip  # slipping costs; a short horizon costs less
    panel.k.value = MAX_ITER
    panel.jump.click()
    assert panel.k.value == MAX_ITER


def test_bad_iteration_is_refused():
    with pytest.raises(ValueError, match="iteration"):
        draw_value_iteration(10, 0.9, 0.0, MAX_ITER + 1)
