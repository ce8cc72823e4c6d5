"""Q-learning: the update by hand, terminal vs truncated, convergence to Q*, the fast path,
seeds, shaping, environments from Gymnasium's collection, the sweep, bad arguments."""

import gymnasium as gym
import numpy as np
import pytest

from pegtutor.grid import PegGridEnv, greedy_path
from pegtutor.mdp import FiniteMDP, value_iteration
from pegtutor.qlearning import (
    QLearningResult,
    VisitSchedule,
    exponential_decay,
    linear_decay,
    plot_learning_curve,
    plot_sweep,
    q_learning,
    sweep,
)
from pegtutor.qlearning_loops import _choose


class Chain(gym.Env):
    """0 -> 1 -> 2 whatever the action, reward 1 a step; 2 is terminal."""

    observation_space = gym.spaces.Discrete(3)
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.s = 0
        return 0, {}

    def step(self, action):
        self.s += 1
        return self.s, 1.0, self.s == 2, False, {}


def test_update_by_hand_no_bootstrap_from_terminal():
    # Q0 = 5 everywhere, alpha = 1: Q[0] <- 1 + 0.5 * 5 (Eq 3-5, 3-6); Q[1] <- 1 (terminal)
    res = q_learning(Chain(), 1, alpha=1.0, gamma=0.5, epsilon=0.0, Q0=5.0, seed=0)
    a0, a1 = np.flatnonzero(res.visits[0]), np.flatnonzero(res.visits[1])
    assert res.Q[0, a0] == pytest.approx(3.5) and res.Q[1, a1] == pytest.approx(1.0)
    assert res.Q[2].tolist() == [5.0, 5.0]  # never updated
    assert res.lengths.tolist() == [2] and res.returns.tolist() == [2.0]
    assert res.terminated.tolist() == [True] and res.reaches_goal
    # half a step size: 5 + 0.5 * (3.5 - 5) = 4.25
    res = q_learning(Chain(), 1, alpha=0.5, gamma=0.5, epsilon=0.0, Q0=5.0, seed=0)
    assert res.Q[0, np.flatnonzero(res.visits[0])] == pytest.approx(4.25)


def test_truncation_bootstraps():
    # the learner's step limit and Gymnasium's TimeLimit both truncate: Q[0] <- 1 + 0.5 * 5
    for env, max_steps in ((Chain(), 1), (gym.wrappers.TimeLimit(Chain(), 1), None)):
        res = q_learning(env, 1, alpha=1.0, gamma=0.5, epsilon=0.0, Q0=5.0, max_steps=max_steps)
        assert res.Q[0].min() == pytest.approx(3.5) and res.Q[0].max() == 5.0
        assert res.lengths.tolist() == [1] and res.terminated.tolist() == [False]
        assert np.all(res.Q[1:] == 5.0)


def test_epsilon_greedy_draws_and_tolerant_ties():
    rng = np.random.default_rng(0)
    row = np.array([0.0, 1e-12, -1.0, -1e-12])  # three ties within 1e-9
    counts = np.bincount([_choose(row, 0.0, rng) for _ in range(6000)], minlength=4)
    assert counts[2] == 0 and np.all(np.abs(counts[[0, 1, 3]] - 2000) < 4 * np.sqrt(2000))
    row = np.array([0.0, -2e-9, -1.0, -5.0])  # no tie: always action 0
    assert {_choose(row, 0.0, rng) for _ in range(200)} == {0}
    counts = np.bincount([_choose(row, 0.4, rng) for _ in range(20000)], minlength=4)
    p = np.array([0.6 + 0.1, 0.1, 0.1, 0.1])  # 1 - eps + eps/A for the greedy action
    assert np.all(np.abs(counts / 20000 - p) < 4 * np.sqrt(p * (1 - p) / 20000))


CONFIGS = [
    {"size": 10},
    {"size": 10, "slip": 0.2, "alpha": VisitSchedule(0.8)},
    {"size": 12, "moves": 8, "slip": 0.1, "epsilon": linear_decay(0.5, 0.05, 30)},
    {"size": 10, "alpha": exponential_decay(0.9, 0.1, 10), "max_steps": 60, "Q0": -3.0},
]


