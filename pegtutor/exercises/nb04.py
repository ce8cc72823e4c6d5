"""Checkers for the exercises of ``04_guided_q_learning.ipynb``."""

from __future__ import annotations

import numpy as np

from pegtutor.exercises import exercise
from pegtutor.exercises.diagnose import across_cases, compare, later_pairs
from pegtutor.exercises.guard import call_on
from pegtutor.guidance import shaping_reward


def _number(answer: object) -> float:
    value = float(answer)
    if value != value:
        raise ValueError("NaN is not an answer")
    return value


def _ret(steps: int, gamma: float) -> float:
    return -(1 - gamma**steps) / (1 - gamma)


@exercise(
    "04.phi-on-path",
    hint="on the path, Phi is the discounted return of the steps that are left: "
    "-1 - gamma - gamma**2 for three steps.",
    kind="compute",
)
def _phi_on_path(answer: object) -> tuple[bool, str]:
    right = _ret(3, 0.9)
    value = _number(answer)
    if abs(value - right) <= 1e-6:
        return True, f"Phi = -(1 + 0.9 + 0.81) = {right:.2f}."
    if abs(value + 3) <= 1e-9:
        return False, "that is the undiscounted return; each later step counts gamma times less."
    return False, f"{value} is not the discounted return of three steps of -1."


@exercise(
    "04.walk-then-follow",
    hint="count all the steps, the walk to the path and the path after it: L = 2 + 4; then "
    "Phi = -(1 - gamma**L) / (1 - gamma).",
    kind="compute",
)
def _walk_then_follow(answer: object) -> tuple[bool, str]:
    right = _ret(6, 0.9)
    value = _number(answer)
    if abs(value - right) <= 1e-6:
        return True, f"Six steps in all: Phi = -(1 - 0.9**6) / 0.1 = {right:.3f}."
    if abs(value - _ret(4, 0.9)) <= 1e-6:
        return False, "that counts only the path; the two steps of walking to it cost too."
    if abs(value + 6) <= 1e-9:
        return False, "six steps is right, but discount them."
    return False, f"{value} is not the return of walking two steps and following four."


@exercise(
    "04.telescoping",
    hint="write out F_0 + gamma F_1 + gamma**2 F_2 + ... with F_t = gamma Phi(s_t+1) - Phi(s_t): "
    "neighbouring terms cancel.",
    kind="concept",
)
def _telescoping(answer: object) -> tuple[bool, str]:
    value = _number(answer)
    if abs(value - 12.5) <= 1e-9:
        return True, (
            "The sum telescopes to gamma**T Phi(goal) - Phi(start) = 0 - (-12.5): the same for "
            "every episode, so shaping shifts every return from the start by one constant and "
            "cannot change which policy is best."
        )
    if abs(value + 12.5) <= 1e-9:
        return False, "check the sign: the sum is Phi(end) - Phi(start), and Phi(goal) = 0."
    return False, f"{value} is not the discounted sum of the shaping rewards."


@exercise(
    "04.shaped-step",
    hint="the shaped reward is r + F with F = gamma Phi(s') - Phi(s) (G4); along the demo, "
    "Phi(s) = -1 + gamma Phi(s') (G1).",
    kind="concept",
)
def _shaped_step(answer: object) -> tuple[bool, str]:
    value = _number(answer)
    if abs(value) <= 1e-9:
        return True, (
            "r + F = -1 + gamma Phi(s') - (-1 + gamma Phi(s')) = 0: following the demo costs nothing "
            "in the shaped problem, whatever gamma and however far the hole."
        )
    if abs(value - 1) <= 1e-9:
        return False, "that is the bonus F alone; add the step's own reward r = -1."
    if abs(value + 1) <= 1e-9:
        return False, "that is the reward r alone; add the bonus F = gamma Phi(s') - Phi(s)."
    return False, f"{value} is not r + F for a step along the demo."


