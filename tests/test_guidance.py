"""pegtutor.guidance: paths, the potential field, initial tables, and shaping equivalence.

Distances are checked against scipy's graph shortest paths, potentials against value
iteration and against explicit sums of rewards, the model-based table against the grid's
exact MDP, and the equivalence of Q0 = Phi with potential-based shaping episode by episode.
"""

import itertools
from functools import cache

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path

from pegtutor.grid import PegGridEnv, greedy_path
from pegtutor.guidance import (
    compare,
    initial_q,
    naive_field,
    potential,
    q0_from_model,
    q0_from_potential,
)
from pegtutor.guidance_paths import cell_path, path_states, path_steps, steps_to, world_path
from pegtutor.mdp import greedy_actions, value_iteration
from pegtutor.qlearning import q_learning


@cache
def env_of(n: int, moves: int = 4, slip: float = 0.0) -> PegGridEnv:
    return PegGridEnv(size=n, moves=moves, slip=slip)


@cache
def optimal(n: int, moves: int = 4, gamma: float = 0.99):
    return value_iteration(env_of(n, moves).to_mdp(gamma))


def states_of(env, cells):
    cells = np.asarray(cells)
    return cells[:, 1] * env.size + cells[:, 0]


def cells_of(env, states):
    return np.array([env.cell_of(s) for s in states])


def move_graph(env, sinks=()):
    """Directed graph of the grid's moves (an edge s -> s' per distinct move), as scipy wants.

    ``sinks`` lose their outgoing edges (a walk ends there)."""
    S = env.n_states
    rows, cols = [], []
    for s in np.flatnonzero(env.free):
        if s in sinks:
            continue
        for s2 in set(env.next_state[s].tolist()) - {s}:
            rows.append(s)
            cols.append(s2)
    return csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(S, S))


def detour_path(env):
    """A hand-drawn poor demo: up to the top-left corner, across, back down into the hole."""
    n = env.size
    free = ~env.blocked
    top = max(iy for iy in range(n) if free[iy, 0] and free[iy, n - 1])
    waypoints = [env.cell_of(env.start_state), (0, top), (n - 1, top)]
    return cell_path(env, waypoints)


# -- distances -----------------------------------------------------------------------------------
@pytest.mark.parametrize("moves", [4, 8])
def test_steps_to_matches_scipy_shortest_paths(moves):
    env = env_of(20, moves)
    rng = np.random.default_rng(0)
    sources = rng.choice(np.flatnonzero(env.free), 5, replace=False)
    ours = steps_to(env, sources)
    # distances from every state *to* the sources: search the reversed graph from each source
    d = shortest_path(move_graph(env).T, unweighted=True, indices=sources)
    theirs = d.min(axis=0)
    assert np.array_equal(ours[env.free], theirs[env.free])
    assert np.all(np.isinf(ours[~env.free]))
    # around walls, not through them: somewhere the distance exceeds the city-block one
    cs = cells_of(env, sources)
    allc = cells_of(env, np.arange(env.n_states))
    manhattan = np.abs(allc[:, None, :] - cs[None]).sum(axis=2).min(axis=1)
    if moves == 4:
        assert np.all(ours[env.free] >= manhattan[env.free])
        assert np.any(ours[env.free] > manhattan[env.free])


@pytest.mark.parametrize("which", ["poor", "detour"])
def test_path_steps_is_walk_to_the_path_then_follow_it(which):
    env = env_of(20)
    path = world_path(env, poor_world()) if which == "poor" else detour_path(env)
    states = states_of(env, path)
    m = {}
    for i, s in enumerate(states):  # steps left from the last visit of each cell
        m[int(s)] = len(states) - 1 - i
    entries = np.array(sorted(m))
    # a walk ends when it meets the path: path cells have no way out in this graph
    d = shortest_path(
        move_graph(env, sinks=set(entries.tolist())).T, unweighted=True, indices=entries
    )
    expected = (d + np.array([m[e] for e in entries])[:, None]).min(axis=0)
    L = path_steps(env, path)
    assert np.array_equal(L[env.free], expected[env.free])
    assert L[env.goal_state] == 0


@cache
def poor_world():
    """A detour in world coordinates (metres), like a tracked poor demo."""
    from pegtutor.scene import default_scene

    sc = default_scene()
    pts = [sc.start_xy, (0.15, 0.9), (0.45, 0.9), (0.35, 0.6), (0.9, 0.62), sc.target]
    t = np.linspace(0, 1, 40)
    return np.concatenate([np.outer(1 - t, a) + np.outer(t, b) for a, b in itertools.pairwise(pts)])


