"""The checkers of notebook 02: right answers accepted, wrong ones rejected with their diagnosis."""

import numpy as np
import pytest

from pegtutor.exercises import _verdict, is_correct
from pegtutor.grid import PegGridEnv
from pegtutor.qlearning import q_learning, q_update


def test_update_and_terminal_update():
    # y = -1 + 0.9 * -2 = -2.8; Q = -3 + 0.5 * (-2.8 + 3) = -2.9
    assert is_correct("02.update", -2.9)
    assert not is_correct("02.update", -2.8)
    # terminal: y = -1; Q = -3 + 0.5 * 2 = -2
    assert is_correct("02.terminal-update", -2.0)
    assert not is_correct("02.terminal-update", -3 + 0.5 * (-1 + 0.9 * 5 + 3))


def test_greedy_probability_and_optimism():
    assert is_correct("02.greedy-probability", 0.85)
    assert not is_correct("02.greedy-probability", 0.8)
    assert is_correct("02.optimism", -1)
    assert not is_correct("02.optimism", 0)
    assert not is_correct("02.optimism", "nan")


def test_converged_at_is_a_median_over_ten_seeds():
    at = [
        q_learning(PegGridEnv(12), 400, alpha=0.5, gamma=0.99, epsilon=0.1, seed=s).converged_at
        for s in range(10)
    ]
    assert None not in at
    assert is_correct("02.converged-at", float(np.median(at)))
    assert not is_correct("02.converged-at", float(np.mean(at)) + 0.25)
    assert not is_correct("02.converged-at", at[0] + 0.5)


# ---- 02.q-update (build it) ----


def _by_hand(Q, s, a, r, s2, terminated, truncated, alpha, gamma):
    """Eq 3-5 written out entry by entry, independently of pegtutor.qlearning."""
    Q = [list(row) for row in Q]
    future = 0.0 if terminated else gamma * max(Q[s2])
    Q[s][a] = (1 - alpha) * Q[s][a] + alpha * (r + future)
    return np.array(Q)


def test_q_update_reference_matches_a_hand_computation():
    # target -1 + 0.9 * 5 = 3.5, so Q[0, 0] moves half way from -3: 0.25; terminal: -2
    Q = np.array([[-3.0, -1.0], [-2.0, 5.0]])
    ordinary = q_update(Q.copy(), 0, 0, -1.0, 1, False, False, 0.5, 0.9)
    assert np.allclose(ordinary, [[0.25, -1.0], [-2.0, 5.0]])
    assert q_update(Q.copy(), 0, 0, -1.0, 1, True, False, 0.5, 0.9)[0, 0] == -2.0
    assert q_update(Q.copy(), 0, 0, -1.0, 1, False, True, 0.5, 0.9)[0, 0] == 0.25


def test_q_update_refuses_the_reference_and_accepts_an_independent_version():
    for seed in range(3):
        assert not is_correct("02.q-update", q_update, seed=seed)
        assert is_correct("02.q-update", _by_hand, seed=seed)

    def in_place_returning_none(Q, s, a, r, s2, terminated, truncated, alpha, gamma):
        Q[...] = _by_hand(Q, s, a, r, s2, terminated, truncated, alpha, gamma)

    def new_table(Q, s, a, r, s2, terminated, truncated, alpha, gamma):
        return _by_hand(Q.copy(), s, a, r, s2, terminated, truncated, alpha, gamma)

    def both_but_different(Q, s, a, r, s2, terminated, truncated, alpha, gamma):
        right = _by_hand(Q.copy(), s, a, r, s2, terminated, truncated, alpha, gamma)
        Q[s, a] += 1.0
        return right

    # the contract: update the caller's Q in place, or return a new table (q_learning's)
    assert is_correct("02.q-update", in_place_returning_none, seed=0)
    assert is_correct("02.q-update", new_table, seed=0)
    ok, message = _verdict("02.q-update", both_but_different, np.random.default_rng(0))
    assert not ok and "changed the caller's Q in place into something else" in message


@pytest.mark.parametrize(
    ("kind", "diagnosis"),
    [
        ("bootstrap-terminal", "bootstrapped from the terminal state"),
        ("truncated-as-terminal", "truncated step like a terminal one"),
        ("no-alpha", "replaced Q[s, a] by the target"),
        ("same-action", "Q[s', a]"),
        ("current-row", "current state's row"),
        ("no-gamma", "not discounted"),
        ("swapped-weights", "weights are swapped"),
    ],
)
def test_q_update_rejects_typical_mistakes_with_their_diagnosis(kind, diagnosis):
    from pegtutor.exercises.nb02 import _wrong

    for seed in range(3):
        ok, message = _verdict("02.q-update", _wrong(kind), np.random.default_rng(seed))
        assert ok is False
        assert diagnosis in message


def test_q_update_diagnoses_changes_to_other_entries():
    def whole_row(Q, s, a, r, s2, terminated, truncated, alpha, gamma):
        target = r if terminated else r + gamma * Q[s2].max()
        Q[s] += alpha * (target - Q[s])
        return Q

    ok, message = _verdict("02.q-update", whole_row, np.random.default_rng(0))
    assert ok is False and "other than Q[s, a]" in message


