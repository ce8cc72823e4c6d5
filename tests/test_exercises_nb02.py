"""The checkers of notebook 02, each with a right and a wrong answer."""

from pegtutor.exercises import is_correct
from pegtutor.grid import PegGridEnv
from pegtutor.qlearning import q_learning


def test_update_and_terminal_update():
    # y = -1 + 0.9 * -2 = -2.8; Q = -3 + 0.5 * (-2.8 + 3) = -2.9
    assert is_correct("02.update", -2.9)
    assert not is_correct("02.update", -2.8)
    # terminal: y = -1; Q = -3 + 0.5 * 2 = -2
    assert is_correct("02.terminal-update", -2.0)
    assert not is_correct("02.terminal-update", -3 + 0.5 * (-1 + 0.9 * 5 + 3))


def test_greedy_probability_and_optimism():
    assert is_correct("02.greedy-probability", 0.85)
    assert not is_correct("02.greedy-probability", 0.8)
    assert is_correct("02.optimism", -1)
    assert not is_correct("02.optimism", 0)
    assert not is_correct("02.optimism", "nan")


def test_converged_at():
    res = q_learning(PegGridEnv(10), 400, alpha=0.5, gamma=0.99, epsilon=0.1, seed=0)
    assert res.converged_at is not None
    assert is_correct("02.converged-at", res.converged_at)
    assert not is_correct("02.converged-at", res.converged_at - 1)
