"""Checkers for the exercises of ``01_mdps_and_bellman.ipynb``."""

from __future__ import annotations

import numpy as np

from pegtutor.exercises import exercise
from pegtutor.grid import PegGridEnv
from pegtutor.mdp import bellman_backup, policy_evaluation, random_mdp, value_iteration_history


@exercise(
    "01.start-value",
    hint="with reward -1 per step the return of a d-step path is -(1 + g + ... + g**(d-1)); "
    "d is env.optimal_length.",
)
def _start_value(answer: object) -> tuple[bool, str]:
    env = PegGridEnv(10)
    d, g = env.optimal_length, 0.9
    right = -(1 - g**d) / (1 - g)
    if abs(float(answer) - right) <= 1e-6:
        return True, f"V*(start) = -(1 - 0.9^{d}) / (1 - 0.9) = {right:.4f}."
    return False, f"{float(answer):.4f} is not V*(start) on the 10 x 10 grid with gamma = 0.9."


@exercise(
    "01.random-policy",
    hint="a stochastic policy is an (S, A) array of probabilities: np.full((S, A), 0.25); "
    "then policy_evaluation(mdp, pi)[env.start_state].",
)
def _random_policy(answer: object) -> tuple[bool, str]:
    env = PegGridEnv(10)
    mdp = env.to_mdp(0.9)
    pi = np.full((mdp.n_states, mdp.n_actions), 1 / mdp.n_actions)
    right = float(policy_evaluation(mdp, pi)[env.start_state])
    if abs(float(answer) - right) <= 1e-6:
        return True, (
            f"The random walk is worth {right:.3f} at the start, close to the worst possible "
            f"{-1 / (1 - 0.9):.0f}: it almost never finds the hole within the horizon that "
            "gamma = 0.9 cares about."
        )
    return False, f"{float(answer):.4f} is not the random policy's value at the start."


@exercise(
    "01.bellman-backup",
    hint="Q[s, a] = R[s, a] + gamma * sum over s' of P[s, a, s'] * V[s']: with numpy, "
    "R + gamma * (P @ V).",
)
def _backup(answer: object) -> tuple[bool, str]:
    if not callable(answer):
        raise TypeError("give a function backup(P, R, gamma, V) -> Q")
    for seed in range(3):
        mdp = random_mdp(6, 3, gamma=0.8, seed=seed)
        V = np.random.default_rng(seed).normal(size=6)
        got = np.asarray(answer(mdp.P, mdp.R, mdp.gamma, V), dtype=float)
        want = bellman_backup(mdp, V)
        if got.shape != want.shape:
            return False, f"your function returned shape {got.shape}; Q has shape {want.shape}."
        if not np.allclose(got, want, atol=1e-10):
            wrong = mdp.R + mdp.gamma * np.einsum("sat,s->sa", mdp.P, V)
            if np.allclose(got, wrong):
                return False, "you weighted V by the current state s; it is V of the next state s'."
            return False, "your Q differs from R + gamma * P V on a random MDP."
    return True, "That is the look-ahead inside the max of Eq (3-3) and (3-4)."


@exercise(
    "01.iterations-to-start",
    hint="value_iteration_history(mdp, 40) gives V_0..V_40 as rows; find the first k from which "
    "the start's value V_k[env.start_state] no longer changes.",
)
def _iterations(answer: object) -> tuple[bool, str]:
    if int(answer) != answer:
        raise TypeError("give a whole number of iterations")
    env = PegGridEnv(15)
    mdp = env.to_mdp(0.95)
    v = value_iteration_history(mdp, 60)[:, env.start_state]
    right = next(k for k in range(61) if np.all(v[k:] == v[k]))
    if int(answer) == right:
        return True, (
            f"{right} iterations, the length of the shortest path: V_k(s) is the best return "
            "over k steps, so news of the goal travels one cell per iteration."
        )
    return False, f"V_k(start) still changes after iteration {int(answer)}, or settled earlier."
