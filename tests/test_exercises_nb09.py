"""The checkers of notebook 09 accept the right answers and reject wrong ones."""

import numpy as np

from pegtutor.costs import figure_3_3_cost
from pegtutor.exercises import is_correct
from pegtutor.scene import obstacle_scene


def test_optimum_moves():
    xs = np.linspace(-4, 4, 8001)
    best = xs[np.argmin(figure_3_3_cost()(xs[:, None]))]
    assert is_correct("09.optimum-moves", best)
    assert not is_correct("09.optimum-moves", 0.0)  # the goal itself


def test_collision_probability_against_monte_carlo():
    """Independent check: sample the block's centre and ask the scene."""
    rng = np.random.default_rng(0)
    p = np.array([0.45, 0.7]) + 0.03 * rng.standard_normal((400_000, 2))
    wall = obstacle_scene().walls[0]
    mc = wall.overlaps_box(p, 0.025).mean()
    assert is_correct("09.collision-probability", mc)
    assert not is_correct("09.collision-probability", 0.0)
    assert not is_correct("09.collision-probability", 1.5)
