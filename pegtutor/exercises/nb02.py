"""Checkers for the exercises of ``02_q_learning.ipynb``."""

from __future__ import annotations

from pegtutor.exercises import exercise
from pegtutor.grid import PegGridEnv
from pegtutor.qlearning import q_learning


def _number(answer: object) -> float:
    value = float(answer)
    if value != value:
        raise ValueError("NaN is not an answer")
    return value


@exercise(
    "02.update",
    hint="first the target r + gamma * V(s') with V(s') = max_b Q(s', b) (Eq 3-6), then "
    "Q <- Q + alpha * (target - Q) (Eq 3-5).",
)
def _update(answer: object) -> tuple[bool, str]:
    q, r, gamma, alpha, best_next = -3.0, -1.0, 0.9, 0.5, -2.0
    target = r + gamma * best_next
    right = q + alpha * (target - q)
    value = _number(answer)
    if abs(value - right) <= 1e-9:
        return True, f"The target is {target:.1f}; half way from -3 towards it is {right:.2f}."
    if abs(value - target) <= 1e-9:
        return False, "that is the target; the update only moves alpha of the way towards it."
    return False, f"{value} is not the updated Q(s, a)."


@exercise(
    "02.terminal-update",
    hint="the next state is the goal, a terminal state: there is no future, so the target is "
    "just r, whatever the table holds for the goal.",
)
def _terminal(answer: object) -> tuple[bool, str]:
    q, r, alpha = -3.0, -1.0, 0.5
    right = q + alpha * (r - q)
    value = _number(answer)
    if abs(value - right) <= 1e-9:
        return True, f"Target -1, so Q moves from -3 to {right:.1f}; the table's 5 is ignored."
    if abs(value - (q + alpha * (r + 0.9 * 5.0 - q))) <= 1e-9:
        return False, "you bootstrapped from the goal's entry; a terminal state has no future."
    return False, f"{value} is not the updated Q(s, a)."


@exercise(
    "02.greedy-probability",
    hint="the greedy action is taken when the agent does not explore (probability 1 - eps), "
    "and also when it explores and happens to draw it (eps / A).",
)
def _greedy_probability(answer: object) -> tuple[bool, str]:
    eps, A = 0.2, 4
    right = 1 - eps + eps / A
    value = _number(answer)
    if abs(value - right) <= 1e-9:
        return True, f"{right:.2f}: exploring picks the greedy action too, a quarter of the time."
    if abs(value - (1 - eps)) <= 1e-9:
        return False, "exploration draws from all four actions, the greedy one included."
    return False, f"{value} is not the probability of the greedy action."


@exercise(
    "02.optimism",
    hint="the best a non-goal cell can do is reach the goal in a single step.",
)
def _optimism(answer: object) -> tuple[bool, str]:
    value = _number(answer)
    if abs(value - (-1.0)) <= 1e-9:
        return True, (
            "Every true Q*(s, a) is at most -1, so a table of zeros promises more than any "
            "action can give: zero initialisation is optimistic here."
        )
    return False, f"{value} is not the largest true value of a non-goal state-action pair."


@exercise(
    "02.converged-at",
    hint="q_learning(env, 400, alpha=0.5, gamma=0.99, epsilon=0.1, seed=0).converged_at",
)
def _converged(answer: object) -> tuple[bool, str]:
    if int(answer) != answer:
        raise TypeError("give a whole number of episodes")
    res = q_learning(PegGridEnv(10), 400, alpha=0.5, gamma=0.99, epsilon=0.1, seed=0)
    right = res.converged_at
    if int(answer) == right:
        return True, (
            f"From episode {right} on the greedy path is a shortest one ({res.optimal_length} "
            "steps) and stays so for the rest of the 400."
        )
    return False, f"{int(answer)} is not where this run's greedy path settles on a shortest path."
