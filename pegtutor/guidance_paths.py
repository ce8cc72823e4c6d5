"""Demonstrated paths and the steps to go along them: the first half of guided initialisation.

Steps 1 and 2 of :mod:`pegtutor.guidance` (section 3-2-2 of the source), before any field or
table is built:

1. **A path** is a sequence of cells ``(ix, iy)`` from wherever the demonstration starts to
   the goal, each step one move of the grid.  It comes from a hand-drawn list of waypoints
   (:func:`cell_path`), from world points in metres (:func:`world_path`) or from a shipped
   demo video (:func:`demo_paths`, through :mod:`pegtutor.video`); :func:`path_states` turns
   it into the grid's state indices.
2. **Steps to go.**  From a cell ``e`` of a path, following the path takes ``m(e)`` more steps
   to the goal.  From a cell ``s`` off the path, walking around the walls to the path
   (breadth-first search on the free cells, :func:`steps_to`) and then following it takes
   ``L(s)`` steps, entering the path at the best cell the walk can meet first
   (:func:`path_steps`).  Several paths combine by taking the best (the fewest steps).
   :func:`steps_to_return` is the discounted return of ``L`` steps of reward -1.

:func:`as_cells` and :func:`as_path_list` are the checks every function of guidance makes of
the cells and paths it is given.

Everything here is re-exported by :mod:`pegtutor.guidance`.

Taught in ``04_guided_q_learning.ipynb``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pegtutor.grid import PegGridEnv

__all__ = [
    "as_cells",
    "as_path_list",
    "cell_path",
    "demo_paths",
    "path_states",
    "path_steps",
    "steps_to",
    "steps_to_return",
    "world_path",
]


# -- 1. paths --------------------------------------------------------------------------------
def as_cells(env: PegGridEnv, cells, name: str = "path") -> np.ndarray:
    """Cells (k, 2) of ints inside the grid and free; ValueError naming the first bad one."""
    c = np.asarray(cells)
    if c.ndim != 2 or c.shape[1] != 2 or len(c) == 0:
        raise ValueError(
            f"{name} must be a non-empty sequence of cells (ix, iy), got shape {c.shape}"
        )
    if not np.all(np.isfinite(c)) or not np.all(c == np.round(c)):
        raise ValueError(f"{name} must hold whole cell indices (ix, iy), got {c.tolist()[:3]}...")
    c = c.astype(int)
    n = env.size
    for ix, iy in c:
        if not (0 <= ix < n and 0 <= iy < n):
            raise ValueError(f"{name}: cell ({ix}, {iy}) lies outside the {n} x {n} grid")
        if env.blocked[iy, ix]:
            raise ValueError(f"{name}: cell ({ix}, {iy}) is inside solid material (blocked)")
    return c


def _check_path(env: PegGridEnv, cells) -> np.ndarray:
    """A path: free cells, each step one move of the grid, ending at the goal."""
    c = as_cells(env, cells)
    states = c[:, 1] * env.size + c[:, 0]
    for i in range(len(states) - 1):
        if states[i + 1] not in env.next_state[states[i]] or states[i] == states[i + 1]:
            raise ValueError(
                f"path: the step from cell {tuple(c[i])} to {tuple(c[i + 1])} is not one move "
                f"of the grid (moves={env.n_moves}); join waypoints with cell_path"
            )
    if states[-1] != env.goal_state:
        raise ValueError(
            f"path: a demonstration ends in the hole, cell {env.cell_of(env.goal_state)}; "
            f"this one ends at {tuple(c[-1])} (cell_path joins the last waypoint to the goal)"
        )
    return c


def _shortest(env: PegGridEnv, a: int, b: int) -> list[int]:
    """Fewest-moves route of states from a to b (both included), by breadth-first search."""
    prev = {a: a}
    frontier = [a]
    while frontier and b not in prev:
        nxt = []
        for s in frontier:
            for s2 in env.next_state[s]:
                s2 = int(s2)
                if s2 not in prev:
                    prev[s2] = s
                    nxt.append(s2)
        frontier = nxt
    if b not in prev:
        raise ValueError(f"cell {env.cell_of(b)} cannot be reached from cell {env.cell_of(a)}")
    route = [b]
    while route[-1] != a:
        route.append(prev[route[-1]])
    return route[::-1]


def cell_path(env: PegGridEnv, waypoints) -> np.ndarray:
    """A path through hand-drawn waypoints: cells (k, 2) of ``(ix, iy)`` joined by shortest routes.

    Consecutive waypoints that are not one move apart are joined by a fewest-moves route
    around the walls, and the last waypoint is joined to the goal (a demonstration ends in
    the hole).  The path is *not* made loop-free: a learner's detours are kept, and
    :func:`potential` copes with them (it takes the best entry point).

    Parameters
    ----------
    env
        The grid.
    waypoints
        (k, 2) cells ``(ix, iy)``, ``iy = 0`` the bottom row; each must be free.

    Returns
    -------
    (m, 2) int array of cells, every step one move, the last cell the goal's.

    Taught in ``04_guided_q_learning.ipynb``.
    """
    c = as_cells(env, waypoints, "waypoints")
    states = [env.state_of(ix, iy) for ix, iy in c]
    if states[-1] != env.goal_state:
        states.append(env.goal_state)
    route = [states[0]]
    for s in states[1:]:
        if s != route[-1]:
            route.extend(_shortest(env, route[-1], s)[1:])
    return np.array([env.cell_of(s) for s in route], dtype=int)


def world_path(env: PegGridEnv, world_xy) -> np.ndarray:
    """A path from points in metres (T, 2), e.g. a tracked demo: :func:`pegtutor.video.path_to_cells`.

    The result is 4-connected and loop-free, from the start cell to the goal cell of
    ``env``'s scene (so it is a valid path for 4 and for 8 moves).
    """
    from pegtutor.video import path_to_cells

    return path_to_cells(np.asarray(world_xy, dtype=float), env.scene, env.size)


def demo_paths(env: PegGridEnv, names: str | Sequence[str]) -> list[np.ndarray]:
    """Paths tracked from the shipped demo videos ``names`` (``"good"``, ``"poor"``, ...).

    Each video is tracked and mapped to ``env``'s cells by :func:`pegtutor.demo.demo_cells`
    (about 0.2 s a video).
    """
    from pegtutor.demo import demo_cells

    if isinstance(names, str):
        names = [names]
    return [demo_cells(name, env.size, env.scene) for name in names]


def path_states(env: PegGridEnv, path) -> np.ndarray:
    """State ids (k,) of a path's cells (k, 2) ``(ix, iy)``: ``s = iy * N + ix``.

    For :func:`pegtutor.grid.plot_path` and for indexing fields such as Phi (S,) along a path.
    Taught in ``04_guided_q_learning.ipynb``.
    """
    c = as_cells(env, path)
    return c[:, 1] * env.size + c[:, 0]


def as_path_list(env: PegGridEnv, paths) -> list[np.ndarray]:
    """One path (k, 2) or several, as a list of checked paths (ValueError if there is none)."""
    if isinstance(paths, np.ndarray) and paths.ndim == 2:
        paths = [paths]
    elif len(paths) and np.ndim(paths[0]) == 1:  # a single path given as a list of pairs
        paths = [paths]
    out = [_check_path(env, p) for p in paths]
    if not out:
        raise ValueError("give at least one path")
    return out


# -- 2. steps to go --------------------------------------------------------------------------
def _predecessors(env: PegGridEnv) -> list[np.ndarray]:
    """``pred[s']``: the states from which one move leads to ``s'`` (moves that stay excluded)."""
    S, A = env.next_state.shape
    src = np.repeat(np.arange(S), A)
    dst = env.next_state.ravel()
    keep = (src != dst) & env.free[src]
    order = np.argsort(dst[keep], kind="stable")
    src, dst = src[keep][order], dst[keep][order]
    bounds = np.searchsorted(dst, np.arange(S + 1))
    return [src[bounds[s] : bounds[s + 1]] for s in range(S)]


def steps_to(env: PegGridEnv, sources, offsets=None) -> np.ndarray:
    """Fewest moves from every state to the first source met, around walls; with head starts.

    A breadth-first search backwards along the grid's moves, in which a walk *ends* at the
    first source it meets.  With ``offsets``, source ``i`` joins the search ``offsets[i]``
    steps late (Dial's bucketed breadth-first search), so the result is the least
    ``len(walk) + offsets[e]`` over the walks from ``s`` that meet a source first at ``e``;
    a source itself gets its own offset.  With the cells of a demonstrated path as sources
    and their steps to go along the path as offsets, this is ``L(s)`` of the module
    docstring: walk to the path, then follow it.  With zero offsets it is the plain distance
    to the nearest source.

    Parameters
    ----------
    env
        The grid (its ``next_state`` table: 4 or 8 moves, no cutting corners).
    sources
        State ids (K,).  A state listed twice keeps its smallest offset.
    offsets
        Non-negative integers (K,), default zeros.

    Returns
    -------
    (S,) float array: the number of moves, ``inf`` where no source can be reached (and on
    blocked cells).

    Taught in ``04_guided_q_learning.ipynb``.
    """
    src = np.asarray(sources, dtype=int).ravel()
    off = np.zeros(len(src), dtype=int) if offsets is None else np.asarray(offsets).ravel()
    if off.shape != src.shape or np.any(off < 0) or not np.all(off == np.round(off)):
        raise ValueError("offsets must be non-negative integers, one per source")
    if np.any((src < 0) | (src >= env.n_states)):
        raise ValueError(f"sources must be state ids in 0..{env.n_states - 1}")
    off = off.astype(int)
    pred = _predecessors(env)
    is_source = np.zeros(env.n_states, dtype=bool)
    is_source[src] = True
    dist = np.full(env.n_states, np.inf)
    order = np.argsort(off, kind="stable")
    src, off = src[order], off[order]
    i, level, current = 0, int(off[0]) if len(off) else 0, []
    while True:
        while i < len(src) and off[i] == level:  # sources whose head start is used up
            if dist[src[i]] == np.inf:
                dist[src[i]] = level
                current.append(int(src[i]))
            i += 1
        if not current:
            if i == len(src):
                return dist
            level = int(off[i])
            continue
        nxt = []
        for s in current:
            for p in pred[s]:
                if dist[p] == np.inf and not is_source[p]:  # a walk ends at its first source
                    dist[p] = level + 1
                    nxt.append(int(p))
        current, level = nxt, level + 1


def path_steps(env: PegGridEnv, paths) -> np.ndarray:
    """``L(s)``: steps from ``s`` to the goal by walking to a path and then following it.

    For one path: on the path, ``L(e) = m(e)``, the steps left along the path from ``e``
    (from its last visit, if the path comes back to ``e``); off the path, the walk around
    walls to the first path cell ``e`` it meets, plus ``m(e)``, the best such walk
    (:func:`steps_to`).  Several paths: the best of them, ``min_p L_p(s)``.  ``L(goal) = 0``;
    ``inf`` on blocked cells and on cells that cannot reach a path.

    The walk ends where it meets the path: were it allowed to cross the path to a better
    entry point, the goal itself (the last cell of every path) would be the best entry and
    ``L`` would be the shortest distance whatever the demo.

    Parameters
    ----------
    env
        The grid.
    paths
        One path (k, 2) of cells ``(ix, iy)`` or a list of them; each step one move, each
        ending at the goal (:func:`cell_path` makes one from waypoints).

    Returns
    -------
    (S,) float array.
    """
    L = np.full(env.n_states, np.inf)
    for p in as_path_list(env, paths):
        states = p[:, 1] * env.size + p[:, 0]
        L = np.minimum(L, steps_to(env, states, len(states) - 1 - np.arange(len(states))))
    return L


def steps_to_return(steps, gamma: float, step_reward: float = -1.0) -> np.ndarray:
    """Discounted return of ``L`` steps of reward ``r`` each: ``r (1 - gamma**L) / (1 - gamma)``.

    ``r * L`` when ``gamma = 1``.  ``L = inf`` (never arriving) gives ``r / (1 - gamma)``.
    """
    L = np.asarray(steps, dtype=float)
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must lie in [0, 1], got {gamma}")
    if gamma == 1.0:
        return step_reward * L + 0.0  # + 0.0 turns -0.0 into 0.0
    return step_reward * (1.0 - gamma**L) / (1.0 - gamma) + 0.0
