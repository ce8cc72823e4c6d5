"""Tests of pegtutor.systems: transitions are the environment's dynamics, data are seeded."""

from __future__ import annotations

import numpy as np
import pytest

from pegtutor.puck import PuckEnv
from pegtutor.systems import random_transitions, toy_function, toy_regression


def test_transitions_are_the_dynamics_of_the_environment():
    env = PuckEnv(noise_std=0.0)
    X, Y = random_transitions(env, n_episodes=3, episode_length=10, seed=0, smooth=0.5)
    assert X.shape == (30, 6) and Y.shape == (30, 4)
    for x, dx in zip(X, Y, strict=True):
        np.testing.assert_allclose(env.dynamics(x[:4], x[4:]) - x[:4], dx, atol=1e-12)
    # consecutive rows of an episode chain: x_t = x_{t-1} + Delta_t
    np.testing.assert_allclose(X[1:10, :4], X[:9, :4] + Y[:9], atol=1e-12)
    assert np.all(np.abs(X[:, 4:]) <= env.u_max)


def test_transitions_and_toy_data_are_seeded():
    a = random_transitions(PuckEnv(), 2, 5, seed=3)
    b = random_transitions(PuckEnv(), 2, 5, seed=3)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    X, Y = toy_regression(50, noise_std=0.0, seed=1)
    np.testing.assert_allclose(Y[:, 0], toy_function(X[:, 0]))
    assert np.all(np.diff(X[:, 0]) >= 0)


def test_bad_arguments_raise():
    with pytest.raises(ValueError):
        random_transitions(PuckEnv(), 0, 5)
    with pytest.raises(ValueError):
        random_transitions(PuckEnv(), 1, 5, smooth=1.0)
    with pytest.raises(ValueError):
        toy_regression(0)
