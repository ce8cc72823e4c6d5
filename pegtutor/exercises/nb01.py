"""Checkers for the exercises of ``01_mdps_and_bellman.ipynb``."""

from __future__ import annotations

import numpy as np

from pegtutor.exercises import exercise
from pegtutor.exercises.diagnose import across_cases, compare, later_pairs
from pegtutor.exercises.guard import call_on
from pegtutor.grid import PegGridEnv
from pegtutor.mdp import bellman_sweep, policy_evaluation, random_mdp, value_iteration_history


@exercise(
    "01.start-value",
    hint="with reward -1 per step the return of a d-step path is -(1 + g + ... + g**(d-1)); "
    "d is env.optimal_length.",
    kind="compute",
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
    kind="compute",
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


def _gauss_seidel(P, R, gamma, V):
    V = np.array(V, dtype=float)
    for s in range(len(V)):
        V[s] = (R[s] + gamma * P[s] @ V).max()
    return V


# Typical wrong sweeps, each with what to tell the learner (tried before the generic diagnosis).
_WRONG_SWEEPS = (
    (
        lambda P, R, g, V: (R + g * V[:, None]).max(axis=1),
        "you weighted V by the current state s; the future is V of the next state s', "
        "summed over s' with P[s, a, s'].",
    ),
    (
        lambda P, R, g, V: (R + P @ V).max(axis=1),
        "the future is not discounted: multiply sum_s' P[s, a, s'] V[s'] by gamma.",
    ),
    (
        lambda P, R, g, V: (R + g * P @ V).mean(axis=1),
        "you averaged over the actions (one step of the random policy's evaluation); "
        "Eq 3-3 takes the best action, the max over a.",
    ),
    (
        lambda P, R, g, V: (R + g * P @ V).min(axis=1),
        "you took the worst action (min); Eq 3-3 takes the max over a.",
    ),
    (
        lambda P, R, g, V: R.max(axis=1) + g * (P @ V).max(axis=1),
        "you maximised the reward and the future separately; the max is over their sum, "
        "for one and the same action.",
    ),
    (
        lambda P, R, g, V: (R + g * np.einsum("tas,t->sa", P, V)).max(axis=1),
        "you read P[s', a, s] for the probability of s -> s'; P[s, a, s'] is indexed "
        "(from, action, to).",
    ),
    (
        _gauss_seidel,
        "you updated V in place while sweeping, so later states saw new values; a sweep "
        "computes every V_new[s] from the old V (then returns the new array).",
    ),
)


# The sizes a sweep is tried on: random MDPs of two sizes, the notebook's 15 x 15 grid
# (S = 225, A = 4) and a smaller grid; a loop hard-coded to one of them fails on the others.
SWEEP_SIZES = ((3, 2), (9, 3))
NOTEBOOK_GRID = 15


def _sweep_cases(rng: np.random.Generator):
    for k, (S, A) in enumerate(SWEEP_SIZES):
        gamma = float(rng.uniform(0.5, 0.95))
        mdp = random_mdp(S, A, gamma=gamma, seed=int(rng.integers(2**31)))
        V = rng.normal(0.0, 3.0, size=S)
        yield (
            f"a random MDP with S = {S}, A = {A}, gamma = {gamma:.3f} (case {k + 1})",
            (mdp.P, mdp.R, gamma, V),
        )
    for size in (NOTEBOOK_GRID, int(rng.integers(5, 8))):
        grid = PegGridEnv(size).to_mdp(0.9)
        V = rng.normal(-5.0, 2.0, size=grid.n_states)
        yield (
            f"PegGridEnv({size}) (S = {grid.n_states}, A = {grid.n_actions}) with gamma = 0.9 "
            "and a random V",
            (grid.P, grid.R, 0.9, V),
        )


@exercise(
    "01.sweep",
    hint="Q = R + gamma * P @ V is the look-ahead (S, A) of Eq 3-4 with V in place of V^pi; "
    "a sweep keeps its best action in every state: Q.max(axis=1).",
    kind="implement",
    reference="pegtutor.mdp.bellman_sweep",
    refuses=(
        "pegtutor.mdp.bellman_sweep",
        "pegtutor.mdp.bellman_backup",
        "pegtutor.mdp.value_iteration",
        "pegtutor.mdp.value_iteration_history",
    ),
)
def _sweep(answer: object, rng: np.random.Generator) -> tuple[bool, str]:
    if not callable(answer):
        raise TypeError("give the function vi_sweep(P, R, gamma, V) itself")
    cases = list(_sweep_cases(rng))
    for k, (description, (P, R, g, V)) in enumerate(cases):
        got = call_on(answer, (P, R, g, V), description)
        want = bellman_sweep(P, R, g, V)
        got_arr = np.asarray(got, dtype=float) if got is not None else None
        if got_arr is None:
            return False, f"On {description}: your function returned None; return V_new (S,)."
        if got_arr.shape == R.shape:
            return False, (
                f"on {description}: you returned the (S, A) look-ahead; a sweep returns "
                "V_new (S,), the max over actions of it."
            )
        if got_arr.shape == want.shape and not np.allclose(got_arr, want, atol=1e-9):
            for wrong, message in _WRONG_SWEEPS:
                if np.allclose(got_arr, wrong(P, R, g, V), atol=1e-9):
                    return False, f"On {description}: {message}"
        problem = compare(got_arr, want, "V_new")
        if problem:
            later = later_pairs(answer, bellman_sweep, cases[k + 1 :], "V_new")
            pattern = across_cases([(got_arr, want), *later], "V_new")
            return False, f"On {description}: {problem}" + (f" And {pattern}" if pattern else "")
    return True, (
        "That is one sweep of value iteration (Eq 3-3 as an update); the cell below "
        "iterates it on the grid."
    )


@exercise(
    "01.iterations-to-start",
    hint="V_k(s) is the best return within k steps; value_iteration_history(mdp, 80) gives "
    "V_0..V_80 as rows: find the first k from which V_k[env.start_state] no longer changes.",
    kind="concept",
)
def _iterations(answer: object) -> tuple[bool, str]:
    if int(answer) != answer:
        raise TypeError("give a whole number of iterations")
    env = PegGridEnv(25)
    mdp = env.to_mdp(0.9)
    v = value_iteration_history(mdp, 80)[:, env.start_state]
    right = next(k for k in range(81) if np.all(v[k:] == v[k]))
    if int(answer) == right:
        return True, (
            f"{right} iterations, the length of the shortest path: V_k(s) is the best return "
            "over k steps, so news of the goal travels one cell per iteration."
        )
    if int(answer) == 15:
        return False, "15 is the 15 x 15 grid of the notebook; this question is about 25 x 25."
    return False, f"V_k(start) still changes after iteration {int(answer)}, or settled earlier."
