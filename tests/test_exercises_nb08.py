"""The checkers of notebook 08 accept the right answers and reject wrong ones."""

import numpy as np

from pegtutor.exercises import is_correct
from pegtutor.exercises.nb08 import A, S


def test_command_covariance():
    assert is_correct("08.command-covariance", A @ S @ A.T)
    assert not is_correct("08.command-covariance", A @ A.T)
    assert not is_correct("08.command-covariance", np.eye(3))


def test_spread_that_explores():
    assert is_correct("08.spread-that-explores", 0.3)
    assert not is_correct("08.spread-that-explores", 0.01)
    assert not is_correct("08.spread-that-explores", 0.5)


def test_gradient_rule():
    assert is_correct(
        "08.gradient-rule",
        lambda gm, gS, dm, dS: gm @ dm + np.einsum("ij,ijp->p", gS, dS),
    )
    assert not is_correct("08.gradient-rule", lambda gm, gS, dm, dS: gm @ dm)
    assert not is_correct("08.gradient-rule", 3.0)
    assert not is_correct("08.gradient-rule", lambda gm, gS, dm, dS: None)


def test_pit_reach():
    from pegtutor.puck import PitEnv

    env = PitEnv()
    xs = np.linspace(0.001, 0.3, 30_000)  # an independent grid search for the first crossing
    first = xs[np.argmax(env.potential(xs) - env.potential(0.0) > env.u_max * xs)]
    assert is_correct("08.pit-reach", first)
    assert is_correct("08.pit-reach", round(first, 2))
    assert not is_correct("08.pit-reach", 0.444)
    assert not is_correct("08.pit-reach", 0.2)
