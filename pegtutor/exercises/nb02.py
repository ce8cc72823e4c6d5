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


# -- assemble it: the whole episode loop ----------------------------------------------------------
class _Budget(BaseException):
    """Raised by the graded environment when the answer uses up its step budget.

    A ``BaseException``, so that a ``try: ... except Exception`` in the learner's loop cannot
    swallow it; the checker catches it itself.
    """


class GradedGrid:
    """A :class:`~pegtutor.grid.PegGridEnv` whose ``reset`` draws the start, watched by a checker.

    Each ``reset`` starts the block on a free cell drawn uniformly from ``starts`` (the
    environment's seeded ``np_random``, as Gymnasium's control tasks draw theirs), so the
    greedy policy learned must reach the goal from every one of them.  The wrapper counts the
    steps and refuses more than ``budget`` of them (:class:`_Budget`), and records what a
    checker needs to diagnose a loop: steps taken after an episode ended without a ``reset``,
    and steps taken by pegtutor's own ``q_learning`` instead of the learner's loop.
    """

    def __init__(self, grid: PegGridEnv, budget: int, package_may_step: bool = False):
        self.grid, self.package_may_step = grid, package_may_step
        self.observation_space, self.action_space = grid.observation_space, grid.action_space
        self.n_states, self.n_moves = grid.n_states, grid.n_moves
        self.goal_state = grid.goal_state
        free = np.flatnonzero(grid.free)
        self.starts = free[free != grid.goal_state]
        self.budget, self.steps, self.episodes = int(budget), 0, 0
        self.after_end = 0  # steps taken after terminated/truncated, before the next reset
        self.by_package = False
        self._ended, self._since_end = True, 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self.grid.reset(seed=seed)
        start = int(self.starts[int(self.grid.np_random.integers(len(self.starts)))])
        self.episodes += 1
        self._ended, self._since_end = False, 0
        return self.grid.reset(options={"state": start})

    def step(self, action):
        import sys

        caller = sys._getframe(1).f_globals.get("__name__", "")
        if caller.startswith("pegtutor.") and not self.package_may_step:
            self.by_package = True
            raise _Budget
        self.steps += 1
        if self.steps > self.budget:
            raise _Budget
        if self._ended:
            self.after_end += 1
            self._since_end += 1
            if self._since_end > 200:  # a loop that does not stop at the end: no need to wait
                raise _Budget
        out = self.grid.step(action)
        if out[2] or out[3]:
            self._ended = True
        return out


class _WatchedUpdate:
    """The package's ``q_update``, counting what the learner's loop hands it."""

    def __init__(self, goal: int):
        self.goal, self.calls, self.from_goal, self.terminal = goal, 0, 0, 0
        self.greedy = self.explored = 0

    def __call__(self, Q, s, a, r, s_next, terminated, truncated, alpha, gamma):
        self.calls += 1
        Q = np.asarray(Q, dtype=float)
        row = Q[int(s)]
        if row[int(a)] >= row.max() - 1e-9:
            self.greedy += 1
        else:
            self.explored += 1
        if int(s) == self.goal:
            self.from_goal += 1
        self.terminal += bool(terminated)
        return q_update(
            Q, int(s), int(a), float(r), int(s_next), terminated, truncated, alpha, gamma
        )


def greedy_reaches_goal(grid: PegGridEnv, Q: np.ndarray, start: int) -> bool:
    """Whether the greedy policy of ``Q`` (lowest-index ties, no slip) walks from ``start`` to
    the goal without coming back to a state."""
    s, seen = int(start), set()
    while s != grid.goal_state:
        if s in seen:
            return False
        seen.add(s)
        row = Q[s]
        s = int(grid.next_state[s, int(np.argmax(row >= row.max() - 1e-9))])
    return True


def loop_outcome(grid: PegGridEnv, Q: np.ndarray, Q_star: np.ndarray) -> tuple[int, float]:
    """``(starts from which the greedy policy reaches the goal, share of those states whose
    greedy action is optimal under Q*)`` over the free cells other than the goal."""
    free = np.flatnonzero(grid.free)
    live = free[free != grid.goal_state]
    reached = sum(greedy_reaches_goal(grid, Q, s) for s in live)
    best = Q_star[live] >= Q_star[live].max(axis=1, keepdims=True) - 1e-6
    mine = np.argmax(Q[live] >= Q[live].max(axis=1, keepdims=True) - 1e-9, axis=1)
    return int(reached), float(np.mean(best[np.arange(len(live)), mine]))


#: The settings of exercise 02.episode-loop: episodes, alpha, gamma and the epsilon schedule.
#: alpha = 1 is safe here because the grid does not slip: each target is exact given the table.
LOOP_SETTINGS = {"size": 10, "n_episodes": 500, "alpha": 1.0, "gamma": 0.95}
#: Steps the graded loop may take (pegtutor's takes about 15 000 on this task: see the tests).
LOOP_STEP_BUDGET = 75_000


def loop_epsilon(k: int) -> float:
    """The epsilon schedule of exercise 02.episode-loop: from 1 down to 0.1 over 300 episodes."""
    return max(0.1, 1.0 - 0.9 * k / 300)