@pytest.mark.parametrize("config", CONFIGS)
def test_fast_path_equals_reference_loop(config):
    config = dict(config)
    env = PegGridEnv(config.pop("size"), moves=config.pop("moves", 4), slip=config.pop("slip", 0.0))
    kw = {"n_episodes": 60, "gamma": 0.95, "seed": 7, **config}
    a = q_learning(env, method="python", **kw)
    b = q_learning(env, method="fast", **kw)
    assert (a.method, b.method) == ("python", "fast")
    assert np.array_equal(a.Q, b.Q)
    assert np.array_equal(a.lengths, b.lengths) and np.array_equal(a.returns, b.returns)
    assert np.array_equal(a.greedy_lengths, b.greedy_lengths)
    assert np.array_equal(a.visits, b.visits) and np.array_equal(a.terminated, b.terminated)
    assert q_learning(env, **kw).method == "fast"  # what "auto" picks on the grid


def test_same_seed_same_run_and_prefixes_agree():
    env = PegGridEnv(10, slip=0.1)
    a = q_learning(env, 40, seed=1)
    b = q_learning(env, 40, seed=1)
    c = q_learning(env, 40, seed=2)
    assert np.array_equal(a.Q, b.Q) and np.array_equal(a.lengths, b.lengths)
    assert not np.array_equal(a.lengths, c.lengths)
    d = q_learning(env, 15, seed=1)  # the first 15 episodes of the 40
    assert np.array_equal(d.lengths, a.lengths[:15])


def test_converges_to_value_iteration_on_a_stochastic_grid():
    """Slip 0.3 on a 6 x 6 grid, gamma 0.9, uniform behaviour (epsilon = 1: Q-learning is
    off-policy, so it still learns Q* of the greedy policy), alpha = 1 / n(s, a)**0.8.

    Tolerance 0.06 on values between -7.1 and -1.6: after 20,000 episodes every (s, a) of a
    free cell has been updated over 13,000 times, and the noise left in a Robbins-Monro
    average with these step sizes is about sd(target) * n**-0.4 ~ 0.02; seeds 0-2 give a
    largest error of 0.025-0.032.
    """
    env = PegGridEnv(6, slip=0.3, max_steps=200)
    _, Q_star = value_iteration(env.to_mdp(0.9), tol=1e-12)
    res = q_learning(env, 20_000, alpha=VisitSchedule(0.8), gamma=0.9, epsilon=1.0, seed=0)
    free = np.flatnonzero(env.free)
    free = free[free != env.goal_state]
    assert res.visits[free].min() > 10_000
    assert np.abs(res.Q[free] - Q_star[free]).max() < 0.06
    assert np.array_equal(np.argmax(res.Q[free], 1), np.argmax(Q_star[free], 1)) or (
        np.all(Q_star[free, np.argmax(res.Q[free], 1)] >= Q_star[free].max(1) - 0.06)
    )


def frozen_lake_mdp(env, gamma):
    """FiniteMDP of a FrozenLake from its own table ``env.unwrapped.P`` (terminals absorb)."""
    table = env.unwrapped.P
    S, A = env.observation_space.n, env.action_space.n
    P, R, terminal = np.zeros((S, A, S)), np.zeros((S, A)), set()
    for s in range(S):
        for a in range(A):
            for p, s2, r, done in table[s][a]:
                P[s, a, s2] += p
                R[s, a] += p * r
                if done:
                    terminal.add(s2)
    for s in terminal:
        P[s], R[s] = 0.0, 0.0
        P[s, :, s] = 1.0
    return FiniteMDP(P, R, gamma), sorted(terminal)


def test_converges_on_slippery_frozen_lake_through_env_step():
    """The reference loop on Gymnasium's own slippery FrozenLake, against Q* from its table.

    Values lie in [0.05, 0.72]; with uniform behaviour the rarest pairs are updated ~260
    times in 20,000 episodes, so the tolerance is looser (0.1) than on the grid.
    """
    env = gym.make("FrozenLake-v1", is_slippery=True)
    mdp, terminal = frozen_lake_mdp(env, 0.95)
    _, Q_star = value_iteration(mdp, tol=1e-12)
    res = q_learning(env, 20_000, alpha=VisitSchedule(0.8), gamma=0.95, epsilon=1.0, seed=0)
    assert res.method == "python"
    live = [s for s in range(16) if s not in terminal]
    assert np.abs(res.Q[live] - Q_star[live]).max() < 0.1