def test_q_learning_with_the_learners_update_learns_the_same_table():
    env = PegGridEnv(10)
    ref = q_learning(env, 60, alpha=0.5, gamma=0.99, epsilon=0.1, seed=3)
    mine = q_learning(env, 60, alpha=0.5, gamma=0.99, epsilon=0.1, seed=3, update=_by_hand)
    assert mine.method == "python"
    assert np.array_equal(mine.lengths, ref.lengths)
    assert np.allclose(mine.Q, ref.Q, atol=1e-12)
    # a wrong update (bootstrapping the terminal state) learns a different table
    from pegtutor.exercises.nb02 import _wrong

    bad = q_learning(env, 60, alpha=0.5, gamma=0.99, epsilon=0.1, seed=3, update=_wrong("no-gamma"))
    assert not np.allclose(bad.Q, ref.Q)


# ---- 02.episode-loop (assemble it) ----


def _loop(kind="right"):
    """An episode loop written from the exercise's docstring, or one of a learner's mistakes."""

    def my_q_learning(env, n_episodes, alpha, gamma, epsilon, update, seed):
        rng = np.random.default_rng(seed)
        Q = np.zeros((env.observation_space.n, env.action_space.n))
        for k in range(n_episodes):
            s, _ = env.reset(seed=seed if k == 0 else None)
            eps = 0.0 if kind == "no-exploration" else epsilon(k)
            done = False
            while True:
                if rng.random() < eps:
                    a = int(rng.integers(Q.shape[1]))
                elif kind == "no-exploration":
                    a = int(np.argmax(Q[s]))
                else:
                    best = np.flatnonzero(Q[s] == Q[s].max())
                    a = int(best[rng.integers(len(best))])
                s2, r, terminated, truncated, _ = env.step(a)
                if kind == "skip-terminal-update" and terminated:
                    break
                Q = update(Q, s, a, r, s2, terminated, truncated, alpha, gamma)
                s = s2
                if kind == "never-ends":
                    continue
                if kind == "update-after-terminal":
                    if done:
                        break
                    done = terminated or truncated
                    continue
                if kind == "ignores-truncation":
                    if terminated:
                        break
                    continue
                if terminated or truncated:
                    break
        return Q

    return my_q_learning


def test_episode_loop_accepts_a_loop_written_from_the_docstring():
    for seed in (0, 1):
        ok, message = _verdict("02.episode-loop", _loop(), np.random.default_rng(seed))
        assert ok is True, message
        assert "value iteration" in message and "pegtutor's q_learning" in message


def test_episode_loop_outcome_is_measured_against_value_iteration():
    from pegtutor.exercises.nb02 import loop_outcome
    from pegtutor.mdp import value_iteration

    grid = PegGridEnv(10)
    _, Q_star = value_iteration(grid.to_mdp(0.95), tol=1e-10)
    live = int(grid.free.sum()) - 1
    assert loop_outcome(grid, Q_star, Q_star) == (live, 1.0)  # Q* itself: every start, 100 %
    reached, agree = loop_outcome(grid, np.zeros_like(Q_star), Q_star)  # an empty table
    assert reached < live and agree < 0.8  # action 0 (right) is optimal in 70 % of the cells


@pytest.mark.parametrize(
    ("kind", "diagnosis"),
    [
        ("no-exploration", "never explores"),
        ("never-ends", "keeps stepping after an episode has ended"),
        ("update-after-terminal", "updates after the terminal step"),
        ("ignores-truncation", "keeps stepping after an episode has ended"),
        ("skip-terminal-update", "never updates on the step that reaches the goal"),
    ],
)
def test_episode_loop_diagnoses_the_loops_that_do_not_learn(kind, diagnosis):
    ok, message = _verdict("02.episode-loop", _loop(kind), np.random.default_rng(0))
    assert ok is False
    assert diagnosis in message


def test_episode_loop_bounds_a_loop_that_never_resets_and_refuses_the_package():
    def forever(env, n_episodes, alpha, gamma, epsilon, update, seed):
        env.reset(seed=seed)
        Q = np.zeros((env.observation_space.n, env.action_space.n))
        while True:  # never stops: the graded environment's step budget ends it
            s2, r, term, trunc, _ = env.step(0)
            try:
                Q = update(Q, 0, 0, r, s2, term, trunc, alpha, gamma)
            except Exception:  # a learner's blanket except cannot swallow the budget
                pass

    ok, message = _verdict("02.episode-loop", forever, np.random.default_rng(0))
    assert ok is False and ("never end" in message or "keeps stepping" in message)

    def handed_back(env, n_episodes, alpha, gamma, epsilon, update, seed):
        return q_learning(env, n_episodes, alpha=alpha, gamma=gamma, epsilon=epsilon, seed=seed).Q

    ok, message = _verdict("02.episode-loop", handed_back, np.random.default_rng(0))
    assert ok is False and "calls pegtutor.qlearning.q_learning" in message
    # the environment notices too, without the guard (is_correct with the guard is above)
    from pegtutor.exercises import registry

    ok, message = registry()["02.episode-loop"].checker(handed_back, np.random.default_rng(0))
    assert ok is False and "hands the episodes to pegtutor" in message


def test_episode_loop_budget_leaves_room_for_pegtutors_own_loop():
    from pegtutor.exercises.nb02 import (
        LOOP_SETTINGS,
        LOOP_STEP_BUDGET,
        GradedGrid,
        loop_epsilon,
    )

    s = LOOP_SETTINGS
    for seed in (0, 1, 2):
        env = GradedGrid(PegGridEnv(s["size"]), budget=10**9, package_may_step=True)
        run = q_learning(env, s["n_episodes"], s["alpha"], s["gamma"], loop_epsilon, seed=seed)
        assert 3 * run.total_steps < LOOP_STEP_BUDGET < 10 * run.total_steps
