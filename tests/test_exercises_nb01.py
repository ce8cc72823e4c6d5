"""The checkers of notebook 01, each with a right and a wrong answer."""

import numpy as np

from pegtutor.exercises import is_correct
from pegtutor.grid import PegGridEnv
from pegtutor.mdp import policy_evaluation


def test_start_value():
    # 10 x 10 grid: the shortest path is 10 steps; -(1 - 0.9**10) / 0.1 by hand
    assert PegGridEnv(10).optimal_length == 10
    assert is_correct("01.start-value", -(1 - 0.9**10) / 0.1)
    assert not is_correct("01.start-value", -10.0)
    assert not is_correct("01.start-value", None)


def test_random_policy():
    env = PegGridEnv(10)
    v = policy_evaluation(env.to_mdp(0.9), np.full((100, 4), 0.25))[env.start_state]
    assert -10 < v < -9.9  # nearly the -1 / (1 - 0.9) of never arriving
    assert is_correct("01.random-policy", v)
    assert not is_correct("01.random-policy", -10.0)


def test_bellman_backup_function():
    assert is_correct("01.bellman-backup", lambda P, R, g, V: R + g * P @ V)
    assert not is_correct(
        "01.bellman-backup", lambda P, R, g, V: R + g * np.einsum("sat,s->sa", P, V)
    )
    assert not is_correct("01.bellman-backup", lambda P, R, g, V: R)
    assert not is_correct("01.bellman-backup", 3.0)


def test_iterations_to_start():
    assert is_correct("01.iterations-to-start", PegGridEnv(15).optimal_length)
    assert not is_correct("01.iterations-to-start", 14)
    assert not is_correct("01.iterations-to-start", 15.5)
