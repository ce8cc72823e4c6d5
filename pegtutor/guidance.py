"""Guided initialisation: from demonstrated paths to a potential field to an initial Q-table.

Section 3-2-2 of the source starts Q-learning from a table built out of the cells where the
demonstrated object was seen.  Read literally -- raise the value of the observed cells and
let it fall off with distance -- the table has no direction: every cell of the path looks
equally good, the hole no better than the start.  This module builds the field that does
carry direction, and the naive one beside it so the two can be compared.

1. **A path** is a sequence of cells ``(ix, iy)`` from wherever the demonstration starts to
   the goal (:func:`cell_path`, :func:`world_path`, :func:`demo_paths`);
2. **steps to go** ``L(s)``: from a cell off the path, the walk around the walls to the path
   and along it (:func:`steps_to`, :func:`path_steps`).  Both steps are in
   :mod:`pegtutor.guidance_paths` (re-exported here); this module starts at step 3.
3. **The potential** is the return of that walk with reward -1 a step discounted by gamma
   (:func:`potential`):

       Phi(s) = -(1 - gamma**L(s)) / (1 - gamma),     Phi(goal) = 0.

   It is the value of *one particular* policy (walk to the path, follow it), so it can only
   be below the best: ``Phi <= V*``, with equality where that walk is a shortest route.  (That holds on a grid
   without slip.  With slip the walk cannot be carried out exactly and Phi is only a guess --
   still a valid potential for shaping, which works with any Phi.)
4. **Initial tables** (:func:`initial_q`): ``Q0(s, a) = Phi(s)``, which is *exactly*
   potential-based reward shaping with ``F = gamma Phi(s') - Phi(s)`` (Ng, Harada & Russell
   1999; Wiewiora 2003): for the same random numbers, Q-learning from ``Q0 = Phi`` takes the
   same actions as Q-learning from zero on the shaped rewards, and shaping provably leaves the
   optimal policy unchanged, however bad the demo.  With the grid's model,
   ``Q0(s, a) = r(s, a) + gamma E[Phi(s')]`` (expected over slip) already ranks the actions:
   its greedy policy walks down ``L`` to the goal before any learning.  ``Q0 = Phi`` alone is
   flat across actions.  Off the path Phi is consistent (``Phi(s) = -1 + gamma Phi(s')`` for
   the best neighbour ``s'``, the next cell of the walk), so there the best move's value stays
   exactly ``Phi(s)``, tied with the moves not yet tried, until those are tried: notebook 04
   shows what that does to a greedy path.  On the path ``Phi(s)`` may be lower than
   ``-1 + gamma Phi(s')`` for a neighbour beside the path that beats the demo; everywhere
   ``Phi(s) <= max_a [-1 + gamma Phi(s')]``, one more way to see ``Phi <= V*``.
5. **The naive reading** (:func:`naive_field`): a bump of height ``h`` on every observed cell,
   falling off with (straight-line) distance.  It is flat along the path and optimistic
   (above every true value, which is negative), which is why it does not help.

:func:`compare` runs the experiment of notebook 04 and of ``python -m pegtutor reproduce``:
Q-learning from each initialisation on grids of growing size, over many seeds.

Taught in ``04_guided_q_learning.ipynb``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from pegtutor.grid import PegGridEnv, greedy_path, plot_greedy_arrows, plot_path, plot_values
from pegtutor.guidance_paths import (
    as_cells,
    as_path_list,
    cell_path,
    demo_paths,
    path_states,
    path_steps,
    steps_to,
    steps_to_return,
    world_path,
)
from pegtutor.qlearning import q_learning
from pegtutor.storage import write_rows_csv

__all__ = [
    "INITS",
    "GuidanceComparison",
    "cell_path",
    "compare",
    "demo_paths",
    "initial_q",
    "naive_field",
    "path_states",
    "path_steps",
    "plot_comparison",
    "plot_field",
    "plot_learning_curves",
    "potential",
    "q0_from_model",
    "q0_from_potential",
    "shaping_reward",
    "steps_to",
    "steps_to_return",
    "world_path",
]

#: The initialisations compared in notebook 04, with their labels.
INITS: dict[str, str] = {
    "zero": "Q0 = 0",
    "naive": "naive bumps",
    "potential": "Q0 = Φ(s)",
    "model": "Q0 = r + γΦ(s′)",
}


# -- 3. the potential ------------------------------------------------------------------------
def potential(env: PegGridEnv, paths, gamma: float = 0.99, step_reward: float = -1.0) -> np.ndarray:
    """The potential field Phi(s) of one or more demonstrated paths (section 3-2-2, done right).

    ``Phi(s)`` is the discounted return of walking from ``s`` to the best entry point of a
    path (around walls) and following the path into the hole, with reward ``step_reward``
    per step: ``Phi = steps_to_return(path_steps(env, paths), gamma)``.  Several paths
    combine by taking the best (the largest Phi).

    Properties (tested in ``tests/test_guidance.py``): ``Phi(goal) = 0``; ``Phi <= 0``; on a
    path, ``Phi`` is the return of the rest of the path; ``Phi <= V*`` (following a demo is
    at best optimal), with equality wherever walking to the path and following it is a
    shortest route; off the path Phi is consistent, ``Phi(s) = max_a [-1 + gamma Phi(s')]``,
    and on it ``Phi(s) <=`` that backup.

    Parameters
    ----------
    env
        The grid.
    paths
        One path (k, 2) or a list of paths (see :func:`path_steps`).
    gamma
        Discount factor in [0, 1].  With ``gamma = 1`` every free cell must reach a path.
    step_reward
        The reward of a step (the grid's is -1).

    Returns
    -------
    (S,) array.  Blocked cells, which are never entered, get 0 (as in
    :meth:`PegGridEnv.to_mdp`, where they are absorbing with reward 0).

    Taught in ``04_guided_q_learning.ipynb``.
    """
    gamma = float(gamma)
    L = path_steps(env, paths)
    lost = env.free & ~np.isfinite(L)
    if gamma == 1.0 and lost.any():
        raise ValueError(
            f"with gamma = 1 every free cell must reach a path; cell "
            f"{env.cell_of(int(np.flatnonzero(lost)[0]))} cannot"
        )
    phi = steps_to_return(L, gamma, step_reward)
    phi[~env.free] = 0.0
    return phi


def naive_field(
    env: PegGridEnv,
    paths,
    height: float = 1.0,
    width: float = 1.5,
    combine: str = "max",
) -> np.ndarray:
    """The literal reading of section 3-2-2: a bump of ``height`` on every observed cell.

    ``field(s) = height * exp(-|c_s - c|^2 / (2 width^2))`` combined over the observed cells
    ``c`` (by ``"max"``, or ``"sum"``), with ``|c_s - c|`` the straight-line distance in
    cells (the source speaks of distance from the field's centres; walls play no part).
    Unlike :func:`potential` it says *where the demo went*, not *how far the goal is*: along
    the path it is flat (``"max"``) or peaks where the path lingers (``"sum"``), and it is
    positive, so above every true value of the grid (which are all negative).

    Parameters
    ----------
    env
        The grid.
    paths
        Observed cells: one sequence (k, 2) of ``(ix, iy)`` or a list of them (any cells,
        not necessarily a connected path).
    height, width
        Peak value and width (in cells) of each bump.
    combine
        ``"max"`` (a plateau over the observed cells) or ``"sum"``.

    Returns
    -------
    (S,) array, 0 on blocked cells.

    Taught in ``04_guided_q_learning.ipynb``.
    """
    if combine not in ("max", "sum"):
        raise ValueError(f"combine must be 'max' or 'sum', got {combine!r}")
    if not width > 0:
        raise ValueError(f"width must be positive, got {width}")
    if isinstance(paths, np.ndarray) and paths.ndim == 2:
        paths = [paths]
    elif len(paths) and np.ndim(paths[0]) == 1:
        paths = [paths]
    cells = np.unique(np.concatenate([as_cells(env, p, "observed cells") for p in paths]), axis=0)
    n = env.size
    ix, iy = np.meshgrid(np.arange(n), np.arange(n))
    grid = np.stack([ix.ravel(), iy.ravel()], axis=1)  # state order: s = iy * n + ix
    d2 = ((grid[:, None, :] - cells[None, :, :]) ** 2).sum(axis=2)
    bumps = height * np.exp(-d2 / (2.0 * width**2))
    out = bumps.max(axis=1) if combine == "max" else bumps.sum(axis=1)
    out[~env.free] = 0.0
    return out


# -- 4. initial Q-tables ---------------------------------------------------------------------
def shaping_reward(Phi, gamma: float, s: int, s_next: int, terminated: bool) -> float:
    """The shaping reward ``F = gamma Phi(s') - Phi(s)`` of one step (Ng, Harada & Russell 1999).

    ``Phi`` has shape (S,).  When ``s'`` is terminal its potential counts as 0, so
    ``F = -Phi(s)`` there (an episode's shaped rewards then telescope to ``-Phi(s_0)``,
    whatever ``Phi`` holds at the goal); a truncated step is an ordinary one.  The learner
    sees ``r + F``.  The reference for the build-it exercise of
    ``04_guided_q_learning.ipynb``; ``q_learning(env, ..., shaping=lambda s, s2, done:
    shaping_reward(Phi, gamma, s, s2, done))`` learns with it.
    """
    Phi = np.asarray(Phi, dtype=float)
    if Phi.ndim != 1:
        raise ValueError(f"Phi must have shape (S,), got {Phi.shape}")
    future = 0.0 if terminated else gamma * float(Phi[s_next])
    return future - float(Phi[s])


def q0_from_potential(env: PegGridEnv, phi) -> np.ndarray:
    """``Q0(s, a) = Phi(s)`` for every action, shape (S, A): exactly potential-based shaping."""
    phi = np.asarray(phi, dtype=float)
    if phi.shape != (env.n_states,):
        raise ValueError(f"phi must have shape (S,) = ({env.n_states},), got {phi.shape}")
    return np.repeat(phi[:, None], env.n_moves, axis=1)


def q0_from_model(env: PegGridEnv, phi, gamma: float = 0.99) -> np.ndarray:
    """``Q0(s, a) = R(s, a) + gamma sum_s' P(s, a, s') Phi(s')`` with the grid's model, (S, A).

    One Bellman backup of Phi (Eq 3-4 with Phi for V): the reward of the move and the
    potential of where it leads, expected over slip as in :meth:`PegGridEnv.to_mdp`
    (computed from ``next_state`` without building the (S, A, S) array).  The goal (and the
    blocked cells) are absorbing with reward 0.
    """
    phi = np.asarray(phi, dtype=float)
    if phi.shape != (env.n_states,):
        raise ValueError(f"phi must have shape (S,) = ({env.n_states},), got {phi.shape}")
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must lie in [0, 1], got {gamma}")
    after = phi[env.next_state]  # (S, A): Phi of where each move leads without slip
    expected = (1.0 - env.slip) * after + env.slip * after.mean(axis=1, keepdims=True)
    R = np.full(env.next_state.shape, -1.0)
    absorbing = ~env.free.copy()
    absorbing[env.goal_state] = True
    R[absorbing] = 0.0
    return R + gamma * expected


def initial_q(
    env: PegGridEnv,
    kind: str,
    paths=None,
    gamma: float = 0.99,
    **naive: float | str,
) -> np.ndarray:
    """The initial table ``Q0`` (S, A) of one of :data:`INITS`.

    ``"zero"``: zeros.  ``"naive"``: :func:`naive_field` of the path's cells for every action
    (``naive`` passes ``height``, ``width``, ``combine``).  ``"potential"``: ``Phi(s)``.
    ``"model"``: ``r + gamma Phi(s')``.  All but ``"zero"`` need ``paths``.
    """
    if kind not in INITS:
        raise ValueError(f"kind must be one of {list(INITS)}, got {kind!r}")
    if kind == "zero":
        return np.zeros((env.n_states, env.n_moves))
    if paths is None:
        raise ValueError(f"initialisation {kind!r} needs the demonstrated paths")
    if kind == "naive":
        return q0_from_potential(env, naive_field(env, paths, **naive))
    phi = potential(env, paths, gamma)
    if kind == "potential":
        return q0_from_potential(env, phi)
    return q0_from_model(env, phi, gamma)


# -- 5. the experiment -----------------------------------------------------------------------
def _quantiles(values: list[float]) -> tuple[float, float, float]:
    """25th, 50th and 75th percentiles without interpolation (``inf`` = never)."""
    v = np.asarray(values, dtype=float)
    q = np.quantile(v, [0.25, 0.5, 0.75], method="inverted_cdf")
    return float(q[0]), float(q[1]), float(q[2])


@dataclass
class GuidanceComparison:
    """Runs of Q-learning from several initialisations on grids of several sizes (:func:`compare`).

    ``rows`` holds one dict per run (size, demo, init, seed); :meth:`summary` one per
    (size, demo, init); ``demo_lengths[(size, demo)]`` the steps of the tracked path.
    """

    rows: list[dict]
    params: dict
    demo_lengths: dict = field(default_factory=dict)

    def summary(self) -> list[dict]:
        """Per (size, demo, init): runs; share whose final greedy policy reaches the goal and
        share converged (greedy path a shortest one from some episode on); quartiles of the
        episodes to first success and to convergence, counting a run that never got there as
        ``inf``; median environment steps per run, median length of the run's last 10
        episodes (how the learner itself behaves, exploration included), and median wall
        time per run."""
        keys = []
        for r in self.rows:
            k = (r["size"], r["demo"], r["init"])
            if k not in keys:
                keys.append(k)
        out = []
        for size, demo, init in keys:
            rs = [r for r in self.rows if (r["size"], r["demo"], r["init"]) == (size, demo, init)]
            first = [np.inf if r["first_success"] is None else r["first_success"] for r in rs]
            conv = [np.inf if r["converged_at"] is None else r["converged_at"] for r in rs]
            out.append(
                {
                    "size": size,
                    "demo": demo,
                    "init": init,
                    "runs": len(rs),
                    "optimal_length": rs[0]["optimal_length"],
                    "success_rate": float(np.mean([r["reaches_goal"] for r in rs])),
                    "converged_rate": float(np.mean([r["converged_at"] is not None for r in rs])),
                    "first_success_q": _quantiles(first),
                    "converged_q": _quantiles(conv),
                    "median_steps": float(np.median([r["total_steps"] for r in rs])),
                    "median_late_length": float(np.median([r["late_length"] for r in rs])),
                    "median_wall_s": float(np.median([r["wall_s"] for r in rs])),
                }
            )
        return out

    def to_markdown(self) -> str:
        """The summary as a Markdown table (medians with the interquartile range)."""
        budget = self.params["n_episodes"]

        def q(t):
            lo, mid, hi = (f"> {budget}" if v == np.inf else f"{v:.0f}" for v in t)
            return f"{mid} [{lo}–{hi}]"

        lines = [
            "| grid | demo (path steps) | Q0 | runs | greedy reaches goal | converged "
            "| episodes to first success | episodes to convergence | env steps "
            "| steps per episode, last 10 | wall time |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for row in self.summary():
            n, demo = row["size"], row["demo"]
            shown = "–" if demo == "–" else f"{demo} ({self.demo_lengths[(n, demo)]})"
            lines.append(
                f"| {n}×{n} (shortest {row['optimal_length']}) | {shown} | {INITS[row['init']]} "
                f"| {row['runs']} | {row['success_rate']:.0%} | {row['converged_rate']:.0%} "
                f"| {q(row['first_success_q'])} | {q(row['converged_q'])} "
                f"| {row['median_steps']:,.0f} | {row['median_late_length']:.0f} "
                f"| {1000 * row['median_wall_s']:.1f} ms |"
            )
        return "\n".join(lines)

    def to_csv(self, path) -> None:
        """Write one line per run to a CSV file."""
        write_rows_csv(path, self.rows)


def compare(
    sizes: Sequence[int] = (10, 20, 30, 40, 60),
    seeds: Iterable[int] = range(10),
    n_episodes: int = 400,
    inits: Sequence[str] = tuple(INITS),
    demos: Sequence[str] | Mapping[str, Callable[[PegGridEnv], list]] = ("good", "poor"),
    alpha: float = 0.5,
    gamma: float = 0.99,
    epsilon: float = 0.1,
    max_steps: int | None = None,
    naive: dict | None = None,
    progress: bool = False,
    n_jobs: int | None = None,
) -> GuidanceComparison:
    """Q-learning on the peg grid from each initialisation, per grid size, demo and seed.

    Parameters
    ----------
    sizes
        Grid sizes N.
    seeds
        One run per seed (the same seeds for every initialisation).
    n_episodes
        Episode budget of every run.
    inits
        Keys of :data:`INITS`.  ``"zero"`` does not use a demo and runs once per size.
    demos
        Names of shipped demo videos (tracked with :func:`demo_paths`), or a mapping
        ``label -> f(env) -> paths`` (e.g. hand-drawn paths).
    alpha, gamma, epsilon
        Q-learning's settings (constants).
    max_steps
        The environment's step limit per episode (None: ``4 N^2``).
    naive
        Keyword arguments of :func:`naive_field`.
    progress
        A tqdm bar over the runs.
    n_jobs
        Worker processes for the runs (:func:`pegtutor.parallel.map_seeds`; None: the current
        setting, 1 unless ``reproduce --jobs`` set it).  The demos are tracked and the initial
        tables built here, once; the rows are the same for every ``n_jobs`` (but ``wall_s``).

    Returns
    -------
    GuidanceComparison
        One row per run with ``reaches_goal``, ``first_success``, ``converged_at``,
        ``total_steps``, ``late_length`` (mean length of the last 10 episodes) and ``wall_s``
        (the run's time, Q-learning only, fast path).

    Taught in ``04_guided_q_learning.ipynb``.
    """
    for k in inits:
        if k not in INITS:
            raise ValueError(f"unknown initialisation {k!r}; choose from {list(INITS)}")
    seeds = list(seeds)
    if not isinstance(demos, Mapping):
        names = list(demos)
        demos = {name: (lambda env, name=name: demo_paths(env, name)) for name in names}
    q_learning(PegGridEnv(10), 1, seed=0)  # compile the fast path before timing anything
    jobs = []
    for n in sizes:
        for init in inits:
            for demo in ["–"] if init == "zero" else list(demos):
                jobs.append((n, demo, init))
    from pegtutor.parallel import map_seeds

    demo_lengths, cache, tables = {}, {}, {}
    for n, demo, init in jobs:  # tracking and the initial tables: here, once per job
        env = PegGridEnv(size=n, max_steps=max_steps)
        paths = None
        if demo != "–":
            if (n, demo) not in cache:
                cache[(n, demo)] = demos[demo](env)
                demo_lengths[(n, demo)] = min(
                    len(p) - 1 for p in as_path_list(env, cache[(n, demo)])
                )
            paths = cache[(n, demo)]
        tables[(n, demo, init)] = initial_q(env, init, paths, gamma, **(naive or {}))
    rows = map_seeds(
        _compare_run,
        [(job, seed) for job in jobs for seed in seeds],
        n_jobs=n_jobs,
        desc="guided comparison",
        progress=progress,
        tables=tables,
        n_episodes=n_episodes,
        alpha=alpha,
        gamma=gamma,
        epsilon=epsilon,
        max_steps=max_steps,
    )
    params = {
        "sizes": list(sizes),
        "seeds": seeds,
        "n_episodes": n_episodes,
        "inits": list(inits),
        "demos": list(demos),
        "alpha": alpha,
        "gamma": gamma,
        "epsilon": epsilon,
        "max_steps": max_steps,
        "naive": naive or {},
    }
    return GuidanceComparison(rows, params, demo_lengths)


def _compare_run(
    task: tuple[tuple[int, str, str], int],
    tables: dict,
    n_episodes: int,
    alpha: float,
    gamma: float,
    epsilon: float,
    max_steps: int | None,
) -> dict:
    """One run of :func:`compare`: ``task = ((size, demo, init), seed)``, its row."""
    (n, demo, init), seed = task
    env = PegGridEnv(size=n, max_steps=max_steps)
    t0 = time.perf_counter()
    res = q_learning(
        env, n_episodes, alpha, gamma, epsilon, Q0=tables[(n, demo, init)], seed=seed, method="fast"
    )
    wall = time.perf_counter() - t0
    return {
        "size": n,
        "demo": demo,
        "init": init,
        "seed": seed,
        "optimal_length": env.optimal_length,
        "max_steps": env.max_steps,
        "reaches_goal": res.reaches_goal,
        "first_success": res.first_success,
        "converged_at": res.converged_at,
        "total_steps": res.total_steps,
        "final_greedy_length": int(res.greedy_lengths[-1]),
        "late_length": float(np.mean(res.lengths[-10:])),
        "wall_s": wall,
    }


# -- pictures --------------------------------------------------------------------------------
def plot_field(
    env: PegGridEnv,
    values,
    paths=None,
    Q=None,
    ax=None,
    title: str | None = None,
    cmap: str = "viridis",
    colorbar: bool = True,
    vmin: float | None = None,
    vmax: float | None = None,
):
    """A field (S,) over the grid, the demonstrated paths, and the greedy arrows and path of Q.

    ``paths``: one path (k, 2) or a list, drawn in the block's colour.  ``Q`` (S, A): its
    greedy actions as arrows (every tied action gets one) and its greedy path from the start
    in orange.  ``vmin``, ``vmax`` fix the colour scale.  Returns ax.
    """
    ax = plot_values(
        env, values, ax=ax, title=title, cmap=cmap, colorbar=colorbar, vmin=vmin, vmax=vmax
    )
    if paths is not None:
        if isinstance(paths, np.ndarray) and paths.ndim == 2:
            paths = [paths]
        for p in paths:
            p = np.asarray(p, dtype=int)
            plot_path(env, p[:, 1] * env.size + p[:, 0], ax=ax, color="w")
    if Q is not None:
        plot_greedy_arrows(env, Q, ax=ax, color="k" if env.size <= 30 else "0.2")
        plot_path(env, greedy_path(env, Q), ax=ax, color="tab:orange")
    return ax


_STYLE = {"zero": ("C7", "o"), "naive": ("C3", "v"), "potential": ("C0", "s"), "model": ("C2", "D")}


def plot_learning_curves(results: Mapping[str, object], ax=None, window: int = 10):
    """Episode lengths of several runs (``{init key: QLearningResult}``) on one axis, in the
    colours of :func:`plot_comparison`: each episode faint, the running mean over ``window``
    episodes bold, the shortest path dashed.  Returns ax."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(8, 4))
    optimal = None
    for kind, res in results.items():
        color = _STYLE[kind][0] if kind in _STYLE else None
        k = np.arange(1, res.n_episodes + 1)
        line = ax.plot(k, res.lengths, color=color, alpha=0.25, lw=0.8)[0]
        w = min(window, res.n_episodes)
        smooth = np.convolve(res.lengths, np.ones(w) / w, mode="valid")
        label = f"{INITS.get(kind, kind)}: converged at {res.converged_at}"
        ax.plot(k[w - 1 :], smooth, color=line.get_color(), lw=2, label=label)
        optimal = res.optimal_length
    if optimal is not None:
        ax.axhline(optimal, color="k", ls="--", lw=1, label="shortest path")
    ax.set_yscale("log")
    ax.set_xlabel("episode")
    ax.set_ylabel(f"steps in the episode (bold: mean of {window})")
    ax.legend(fontsize=8)
    return ax


def plot_comparison(result: GuidanceComparison, axes=None):
    """Three panels against grid size, one colour per initialisation (dashed: the poor demo).

    Left: share of seeds whose final greedy policy reaches the goal.  Middle: episodes to
    convergence, median with the interquartile range as error bars (a run that never
    converged counts as above the budget, drawn at the dotted line).  Right: median
    environment steps per run.  Returns the axes.
    """
    import matplotlib.pyplot as plt

    legend_ax = None
    if axes is None:
        # two rows of two: three panels and the legend, legible ~850 px wide
        _, grid = plt.subplots(2, 2, figsize=(10, 7.6), layout="constrained")
        axes, legend_ax = grid.flat[:3], grid[1, 1]
    budget = result.params["n_episodes"]
    summary = result.summary()
    demos = [d for d in dict.fromkeys(r["demo"] for r in summary) if d != "–"]
    groups = dict.fromkeys((r["init"], r["demo"]) for r in summary)
    for init, demo in groups:
        rs = [r for r in summary if (r["init"], r["demo"]) == (init, demo)]
        color, marker = _STYLE[init]
        ls = "-" if demo in ("–", demos[0] if demos else None) else "--"
        label = INITS[init] + ("" if demo == "–" else f", {demo} demo")
        sizes = np.array([r["size"] for r in rs], dtype=float)
        shift = 0.4 * (list(groups).index((init, demo)) - len(groups) / 2)
        axes[0].plot(
            sizes, [r["success_rate"] for r in rs], marker=marker, ls=ls, color=color, label=label
        )
        q = np.array([r["converged_q"] for r in rs])
        shown = np.minimum(q, budget * 1.3)
        axes[1].errorbar(
            sizes + shift,
            shown[:, 1],
            yerr=[shown[:, 1] - shown[:, 0], shown[:, 2] - shown[:, 1]],
            marker=marker,
            ls=ls,
            color=color,
            capsize=3,
            label=label,
        )
        axes[2].plot(
            sizes, [r["median_steps"] for r in rs], marker=marker, ls=ls, color=color, label=label
        )
    axes[0].set_ylim(-0.05, 1.05)
    axes[0].set_ylabel("share of seeds")
    axes[0].set_title(f"greedy policy reaches the goal\nafter {budget} episodes")
    axes[1].axhline(budget, color="k", ls=":", lw=1)
    axes[1].set_yscale("log")
    axes[1].set_ylabel("episodes to convergence (median, IQR)")
    axes[1].set_title("above the dotted line:\nnot converged in the budget")
    axes[2].set_yscale("log")
    axes[2].set_ylabel("environment steps per run (median)")
    axes[2].set_title("work done")
    for ax in axes:
        ax.set_xlabel("grid size N (N × N cells)")
    if legend_ax is None:
        axes[0].legend(fontsize=8)
    else:
        legend_ax.axis("off")
        legend_ax.legend(*axes[0].get_legend_handles_labels(), loc="center", title="Q0")
    return axes
