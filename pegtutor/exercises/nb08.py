"""Checkers for the exercises of ``08_pilco.ipynb``."""

from __future__ import annotations

import numpy as np

from pegtutor.costs import SaturatingCost
from pegtutor.exercises import exercise

A = np.array([[-1.0, 0.0, -0.5, 0.0], [0.0, -1.0, 0.0, -0.5]])
S = np.diag([0.01, 0.02, 0.03, 0.04])


@exercise(
    "08.command-covariance",
    hint="for u = A x + b and x ~ N(m, S), Cov[u] = A S A^T (Eq 3-11); b does not matter.",
)
def _command_covariance(answer: object) -> tuple[bool, str]:
    a = np.asarray(answer, dtype=float)
    right = A @ S @ A.T
    if a.shape != (2, 2):
        raise ValueError(f"Cov[u] is a 2 x 2 matrix, got shape {a.shape}")
    if np.allclose(a, right, atol=1e-9):
        return True, "Cov[u] = A S A^T: the command is as uncertain as the state it reads."
    if np.allclose(a, A @ A.T, atol=1e-9):
        return False, "that is A A^T: the state's covariance S is missing."
    return False, "not A S A^T."


@exercise(
    "08.spread-that-explores",
    hint="compare SaturatingCost([0.0], 0.25).expected([0.6], [[s**2]]).mean for the spreads.",
)
def _spread(answer: object) -> tuple[bool, str]:
    spreads = (0.01, 0.1, 0.3)
    cost = SaturatingCost([0.0], 0.25)
    values = [cost.expected(np.array([0.6]), np.array([[s**2]])).mean for s in spreads]
    right = spreads[int(np.argmin(values))]
    value = float(answer)
    if value not in spreads:
        raise ValueError(f"pick one of {spreads}")
    if value == right:
        return True, (
            f"Far from the target the widest distribution is cheapest (E[c] = {min(values):.3f}): "
            "some of its mass reaches the target, so uncertainty there is worth exploring."
        )
    return False, f"E[c] with s = {value} is {values[spreads.index(value)]:.3f}, not the lowest."


@exercise(
    "08.gradient-rule",
    hint="dE/dpsi = dE/dm dm/dpsi + sum_ij dE/dS_ij dS_ij/dpsi: a dot product plus a double sum.",
)
def _gradient_rule(answer: object) -> tuple[bool, str]:
    rng = np.random.default_rng(8)
    dE_dm, dm = rng.normal(size=4), rng.normal(size=(4, 3))
    G = rng.normal(size=(4, 4))
    dE_dS = (G + G.T) / 2
    dS = rng.normal(size=(4, 4, 3))
    dS = (dS + dS.transpose(1, 0, 2)) / 2
    right = dE_dm @ dm + np.einsum("ij,ijp->p", dE_dS, dS)
    if not callable(answer):
        raise TypeError("give a function chain(dE_dm, dE_dS, dm, dS) returning dE/dpsi")
    result = answer(dE_dm, dE_dS, dm, dS)
    if result is None:
        return False, "your function returns None: fill in its formula."
    got = np.asarray(result, dtype=float)
    if got.shape == right.shape and np.allclose(got, right):
        return True, "That is Eq 3-19, the sum over t of which is dJ/dpsi."
    return False, "the result differs from dE/dm dm/dpsi + sum_ij dE/dS_ij dS_ij/dpsi."


def _pit_reach() -> float:
    """The first x > 0 where the pit's potential rise equals u_max x (a position-only policy
    can never get past it from rest at the bottom)."""
    from scipy.optimize import brentq

    from pegtutor.puck import PitEnv

    env = PitEnv()

    def gap(x):
        return float(env.potential(x) - env.potential(0.0)) - env.u_max * x

    return float(brentq(gap, 0.01, env.pit_width))


@exercise(
    "08.pit-reach",
    hint="with env = PitEnv(), find the first x > 0 where env.potential(x) - env.potential(0) "
    "equals env.u_max * x (scipy.optimize.brentq between 0.01 and 0.15, or a fine grid).",
)
def _pit(answer: object) -> tuple[bool, str]:
    value = float(answer)
    right = _pit_reach()
    if abs(value - right) <= 0.01:
        return True, (
            f"x = {right:.3f} m: beyond it the wall rises faster than any position-only push can "
            "pay for, so the puck must bring momentum (a velocity feedback) to get out."
        )
    if abs(value - 0.444) <= 0.01:
        return False, "that is where the potential falls back below the line: the first crossing."
    return False, f"at x = {value} the potential rise and u_max x do not meet."
