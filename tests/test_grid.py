"""The peg grid world: cells from the scene, moves, rewards, episodes, the exact MDP, pictures."""

import matplotlib
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from scipy import stats

from pegtutor.grid import (
    ACTION_NAMES,
    PegGridEnv,
    draw_grid,
    greedy_path,
    plot_greedy_arrows,
    plot_path,
    plot_values,
)
from pegtutor.mdp import value_iteration
from pegtutor.scene import COLORS, default_scene, obstacle_scene

matplotlib.use("Agg")


@pytest.mark.parametrize(
    "kwargs", [{}, {"moves": 8}, {"slip": 0.3}, {"size": 10, "moves": 8, "slip": 0.5}]
)
@pytest.mark.filterwarnings("ignore:.*alternative render modes")  # no registry spec: fine
def test_passes_gymnasium_env_checker(kwargs):
    env = PegGridEnv(**{"size": 12, **kwargs, "render_mode": "rgb_array"})
    check_env(env.unwrapped, skip_render_check=False)


def test_cells_come_from_the_scene():
    scene = default_scene()
    env = PegGridEnv(20, scene=scene)
    assert np.array_equal(env.blocked, scene.occupancy(20))
    sx, sy = scene.to_cell(scene.start_xy, 20)
    gx, gy = scene.to_cell(scene.target, 20)
    assert env.start_state == sy * 20 + sx and env.cell_of(env.start_state) == (sx, sy)
    assert env.goal_state == gy * 20 + gx
    assert env.state_at(scene.target) == env.goal_state
    for s in (0, 57, 399):
        assert env.state_of(*env.cell_of(s)) == s
    # the goal is at the bottom of the hole: the cell below it is table
    assert env.blocked[gy - 1, gx] and not env.blocked[gy, gx]


def test_moves_walls_and_edges():
    env = PegGridEnv(10)
    n = 10
    right, up, left, down = range(4)
    top_left = env.state_of(0, n - 1)
    env.reset(options={"state": top_left})
    assert env.step(left)[0] == top_left  # off the grid: stays
    assert env.step(up)[0] == top_left
    assert env.step(right)[0] == env.state_of(1, n - 1)
    # just above the table surface: moving down bumps into the table
    above_table = env.state_of(1, 4)
    assert env.blocked[3, 1] and not env.blocked[4, 1]
    env.reset(options={"state": above_table})
    s, r, term, trunc, info = env.step(down)
    assert s == above_table and r == -1.0 and not term and not trunc
    assert info["cell"] == (1, 4)
    assert ACTION_NAMES[:4] == ("right", "up", "left", "down")


def test_diagonals_do_not_cut_corners():
    env = PegGridEnv(10, moves=8)
    _, gy = env.cell_of(env.goal_state)
    hole_cols = [ix for ix in range(10) if not env.blocked[gy, ix]]
    left_col = min(hole_cols)  # the hole's leftmost column; left of it is table
    above = env.state_of(left_col - 1, 4)  # above the table, diagonally up-left of the hole
    assert env.blocked[3, left_col - 1] and not env.blocked[3, left_col]
    down_right = 7
    assert env.next_state[above, down_right] == above  # would clip the table's corner
    inside = env.state_of(left_col + 1, 4)
    assert env.next_state[inside, 6] == env.state_of(left_col, 3)  # down-left into the hole


def test_reward_termination_and_truncation():
    env = PegGridEnv(10, max_steps=5)
    env.reset(seed=0)
    for t in range(1, 6):
        _, r, term, trunc, info = env.step(1)  # up, towards the top wall
        assert r == -1.0 and not term and info["steps"] == t
    assert trunc
    above_goal = env.goal_state + 10
    env.reset(options={"state": above_goal})
    s, r, term, trunc, _ = env.step(3)
    assert s == env.goal_state and r == -1.0 and term and not trunc
    with pytest.raises(ValueError, match="action"):
        env.step(4)


def test_to_mdp_agrees_with_step_everywhere_without_slip():
    env = PegGridEnv(10, moves=8)
    mdp = env.to_mdp(0.9)
    for s in np.flatnonzero(env.free):
        if s == env.goal_state:
            assert np.all(mdp.P[s, :, s] == 1) and np.all(mdp.R[s] == 0)
            continue
        for a in range(8):
            env.reset(options={"state": int(s)})
            s2, r, term, _, _ = env.step(a)
            assert mdp.P[s, a, s2] == 1.0 and mdp.R[s, a] == r
            assert term == (s2 == env.goal_state)


