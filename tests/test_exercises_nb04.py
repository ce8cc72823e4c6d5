"""The checkers of notebook 04: right answers accepted, wrong ones rejected with their diagnosis."""

import numpy as np
import pytest

from pegtutor.exercises import _verdict, is_correct
from pegtutor.grid import PegGridEnv, greedy_path
from pegtutor.guidance import demo_paths, initial_q, potential, q0_from_potential, shaping_reward
from pegtutor.qlearning import q_learning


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
    # asked on 30 x 30 (the notebook prints 20 x 20's 23 steps)
    assert not is_correct("04.model-greedy", 23)
    env = PegGridEnv(30)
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


# ---- 04.shaping-reward (build it) ----


def _by_hand(Phi, gamma, s, s_next, terminated):
    """F written from the definition, independently of pegtutor.guidance."""
    next_potential = 0.0 if terminated else Phi[s_next]
    return gamma * next_potential - Phi[s]


def test_shaping_reward_reference_by_hand():
    Phi = np.array([-3.0, -2.0, -7.0])
    assert shaping_reward(Phi, 0.9, 0, 1, False) == pytest.approx(0.9 * -2.0 + 3.0)
    assert shaping_reward(Phi, 0.9, 0, 2, True) == pytest.approx(3.0)  # Phi(goal) ignored


def test_shaping_reward_refuses_the_reference_and_accepts_an_independent_version():
    for seed in range(3):
        assert not is_correct("04.shaping-reward", shaping_reward, seed=seed)
        assert is_correct("04.shaping-reward", _by_hand, seed=seed)


@pytest.mark.parametrize(
    ("wrong", "diagnosis"),
    [
        (lambda Phi, g, s, s2, done: Phi[s] - (0.0 if done else g * Phi[s2]), "sign is flipped"),
        (lambda Phi, g, s, s2, done: (0.0 if done else Phi[s2]) - Phi[s], "gamma is missing"),
        (lambda Phi, g, s, s2, done: g * Phi[s2] - Phi[s], "terminal step you used Phi(s')"),
        (lambda Phi, g, s, s2, done: (0.0 if done else Phi[s2]) - g * Phi[s], "wrong potential"),
        (lambda Phi, g, s, s2, done: g * Phi[s] - (0.0 if done else Phi[s2]), "swapped s and s'"),
    ],
)
def test_shaping_reward_rejects_typical_mistakes_with_their_diagnosis(wrong, diagnosis):
    for seed in range(3):
        ok, message = _verdict("04.shaping-reward", wrong, np.random.default_rng(seed))
        assert ok is False
        assert diagnosis in message


def test_q_learning_shaped_by_the_learners_f_equals_starting_from_phi():
    """Wiewiora (2003): shaping with F from Q0 = 0 is Q-learning from Q0 = Phi, step for step."""
    env = PegGridEnv(20)
    phi = potential(env, demo_paths(env, "poor"), 0.99)
    from_phi = q_learning(env, 40, 0.5, 0.99, 0.1, Q0=q0_from_potential(env, phi), seed=1)
    shaped = q_learning(
        env,
        40,
        0.5,
        0.99,
        0.1,
        shaping=lambda s, s2, done: _by_hand(phi, 0.99, s, s2, done),
        seed=1,
    )
    assert np.array_equal(shaped.lengths, from_phi.lengths)
    assert np.abs(from_phi.Q - (shaped.Q + phi[:, None])).max() < 1e-9
