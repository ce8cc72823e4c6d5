"""The checkers of notebook 01: right answers accepted, wrong ones rejected with their diagnosis."""

import numpy as np
import pytest

from pegtutor.exercises import _verdict, is_correct
from pegtutor.grid import PegGridEnv
from pegtutor.mdp import bellman_sweep, policy_evaluation, value_iteration, value_iteration_history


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


def _message(key, answer, seed=0):
    ok, message = _verdict(key, answer, np.random.default_rng(seed))
    return ok, message


def _loop_sweep(P, R, gamma, V):
    """An independent sweep: explicit loops over s, a, s'."""
    S, A, _ = P.shape
    out = np.empty(S)
    for s in range(S):
        out[s] = max(R[s, a] + gamma * sum(P[s, a, t] * V[t] for t in range(S)) for a in range(A))
    return out


def test_sweep_refuses_the_reference_and_accepts_an_independent_loop():
    for seed in range(3):
        assert not is_correct("01.sweep", bellman_sweep, seed=seed)
        assert is_correct("01.sweep", _loop_sweep, seed=seed)
    assert is_correct("01.sweep", lambda P, R, g, V: np.max(R + g * P @ V, axis=1), seed=7)


@pytest.mark.parametrize(
    ("wrong", "diagnosis"),
    [
        (lambda P, R, g, V: (R + g * V[:, None]).max(axis=1), "current state"),
        (lambda P, R, g, V: (R + P @ V).max(axis=1), "not discounted"),
        (lambda P, R, g, V: (R + g * P @ V).mean(axis=1), "averaged over the actions"),
        (lambda P, R, g, V: (R + g * P @ V).min(axis=1), "worst action (min)"),
        (lambda P, R, g, V: R.max(axis=1) + g * (P @ V).max(axis=1), "separately"),
        (lambda P, R, g, V: (R + g * np.einsum("tas,t->sa", P, V)).max(axis=1), "P[s', a, s]"),
        (lambda P, R, g, V: R + g * P @ V, "(S, A) look-ahead"),
    ],
)
def test_sweep_rejects_typical_mistakes_with_their_diagnosis(wrong, diagnosis):
    ok, message = _message("01.sweep", wrong)
    assert ok is False
    assert diagnosis in message


def test_sweep_diagnoses_an_in_place_gauss_seidel_sweep():
    def in_place(P, R, g, V):
        for s in range(len(V)):
            V[s] = (R[s] + g * P[s] @ V).max()
        return V

    ok, message = _message("01.sweep", in_place)
    assert ok is False and "in place" in message


def test_sweep_stub_is_not_written_yet():
    def vi_sweep(P, R, gamma, V):
        raise NotImplementedError("write the body")

    ok, message = _message("01.sweep", vi_sweep)
    assert ok is None and "Not written yet" in message


def test_history_with_the_learners_sweep_reaches_value_iteration():
    mdp = PegGridEnv(10).to_mdp(0.9)
    V_star, _ = value_iteration(mdp)
    hist = value_iteration_history(mdp, 60, sweep=_loop_sweep)
    assert np.allclose(hist, value_iteration_history(mdp, 60))
    assert np.abs(hist[-1] - V_star).max() < 1e-9


def test_iterations_to_start():
    # asked on 25 x 25 (the notebook shows 15 x 15): the shortest path's length
    assert PegGridEnv(25).optimal_length == 25
    assert is_correct("01.iterations-to-start", PegGridEnv(25).optimal_length)
    assert not is_correct("01.iterations-to-start", 15)
    assert not is_correct("01.iterations-to-start", 24)
    assert not is_correct("01.iterations-to-start", 15.5)
