"""The puck: a Gymnasium environment whose dynamics we can solve by hand."""

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from pegtutor.puck import PuckEnv


def test_passes_the_gymnasium_checker():
    check_env(PuckEnv().unwrapped, skip_render_check=True)


def test_dynamics_match_the_exact_solution():
    """Constant force, viscous friction: v(t) = u/c + (v0 - u/c) e^{-ct/m}, p by integration."""
    env = PuckEnv(mass=0.5, damping=1.0, substeps=2000, dt=0.3)
    u, c, m, t = np.array([0.8, -0.4]), 1.0, 0.5, 0.3
    v0 = np.array([0.1, 0.2])
    x = env.dynamics(np.array([0.2, 0.7, *v0]), u)
    vinf = u / c
    k = c / m
    v = vinf + (v0 - vinf) * np.exp(-k * t)
    p = np.array([0.2, 0.7]) + vinf * t + (v0 - vinf) * (1 - np.exp(-k * t)) / k
    np.testing.assert_allclose(x, np.concatenate([p, v]), atol=1e-4)


def test_force_is_clipped_and_start_is_fixed():
    env = PuckEnv(u_max=1.0, noise_std=0.0)
    a = env.dynamics(env.reset(seed=0)[0], np.array([5.0, -5.0]))
    b = env.dynamics(env.reset(seed=1)[0], np.array([1.0, -1.0]))
    np.testing.assert_allclose(a, b)
    np.testing.assert_allclose(env.reset(seed=3)[0], [*env.start, 0, 0])


def test_same_seed_same_episode_and_truncation():
    def episode(seed):
        env = PuckEnv(max_steps=5)
        env.reset(seed=seed)
        out = []
        for _ in range(5):
            obs, _, _, trunc, _ = env.step(np.array([0.3, 0.1]))
            out.append(obs)
        return np.array(out), trunc

    a, trunc = episode(4)
    b, _ = episode(4)
    c, _ = episode(5)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c) and trunc


def test_success_and_bad_input():
    env = PuckEnv(start=(0.5, 0.5), target=(0.51, 0.5), noise_std=0.0)
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.zeros(2))
    assert info["success"] and reward > -0.01
    with pytest.raises(ValueError, match="action"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="mass"):
        PuckEnv(mass=0)