def test_learns_a_working_policy_on_gymnasium_environments():
    lake = gym.make("FrozenLake-v1", is_slippery=False)
    # the reward (1 at the goal) is sparse: a few hundred episodes pass before it is found
    res = q_learning(lake, 1000, alpha=0.5, gamma=0.95, epsilon=0.2, seed=0, goal_states=[15])
    assert res.reaches_goal and res.greedy_lengths is None
    cliff = gym.make("CliffWalking-v1")
    res = q_learning(cliff, 300, alpha=0.5, gamma=1.0, epsilon=0.1, seed=0, goal_states=[47])
    assert res.reaches_goal
    # the greedy path along the cliff edge: 13 steps of -1
    env = gym.make("CliffWalking-v1")
    s, _ = env.reset(seed=0)
    total = 0.0
    for _ in range(50):
        s, r, term, _, _ = env.step(int(np.argmax(res.Q[s])))
        total += r
        if term:
            break
    assert term and total == -13


def test_learns_the_shortest_path_on_a_small_grid():
    env = PegGridEnv(10)
    res = q_learning(env, 400, alpha=0.5, gamma=0.99, epsilon=0.1, seed=0)
    assert res.reaches_goal and res.converged_at is not None
    assert len(greedy_path(env, res.Q)) == env.optimal_length + 1
    assert res.greedy_lengths[-1] == env.optimal_length
    assert np.all(res.returns == -res.lengths)


@pytest.mark.parametrize("method", ["python", "fast"])
def test_potential_initialisation_equals_shaping(method):
    """Q0 = Phi and Q0 = 0 with reward + gamma Phi(s') - Phi(s) choose the same actions,
    episode for episode, and Q = Q_shaped + Phi (Wiewiora 2003)."""
    env = PegGridEnv(12, slip=0.1)
    rng = np.random.default_rng(4)
    phi = -rng.uniform(0, 30, size=env.n_states)
    phi[env.goal_state] = 0.0
    kw = {"n_episodes": 40, "alpha": 0.5, "gamma": 0.95, "epsilon": 0.1, "seed": 3}
    init = q_learning(env, Q0=np.repeat(phi[:, None], 4, axis=1), method=method, **kw)
    shaped = q_learning(env, shaping=phi, method=method, **kw)
    assert np.array_equal(init.lengths, shaped.lengths)
    assert np.array_equal(init.returns, shaped.returns)  # returns are the environment's
    assert np.allclose(init.Q, shaped.Q + phi[:, None], atol=1e-9)
    # the callable form of the same shaping (reference path only)

    def F(s, s2, terminated):
        return (0.0 if terminated else 0.95 * phi[s2]) - phi[s]

    if method == "python":
        by_fn = q_learning(env, shaping=F, **kw)
        assert by_fn.method == "python" and np.array_equal(by_fn.Q, shaped.Q)


def test_result_first_success_and_convergence_definitions():
    r = QLearningResult(
        Q=np.zeros((1, 1)),
        returns=np.zeros(6),
        lengths=np.ones(6, dtype=int),
        terminated=np.ones(6, bool),
        # after each of 6 episodes: lost, found, optimal, worse again, optimal from then on
        reaches_goal=True,
        greedy_lengths=np.array([-1, 12, 10, 11, 10, 10]),
        optimal_length=10,
    )
    assert r.first_success == 2 and r.converged_at == 5 and r.episodes_used == 5
    r.greedy_lengths = np.array([10, 10, 10, 10, 10, 10])
    assert r.first_success == 1 and r.converged_at == 1
    r.greedy_lengths = np.array([-1, -1, -1, 10, 10, 12])
    assert r.first_success == 4 and r.converged_at is None and r.episodes_used == 6
    r.greedy_lengths = None
    with pytest.raises(ValueError, match="peg grid"):
        r.converged_at


def test_progress_bar_does_not_change_the_result():
    env = PegGridEnv(10)
    a = q_learning(env, 50, seed=0, progress=True)
    b = q_learning(env, 50, seed=0)
    assert np.array_equal(a.Q, b.Q)


