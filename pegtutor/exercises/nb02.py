"""Checkers for the exercises of ``02_q_learning.ipynb``."""

from __future__ import annotations

import numpy as np

from pegtutor.exercises import exercise
from pegtutor.exercises.diagnose import compare
from pegtutor.exercises.guard import call_on
from pegtutor.grid import PegGridEnv
from pegtutor.qlearning import q_learning, q_update


def _number(answer: object) -> float:
    value = float(answer)
    if value != value:
        raise ValueError("NaN is not an answer")
    return value


@exercise(
    "02.update",
    hint="first the target r + gamma * V(s') with V(s') = max_b Q(s', b) (Eq 3-6), then "
    "Q <- Q + alpha * (target - Q) (Eq 3-5).",
    kind="compute",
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
    kind="concept",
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
    kind="compute",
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
    kind="concept",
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
    hint="for seed in range(10): q_learning(PegGridEnv(12), 400, alpha=0.5, gamma=0.99, "
    "epsilon=0.1, seed=seed).converged_at; then np.median of the ten.",
    kind="compute",
    points=2,
)
def _converged(answer: object) -> tuple[bool, str]:
    value = _number(answer)
    runs = [
        q_learning(PegGridEnv(12), 400, alpha=0.5, gamma=0.99, epsilon=0.1, seed=seed)
        for seed in range(10)
    ]
    at = [r.converged_at for r in runs]
    if any(a is None for a in at):  # pragma: no cover - all ten converge (tested)
        raise RuntimeError("a run did not converge; the exercise needs updating")
    right = float(np.median(at))
    if abs(value - right) <= 1e-9:
        return True, (
            f"The median is {right:g} episodes (the ten runs range from {min(at)} to "
            f"{max(at)}): one seed says little about a learning algorithm."
        )
    if abs(value - float(np.mean(at))) <= 1e-9:
        return False, "that is the mean; the question asks for the median."
    if value in at:
        return False, "that is one run's value; the question asks for the median of ten seeds."
    return False, f"{value:g} is not the median of converged_at over seeds 0 to 9."


# Typical wrong updates: (name, function, what to tell the learner).
def _wrong(kind: str):
    def update(Q, s, a, r, s2, terminated, truncated, alpha, gamma):
        Q = np.array(Q, dtype=float)
        best = Q[s2].max()
        if kind == "bootstrap-terminal":
            target = r + gamma * best
        elif kind == "truncated-as-terminal":
            target = r if (terminated or truncated) else r + gamma * best
        elif kind == "no-alpha":
            Q[s, a] = r if terminated else r + gamma * best
            return Q
        elif kind == "same-action":
            target = r if terminated else r + gamma * Q[s2, a]
        elif kind == "current-row":
            target = r if terminated else r + gamma * Q[s].max()
        elif kind == "no-gamma":
            target = r if terminated else r + best
        elif kind == "swapped-weights":
            target = r if terminated else r + gamma * best
            Q[s, a] = alpha * Q[s, a] + (1 - alpha) * target
            return Q
        Q[s, a] += alpha * (target - Q[s, a])
        return Q

    return update


_WRONG_UPDATES = {
    "bootstrap-terminal": "you bootstrapped from the terminal state s': after the goal there "
    "is no future, so the target is r alone (whatever the table holds for s').",
    "truncated-as-terminal": "you treated a truncated step like a terminal one: a step limit "
    "does not end the task, s' still has a future, so the target is r + gamma max_b Q[s', b].",
    "no-alpha": "you replaced Q[s, a] by the target; the update moves only a fraction alpha of "
    "the way: Q[s, a] + alpha * (target - Q[s, a]).",
    "same-action": "you bootstrapped from Q[s', a], the same action in the next state; V(s') is "
    "the best action there, max_b Q[s', b] (Eq 3-6).",
    "current-row": "you bootstrapped from the current state's row Q[s]; the future is the next "
    "state's, max_b Q[s', b].",
    "no-gamma": "the future is not discounted: the target is r + gamma * max_b Q[s', b].",
    "swapped-weights": "the weights are swapped: Eq 3-5 keeps (1 - alpha) of the old value and "
    "adds alpha of the target.",
}


