"""The checkers of notebook 04, each with a right and a wrong answer."""

from pegtutor.exercises import is_correct
from pegtutor.grid import PegGridEnv, greedy_path
from pegtutor.guidance import demo_paths, initial_q


def test_phi_on_path_and_walk_then_follow():
    assert is_correct("04.phi-on-path", -2.71)
    assert not is_correct("04.phi-on-path", -3)
    assert is_correct("04.walk-then-follow", -(1 - 0.9**6) / 0.1)
    assert not is_correct("04.walk-then-follow", -(1 - 0.9**4) / 0.1)
    assert not is_correct("04.walk-then-follow", -6)


def test_telescoping():
    assert is_correct("04.telescoping", 12.5)
    assert not is_correct("04.telescoping", -12.5)
    assert not is_correct("04.telescoping", "nan")


def test_model_greedy():
    env = PegGridEnv(20)
    (path,) = demo_paths(env, "poor")
    steps = len(greedy_path(env, initial_q(env, "model", path))) - 1
    assert env.optimal_length <= steps < len(path) - 1  # it shortcuts the poor demo
    assert is_correct("04.model-greedy", steps)
    assert not is_correct("04.model-greedy", len(path) - 1)
    assert not is_correct("04.model-greedy", 2.5)


def test_shaped_step():
    assert is_correct("04.shaped-step", 0)
    assert is_correct("04.shaped-step", 0.0)
    assert not is_correct("04.shaped-step", 1)  # F alone
    assert not is_correct("04.shaped-step", -1)  # r alone
    assert not is_correct("04.shaped-step", "nan")