def test_sweep_rows_are_single_runs():
    res = sweep(sizes=(10, 12), seeds=[0, 1], n_episodes=80)
    assert len(res.rows) == 4 and [r["size"] for r in res.summary()] == [10, 12]
    one = q_learning(PegGridEnv(12), 80, alpha=0.5, gamma=0.99, epsilon=0.1, seed=1)
    row = next(r for r in res.rows if r["size"] == 12 and r["seed"] == 1)
    assert row["converged_at"] == one.converged_at and row["total_steps"] == one.total_steps
    assert row["reaches_goal"] == one.reaches_goal
    table = res.to_markdown()
    assert table.count("\n") == 3 and "12×12" in table
    summary = res.summary()[0]
    assert summary["success_rate"] == np.mean([r["reaches_goal"] for r in res.rows[:2]])
    # a guided start (Q0 = Q*) converges after the first episode
    guided = sweep(
        sizes=(10,),
        seeds=[0],
        n_episodes=5,
        init=lambda env: value_iteration(env.to_mdp(0.99))[1],
        label="Q0 = Q*",
    )
    assert guided.rows[0]["converged_at"] == 1
    import matplotlib

    matplotlib.use("Agg")
    axes = plot_sweep([res, guided])
    assert len(axes[0].lines) == 4
    plot_learning_curve(one)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"n_episodes": 0}, "n_episodes"),
        ({"alpha": 0.0}, "alpha"),
        ({"alpha": 1.5}, "alpha"),
        ({"alpha": [0.5, 0.5]}, "one value per episode"),
        ({"epsilon": -0.1}, "epsilon"),
        ({"gamma": 1.2}, "gamma"),
        ({"Q0": np.zeros((3, 3))}, "Q0 must have shape"),
        ({"max_steps": 0}, "max_steps"),
        ({"shaping": np.zeros(3)}, "potential"),
        ({"method": "numba"}, "method"),
    ],
)
def test_bad_arguments_raise(kwargs, message):
    env = PegGridEnv(10)
    with pytest.raises(ValueError, match=message):
        q_learning(env, **{"n_episodes": 5, **kwargs})


def test_a_subclass_that_changes_step_gets_the_reference_loop():
    class Windy(PegGridEnv):
        def step(self, action):
            return super().step(1 if self.np_random.random() < 0.5 else action)

    res = q_learning(Windy(10), 5, seed=0)
    assert res.method == "python" and res.greedy_lengths is not None


def test_needs_discrete_spaces_and_fast_needs_the_grid():
    with pytest.raises(ValueError, match="Discrete"):
        q_learning(gym.make("CartPole-v1"), 5)
    with pytest.raises(ValueError, match="fast"):
        q_learning(gym.make("FrozenLake-v1"), 5, method="fast")
    with pytest.raises(ValueError, match="VisitSchedule"):
        VisitSchedule(power=0.0)


def test_sweep_results_round_trip_through_csv(tmp_path):
    import csv

    from pegtutor.qlearning import sweep
    from pegtutor.storage import write_rows_csv

    res = sweep(sizes=(10,), seeds=range(2), n_episodes=30, alpha=0.5, gamma=0.99, epsilon=0.1)
    res.to_csv(tmp_path / "sweep.csv")
    with open(tmp_path / "sweep.csv", newline="") as fh:
        back = list(csv.DictReader(fh))
    assert len(back) == len(res.rows) == 2
    assert list(back[0]) == list(res.rows[0])
    assert [int(r["seed"]) for r in back] == [r["seed"] for r in res.rows]
    assert [int(r["total_steps"]) for r in back] == [r["total_steps"] for r in res.rows]
    with pytest.raises(ValueError, match="no rows"):
        write_rows_csv(tmp_path / "empty.csv", [])


def test_update_hook_is_checked_and_forces_the_reference_loop():
    from pegtutor.qlearning import q_update

    env = PegGridEnv(10)
    with pytest.raises(ValueError, match="update must be a function"):
        q_learning(env, 2, update=3)
    with pytest.raises(ValueError, match="no update function"):
        q_learning(env, 2, update=q_update, method="fast")
    assert q_learning(env, 2, update=q_update, seed=0).method == "python"