# -- the potential -------------------------------------------------------------------------------
@pytest.mark.parametrize("moves", [4, 8])
def test_potential_properties_against_value_iteration(moves):
    gamma = 0.99
    env = env_of(20, moves)
    V, _ = optimal(20, moves, gamma)
    for path in (world_path(env, poor_world()), detour_path(env)):
        phi = potential(env, path, gamma)
        assert phi[env.goal_state] == 0.0
        assert np.all(phi <= 0.0)
        # on the path: the discounted return of the rest of it, summed reward by reward
        states = states_of(env, path)
        for i in range(0, len(states), 3):
            last = len(states) - 1 - list(states[::-1]).index(states[i])  # a path may come back
            rest = len(states) - 1 - last
            assert phi[states[i]] == pytest.approx(-sum(gamma**t for t in range(rest)), abs=1e-9)
        # following a demo is at best optimal
        assert np.all(phi <= V + 1e-9)
        assert np.any(phi[env.free] < V[env.free] - 1.0)  # and these demos are not


def test_potential_is_consistent_off_the_path_and_below_one_backup_on_it():
    """Off the path Phi(s) = max_a [-1 + gamma Phi(s')] (the walk's next cell is a best
    neighbour); on the path Phi(s) equals the backup through the demo's next cell and may be
    below the best one, where a neighbour beats the demo; everywhere Phi <= the backup."""
    gamma = 0.99
    env = env_of(20)
    path = detour_path(env)
    phi = potential(env, path, gamma)
    step = -1.0 + gamma * phi[env.next_state]  # (S, A): return of one move, then Phi
    backup = step.max(axis=1)
    states = states_of(env, path)
    on = np.zeros(env.n_states, dtype=bool)
    on[states] = True
    cells = env.free.copy()
    cells[env.goal_state] = False
    assert np.allclose(backup[cells & ~on], phi[cells & ~on], atol=1e-9)
    assert np.all(phi[cells] <= backup[cells] + 1e-9)
    last = {int(s): i for i, s in enumerate(states)}  # the path comes back: count from there
    for s, i in last.items():  # the demo's own step from the last visit keeps Phi exactly
        if s != env.goal_state and last[int(states[i + 1])] == i + 1:
            assert -1.0 + gamma * phi[states[i + 1]] == pytest.approx(phi[s], abs=1e-9)
    assert np.any(backup[cells & on] > phi[cells & on] + 0.5)  # the detour can be cut short


def test_potential_equals_optimal_values_on_a_shortest_path_and_combines_by_max():
    gamma = 0.95
    env = env_of(10)
    V, Q = value_iteration(env.to_mdp(gamma))
    best = cells_of(env, greedy_path(env, Q))
    phi = potential(env, best, gamma)
    on = states_of(env, best)
    assert np.allclose(phi[on], V[on], atol=1e-9)
    # several paths: the best of them; with a shortest path from every free cell, Phi = V*
    others = [cells_of(env, _greedy_from(env, Q, s)) for s in np.flatnonzero(env.free)]
    assert np.allclose(potential(env, others, gamma), V, atol=1e-9)
    two = [best, detour_path(env)]
    assert np.array_equal(
        potential(env, two, gamma),
        np.maximum(potential(env, two[0], gamma), potential(env, two[1], gamma)),
    )


def _greedy_from(env, Q, s):
    policy = np.argmax(greedy_actions(Q), axis=1)
    route = [int(s)]
    while route[-1] != env.goal_state:
        route.append(int(env.next_state[route[-1], policy[route[-1]]]))
    return route


def test_undiscounted_potential_is_minus_the_steps():
    env = env_of(10)
    path = detour_path(env)
    assert np.array_equal(potential(env, path, 1.0)[env.free], -path_steps(env, path)[env.free])


# -- initial tables ------------------------------------------------------------------------------
@pytest.mark.parametrize("moves,slip", [(4, 0.0), (8, 0.2)])
def test_model_table_is_one_bellman_backup_of_phi(moves, slip):
    gamma = 0.9
    env = env_of(10, moves, slip)
    phi = potential(env, detour_path(env), gamma)
    mdp = env.to_mdp(gamma)
    expected = mdp.R + gamma * mdp.P @ phi
    assert np.allclose(q0_from_model(env, phi, gamma), expected, atol=1e-12)
    assert np.array_equal(q0_from_potential(env, phi)[:, -1], phi)


def test_model_table_walks_down_the_potential_from_the_first_episode():
    for n in (10, 20, 30):
        env = env_of(n)
        path = world_path(env, good_world(n))
        Q0 = initial_q(env, "model", path)
        route = greedy_path(env, Q0)
        assert route[-1] == env.goal_state
        assert len(route) - 1 == path_steps(env, path)[env.start_state]
        for seed in range(3):
            res = q_learning(env, 5, 0.5, 0.99, 0.1, Q0=Q0, seed=seed)
            assert res.first_success == 1


def good_world(n):
    from pegtutor.scene import default_scene

    sc = default_scene()
    pts = [sc.start_xy, (0.45, 0.70), (0.65, 0.57), (0.7, 0.47), sc.target]
    t = np.linspace(0, 1, 30)
    return np.concatenate([np.outer(1 - t, a) + np.outer(t, b) for a, b in itertools.pairwise(pts)])