@pytest.mark.parametrize("moves", [4, 8])
def test_sampled_transitions_agree_with_P(moves):
    """Chi-square goodness of fit of 4000 sampled steps per (s, a) against P[s, a]."""
    env = PegGridEnv(10, moves=moves, slip=0.4)
    mdp = env.to_mdp()
    env.reset(seed=123)
    rng = np.random.default_rng(0)
    free = [s for s in np.flatnonzero(env.free) if s != env.goal_state]
    pairs = [(int(s), int(rng.integers(moves))) for s in rng.choice(free, size=6, replace=False)]
    pairs.append((env.goal_state + 10, 3))  # next to the goal: a terminating transition
    n = 4000
    for s, a in pairs:
        counts = np.zeros(env.n_states)
        for _ in range(n):
            env.reset(options={"state": s})
            counts[env.step(a)[0]] += 1
        p = mdp.P[s, a]
        support = p > 0
        assert counts[~support].sum() == 0
        assert stats.chisquare(counts[support], n * p[support]).pvalue > 1e-3


def test_optimal_values_are_shortest_paths():
    gamma = 0.95
    tall_wall = default_scene().with_obstacle(height=0.5)  # higher than the start: go over it
    for scene in (default_scene(), obstacle_scene(), tall_wall):
        env = PegGridEnv(20, scene=scene)
        V, Q = value_iteration(env.to_mdp(gamma), tol=1e-11)
        L = env.optimal_length  # breadth-first search, independent of value iteration
        assert V[env.start_state] == pytest.approx(-(1 - gamma**L) / (1 - gamma), abs=1e-8)
        path = greedy_path(env, Q)
        assert path[-1] == env.goal_state and len(path) == L + 1
    assert PegGridEnv(20, scene=tall_wall).optimal_length > PegGridEnv(20).optimal_length


def test_slip_makes_values_worse():
    V0, _ = value_iteration(PegGridEnv(10).to_mdp(0.9))
    V1, _ = value_iteration(PegGridEnv(10, slip=0.5).to_mdp(0.9))
    env = PegGridEnv(10)
    assert V1[env.start_state] < V0[env.start_state]


def test_render_shows_solids_start_goal_and_block():
    env = PegGridEnv(10, render_mode="rgb_array", cell_px=8)
    env.reset()
    img = env.render()
    assert img.shape == (80, 80, 3) and img.dtype == np.uint8

    def colour(s):
        ix, iy = env.cell_of(s)
        return tuple(img[(9 - iy) * 8 + 4, ix * 8 + 4])

    assert colour(env.start_state) == COLORS["block"]  # the block is on the start
    assert colour(env.goal_state) == COLORS["target"]
    assert colour(0) == COLORS["table"]
    assert colour(99) == COLORS["background"]
    env.step(0)
    assert env.render()[(9 - env.cell_of(env.start_state)[1]) * 8 + 4, 0].tolist() != []
    assert PegGridEnv(10).render() is None


def test_plot_helpers_draw_what_they_are_given():
    env = PegGridEnv(10)
    V, Q = value_iteration(env.to_mdp(0.9))
    ax = plot_values(env, V)
    assert len(ax.images) == 2  # the grid beneath, the values over it
    values = ax.images[1].get_array()
    assert values.mask[0, 0] and values[env.cell_of(env.start_state)[::-1]] == pytest.approx(
        V[env.start_state]
    )
    ax = plot_greedy_arrows(env, Q, ax=draw_grid(env))
    n_arrows = ax.collections[-1].get_offsets().shape[0]
    free = np.flatnonzero(env.free)
    free = free[free != env.goal_state]
    mask = Q[free] >= Q[free].max(axis=1, keepdims=True) - 1e-9
    assert n_arrows == mask.sum()
    ax = plot_path(env, greedy_path(env, Q), label="greedy")
    xy = ax.lines[-2].get_xydata()  # the path (the last line is its end marker)
    assert len(xy) == env.optimal_length + 1
    assert np.allclose(
        xy[-1], default_scene().cell_center(np.array(env.cell_of(env.goal_state)), 10)
    )
    with pytest.raises(ValueError, match="shape"):
        plot_values(env, V[:-1])
    with pytest.raises(ValueError, match="shape"):
        plot_greedy_arrows(env, Q[:, :2])


def test_greedy_path_stops_on_a_loop():
    env = PegGridEnv(10)
    Q = np.zeros((env.n_states, 4))
    Q[:, 1] = 1.0  # always up: ends against the top wall
    path = greedy_path(env, Q)
    assert path[-1] != env.goal_state and len(set(path)) == len(path)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"size": 1}, "size"),
        ({"size": 8}, "too coarse"),
        ({"moves": 6}, "moves"),
        ({"slip": 1.5}, "slip"),
        ({"max_steps": 0}, "max_steps"),
        ({"render_mode": "human"}, "render_mode"),
    ],
)
def test_bad_arguments_raise(kwargs, message):
    with pytest.raises(ValueError, match=message):
        PegGridEnv(**{"size": 10, **kwargs})


def test_reset_to_a_blocked_cell_is_refused():
    env = PegGridEnv(10)
    with pytest.raises(ValueError, match="free cell"):
        env.reset(options={"state": 0})