# Table sizes (S, A) the update is tried on: the notebook's 10 x 10 grid and two others.
UPDATE_SIZES = ((100, 4), (6, 2), (13, 5))


def _update_cases(rng: np.random.Generator):
    """(description, args) cases: an ordinary step, a terminal one, a truncated one, a loop."""
    for k, what in enumerate(
        (
            "an ordinary step",
            "a step into a terminal state",
            "a truncated step",
            "a step that stays in the same state",
            "another ordinary step",
            "another step into a terminal state",
        )
    ):
        S, A = UPDATE_SIZES[k % len(UPDATE_SIZES)]
        Q = rng.normal(-4.0, 3.0, size=(S, A))
        s, a, s2 = int(rng.integers(S)), int(rng.integers(A)), int(rng.integers(S))
        if what.startswith("a step that stays"):
            s2 = s
        elif s2 == s:
            s2 = (s + 1) % S
        r = float(np.round(rng.normal(-1.0, 1.0), 3))
        alpha, gamma = float(rng.uniform(0.1, 0.9)), float(rng.uniform(0.5, 0.99))
        terminated, truncated = "terminal" in what, what == "a truncated step"
        text = (
            f"{what} (s={s}, a={a}, r={r}, s'={s2}, terminated={terminated}, "
            f"truncated={truncated}, alpha={alpha:.3f}, gamma={gamma:.3f}, Q of shape {S} x {A})"
        )
        yield text, (Q, s, a, r, s2, terminated, truncated, alpha, gamma)


def _reference_update(Q, *rest):
    return q_update(Q.copy(), *rest)


@exercise(
    "02.q-update",
    hint="target = r if terminated else r + gamma * Q[s_next].max() (truncated or not); then "
    "Q[s, a] += alpha * (target - Q[s, a]); return Q.",
    kind="implement",
    reference="pegtutor.qlearning.q_update",
    refuses=("pegtutor.qlearning.q_update",),
    in_place={"Q": 0},
)
def _q_update(answer: object, rng: np.random.Generator) -> tuple[bool, str]:
    """The contract is q_learning's ``update``: Q may be updated in place (it is exempt from the
    unchanged-inputs rule), and what the function returns, or else the table it updated, must
    be the update; a table changed in place must hold the update too."""
    if not callable(answer):
        raise TypeError("give the function q_update itself")
    for description, args in _update_cases(rng):
        Q = args[0]
        mine = Q.copy()
        returned = call_on(answer, (mine, *args[1:]), description)
        want = _reference_update(Q, *args[1:])
        got = mine if returned is None else np.asarray(returned, dtype=float)
        if got.shape == want.shape and not np.allclose(got, want, atol=1e-9):
            s, a = args[1], args[2]
            others = np.ones(want.shape, dtype=bool)
            others[s, a] = False
            if not np.allclose(got[others], Q[others]):
                return False, (
                    f"On {description}: you changed entries other than Q[s, a]; one step "
                    "updates only the pair just tried."
                )
            for kind, message in _WRONG_UPDATES.items():
                if np.allclose(got, _wrong(kind)(Q.copy(), *args[1:]), atol=1e-9):
                    return False, f"On {description}: {message}"
        problem = compare(got, want, "the updated Q")
        if problem:
            return False, f"On {description}: {problem}"
        if not np.array_equal(mine, Q) and not np.allclose(mine, want, atol=1e-9):
            return False, (
                f"On {description}: you return the right table, but you also changed the "
                "caller's Q in place into something else. The contract lets you update Q in "
                "place (then return it) or return a new table, not both with different values."
            )
    return True, (
        "Terminal steps use r alone, truncated ones still bootstrap. The cell below lets "
        "q_learning learn with your update."
    )