@exercise(
    "04.model-greedy",
    hint="env = PegGridEnv(30); paths = demo_paths(env, 'poor'); "
    "Q0 = initial_q(env, 'model', paths); len(greedy_path(env, Q0)) - 1",
    kind="compute",
)
def _model_greedy(answer: object) -> tuple[bool, str]:
    from pegtutor.grid import PegGridEnv, greedy_path
    from pegtutor.guidance import demo_paths, initial_q

    if int(answer) != answer:
        raise TypeError("give a whole number of steps")
    env = PegGridEnv(30)
    (path,) = demo_paths(env, "poor")
    right = len(greedy_path(env, initial_q(env, "model", [path]))) - 1
    if int(answer) == right:
        return True, (
            f"{right} steps, against the demo's {len(path) - 1} (shortest {env.optimal_length}): "
            "the greedy path leaves the demo wherever walking to a later part of it is shorter."
        )
    if int(answer) == 23:
        return False, "23 is the 20 x 20 grid of the notebook; this question is about 30 x 30."
    if int(answer) == len(path) - 1:
        return (
            False,
            "that is the demo's own length; the greedy path of r + gamma Phi(s') is shorter.",
        )
    return False, f"{int(answer)} is not the number of steps of that greedy path."


_WRONG_SHAPING = (
    (
        lambda Phi, g, s, s2, done: Phi[s] - (0.0 if done else g * Phi[s2]),
        "the sign is flipped: F = gamma Phi(s') - Phi(s) rewards moving up the potential.",
    ),
    (
        lambda Phi, g, s, s2, done: (0.0 if done else Phi[s2]) - Phi[s],
        "gamma is missing: F = gamma Phi(s') - Phi(s); without the discount the shaped "
        "returns no longer telescope to -Phi(s_0).",
    ),
    (
        lambda Phi, g, s, s2, done: g * Phi[s2] - Phi[s],
        "at a terminal step you used Phi(s'); after the goal there is no future, so its "
        "potential counts as 0 and F = -Phi(s).",
    ),
    (
        lambda Phi, g, s, s2, done: (0.0 if done else Phi[s2]) - g * Phi[s],
        "gamma multiplies the wrong potential: it discounts the next state's, gamma Phi(s').",
    ),
    (
        lambda Phi, g, s, s2, done: g * Phi[s] - (0.0 if done else Phi[s2]),
        "you swapped s and s': F = gamma Phi(s') - Phi(s).",
    ),
)


# Numbers of states the potential is tried on: the notebook's 20 x 20 grid and two others.
SHAPING_SIZES = (400, 7, 31)


def _shaping_cases(rng: np.random.Generator):
    gamma = float(rng.uniform(0.6, 0.99))
    for k, what in enumerate(
        (
            "an ordinary step",
            "a step into a terminal state",
            "another ordinary step",
            "a step that stays in the same cell",
            "another step into a terminal state",
            "a last ordinary step",
        )
    ):
        S = SHAPING_SIZES[k % len(SHAPING_SIZES)]
        Phi = rng.normal(-5.0, 3.0, size=S)  # the terminal state's potential need not be 0 here
        s, s2 = (int(v) for v in rng.choice(S, size=2, replace=False))
        if what.startswith("a step that stays"):
            s2 = s
        done = "terminal" in what
        yield (
            f"{what} (s={s}, s'={s2}, terminated={done}, gamma={gamma:.3f}, Phi of S = {S} states)",
            (Phi, gamma, s, s2, done),
        )


@exercise(
    "04.shaping-reward",
    hint="F = gamma * Phi[s_next] - Phi[s], with gamma * Phi[s_next] replaced by 0 when the "
    "step is terminal.",
    kind="implement",
    reference="pegtutor.guidance.shaping_reward",
    refuses=("pegtutor.guidance.shaping_reward",),
)
def _shaping_reward(answer: object, rng: np.random.Generator) -> tuple[bool, str]:
    if not callable(answer):
        raise TypeError("give the function shaping_bonus itself")
    cases = list(_shaping_cases(rng))
    for k, (description, (Phi, g, s, s2, done)) in enumerate(cases):
        got = call_on(answer, (Phi, g, s, s2, done), description)
        want = shaping_reward(Phi, g, s, s2, done)
        try:
            value = float(got)
        except (TypeError, ValueError):
            return False, f"On {description}: return one number F, got {type(got).__name__}."
        if abs(value - want) > 1e-9:
            for wrong, message in _WRONG_SHAPING:
                if abs(value - wrong(Phi, g, s, s2, done)) <= 1e-9:
                    return False, f"On {description}: {message}"
        problem = compare(value, want, "F")
        if problem:
            later = later_pairs(answer, shaping_reward, cases[k + 1 :], "F")
            pattern = across_cases([(value, want), *later], "F")
            return False, f"On {description}: {problem}" + (f" And {pattern}" if pattern else "")
    return True, (
        "That is the potential-based shaping reward; the cell below lets Q-learning learn "
        "with it and checks Wiewiora's equivalence with your F."
    )