def test_naive_field_is_flat_along_the_path_and_gives_no_direction():
    env = env_of(20)
    path = world_path(env, good_world(20))
    field = naive_field(env, path, height=1.0, width=1.5)
    on = states_of(env, path)
    assert np.allclose(field[on], 1.0)  # the goal looks no better than the start
    assert np.all(field[env.free] > 0)  # above every true value (all are <= 0)
    Q0 = initial_q(env, "naive", path, width=1.5)
    assert greedy_actions(Q0)[on].all()  # every action ties on the path
    assert greedy_path(env, Q0)[-1] != env.goal_state
    summed = naive_field(env, path, combine="sum")
    assert summed[on].max() > summed[env.goal_state]  # "sum" peaks away from the hole


# -- shaping equivalence -------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["fast", "python"])
@pytest.mark.parametrize("slip", [0.0, 0.1])
def test_q0_phi_and_shaping_give_identical_episodes(method, slip):
    gamma = 0.99
    env = PegGridEnv(size=10, slip=slip)
    phi = potential(env, world_path(env, poor_world()), gamma)
    for seed in range(3):
        a = q_learning(
            env, 60, 0.5, gamma, 0.1, Q0=q0_from_potential(env, phi), seed=seed, method=method
        )
        b = q_learning(env, 60, 0.5, gamma, 0.1, shaping=phi, seed=seed, method=method)
        assert np.array_equal(a.lengths, b.lengths)
        assert np.array_equal(a.returns, b.returns)
        assert np.array_equal(a.visits, b.visits)  # the same actions in the same states
        assert np.allclose(a.Q, b.Q + phi[:, None], atol=1e-9)  # Wiewiora: Q = Q_shaped + Phi


def test_fast_and_python_paths_agree_from_a_guided_table():
    env = PegGridEnv(size=10)
    Q0 = initial_q(env, "potential", detour_path(env))
    a = q_learning(env, 40, 0.5, 0.99, 0.1, Q0=Q0, seed=7, method="fast")
    b = q_learning(env, 40, 0.5, 0.99, 0.1, Q0=Q0, seed=7, method="python")
    assert np.array_equal(a.lengths, b.lengths)
    assert np.allclose(a.Q, b.Q, atol=1e-12)


def test_a_bad_demo_does_not_change_what_is_learned():
    """Policy invariance: from a detour's potential, learning still ends on a shortest path."""
    env = PegGridEnv(size=10)
    Q0 = initial_q(env, "potential", detour_path(env))
    res = q_learning(env, 1500, 0.5, 0.99, 0.1, Q0=Q0, seed=0)
    assert res.greedy_lengths[-1] == env.optimal_length


# -- bad input and the experiment ----------------------------------------------------------------
def test_paths_are_checked_and_waypoints_joined():
    env = env_of(10)
    gx, gy = env.cell_of(env.goal_state)
    sx, sy = env.cell_of(env.start_state)
    with pytest.raises(ValueError, match="ends in the hole"):
        potential(env, [(sx, sy)])
    with pytest.raises(ValueError, match="not one move"):
        potential(env, [(sx, sy), (gx, gy)])
    blocked = np.argwhere(env.blocked)[0][::-1]
    with pytest.raises(ValueError, match="blocked"):
        cell_path(env, [tuple(blocked)])
    with pytest.raises(ValueError, match="outside"):
        cell_path(env, [(10, 0)])
    path = cell_path(env, [(sx, sy), (0, sy), (sx, sy)])
    steps = np.abs(np.diff(path, axis=0)).sum(axis=1)
    assert np.all(steps == 1) and tuple(path[-1]) == (gx, gy)
    assert (0, sy) in map(tuple, path)


def test_compare_rows_and_summary():
    res = compare(
        sizes=(10,),
        seeds=range(3),
        n_episodes=30,
        inits=("zero", "model"),
        demos={"drawn": lambda env: [detour_path(env)]},
    )
    assert len(res.rows) == 6
    model = next(r for r in res.summary() if r["init"] == "model")
    assert model["success_rate"] == 1.0 and model["first_success_q"] == (1.0, 1.0, 1.0)
    assert "Q0 = r + γΦ(s′)" in res.to_markdown()


def test_shipped_demos_guide_the_greedy_policy_from_the_first_episode():
    """The tracked good and poor demos: r + gamma Phi(s') succeeds after one episode; Phi <= V*."""
    from pegtutor.guidance import demo_paths

    for n in (10, 20):
        env = env_of(n)
        V, _ = optimal(n)
        for path in demo_paths(env, ["good", "poor"]):
            assert np.all(potential(env, path) <= V + 1e-9)
            Q0 = initial_q(env, "model", path)
            for seed in range(3):
                assert q_learning(env, 3, 0.5, 0.99, 0.1, Q0=Q0, seed=seed).first_success == 1


def test_path_states_number_cells_as_the_grid_does():
    env = env_of(10)
    path = detour_path(env)
    assert path_states(env, path).tolist() == [env.state_of(ix, iy) for ix, iy in path]
    with pytest.raises(ValueError, match="outside"):
        path_states(env, [(10, 9)])