@exercise(
    "02.episode-loop",
    hint="Q = zeros((S, A)); for each episode: s, _ = env.reset() (seeded once); eps = "
    "epsilon(k); until terminated or truncated: a = random with probability eps, else greedy "
    "(ties at random); s2, r, terminated, truncated, _ = env.step(a); Q = update(Q, s, a, r, "
    "s2, terminated, truncated, alpha, gamma); s = s2.",
    kind="assemble",
    reference="pegtutor.exercises.nb02.loop_reference",
    may_call=("the env and update you are given", "numpy"),
    refuses=(
        "pegtutor.exercises.nb02.loop_reference",
        "pegtutor.qlearning.q_learning",
        "pegtutor.qlearning_loops.reference_loop",
        "pegtutor.qlearning_loops.compiled_loop",
        "pegtutor.mdp.value_iteration: the table must come from your own episodes, not from "
        "solving the MDP",
        "pegtutor.mdp.bellman_backup: the table must come from your own episodes, not from "
        "solving the MDP",
        "pegtutor.mdp.bellman_sweep: the table must come from your own episodes, not from "
        "solving the MDP",
        "pegtutor.mdp.policy_evaluation: the table must come from your own episodes, not from "
        "solving the MDP",
    ),
)
def _episode_loop(answer: object, rng: np.random.Generator) -> tuple[bool, str]:
    from pegtutor.mdp import value_iteration

    if not callable(answer):
        raise TypeError("give your function my_q_learning itself (no brackets)")
    size = LOOP_SETTINGS["size"]
    seed = int(rng.integers(1_000_000))
    n, alpha, gamma = LOOP_SETTINGS["n_episodes"], LOOP_SETTINGS["alpha"], LOOP_SETTINGS["gamma"]
    _, Q_star = value_iteration(PegGridEnv(size).to_mdp(gamma), tol=1e-10)
    # pegtutor's loop takes about 15 000 steps on this task: five times that is the budget
    env = GradedGrid(PegGridEnv(size), budget=LOOP_STEP_BUDGET)
    update = _WatchedUpdate(env.goal_state)
    where = f"{size} x {size} grid, {len(env.starts)} starts, {n} episodes, seed {seed}"
    try:
        Q = answer(env, n, alpha, gamma, loop_epsilon, update, seed)
    except _Budget:
        if env.by_package:
            return False, "your loop hands the episodes to pegtutor's q_learning; write it."
        if env.after_end:
            return False, (
                f"on the {where}: your loop keeps stepping after an episode has ended "
                "(terminated or truncated) without calling env.reset(): stop the episode when "
                "either flag is true."
            )
        return False, (
            f"on the {where}: the episodes never end; your loop took over {env.budget} steps "
            "(pegtutor's takes about 15 000). Stop an episode when terminated or truncated."
        )
    if update.calls == 0:
        return False, "your loop never calls update(...): each step must update the table."
    if env.after_end or update.from_goal:
        return False, (
            f"on the {where}: your loop updates after the terminal step (it stepped and "
            "updated from the goal, where the episode had already ended): break out as soon "
            "as terminated or truncated is true, after that step's update."
        )
    if update.terminal == 0:
        return False, (
            "your loop never updates on the step that reaches the goal (it stops before the "
            "update): that step is the only one whose target is known exactly, r alone."
        )
    if update.explored == 0:
        return False, (
            f"on the {where}: your loop never explores: every action it took was the greedy "
            "one. With probability epsilon(k) draw the action uniformly at random."
        )
    if Q is None:
        return False, "your function returns None: return the table Q."
    Q = np.asarray(Q, dtype=float)
    if Q.shape != (env.n_states, env.n_moves) or not np.all(np.isfinite(Q)):
        return False, f"Q must be a finite ({env.n_states}, {env.n_moves}) table, got {Q.shape}."
    reached, agree = loop_outcome(env.grid, Q, Q_star)
    # the package's own loop on the same task and seed, for the comparison
    ref_env = GradedGrid(PegGridEnv(size), budget=10**9, package_may_step=True)
    ref = q_learning(ref_env, n, alpha=alpha, gamma=gamma, epsilon=loop_epsilon, seed=seed)
    ref_reached, ref_agree = loop_outcome(ref_env.grid, ref.Q, Q_star)
    beside = (
        f"pegtutor's q_learning, same settings: {ref_reached} of {len(env.starts)} starts, "
        f"{ref_agree:.0%} agreement"
    )
    # every start, or as many as the package's own loop reached on this seed (less one)
    enough = reached >= min(len(env.starts), ref_reached - 1) and reached >= 0.95 * len(env.starts)
    if not enough or agree < min(0.95, ref_agree - 0.03):
        return False, (
            f"on the {where}: your greedy policy reaches the goal from {reached} of "
            f"{len(env.starts)} starts and picks an optimal action (value iteration's) in "
            f"{agree:.0%} of them ({beside}). Check the epsilon schedule, the ties and alpha."
        )
    return True, (
        f"On the {where} your greedy policy reaches the goal from {reached} of "
        f"{len(env.starts)} starts and agrees with value iteration in {agree:.0%} of the states "
        f"({beside})."
    )


def loop_reference(env, n_episodes, alpha, gamma, epsilon, update, seed) -> np.ndarray:
    """Exercise 02.episode-loop answered by pegtutor: ``q_learning(..., update=update).Q``.

    The stand-in ``yours_or_reference`` uses in ``02_q_learning.ipynb`` until the learner's
    loop passes (the same signature: ``epsilon`` a function of the episode, ``update`` a
    ``q_update``); returns the learned table (S, A).
    """
    return q_learning(
        env, n_episodes, alpha=alpha, gamma=gamma, epsilon=epsilon, seed=seed, update=update
    ).Q
