"""Tabular Q-learning (Eq 3-5, 3-6) for any Gymnasium environment with Discrete spaces.

After each step ``(s, a, r, s')`` only the entry ``Q[s, a]`` changes:

- Eq 3-5: ``Q[s, a] <- (1 - alpha) Q[s, a] + alpha (r + gamma V(s'))``, written here as
  ``Q[s, a] += alpha * (target - Q[s, a])`` with ``target = r + gamma V(s')``;
- Eq 3-6: ``V(s') = max_a' Q[s', a']``, the best the table says can be done from ``s'`` --
  except when ``s'`` is terminal, where ``V(s') = 0`` (there is no future after the goal;
  the source does not say, and bootstrapping from a terminal entry would be wrong).

A *truncated* episode (a step limit, not the task, ended it) still bootstraps: the state it
stopped in has a future, the learner just stopped watching.

Actions are epsilon-greedy.  Every step draws ``u = rng.random()``; if ``u < epsilon`` the
action is ``int(rng.random() * A)``; otherwise it is greedy, the ties (values within
``TIE_TOL = 1e-9`` of the best) broken by one more draw, ``ties[int(rng.random() * k)]``,
when there are ``k > 1`` of them.  Spelling out the draws is what lets two
implementations -- the reference loop through ``env.step`` and the compiled fast path for
:class:`~pegtutor.grid.PegGridEnv` -- take the same random stream and give identical Q.

The two loops (the reference one and the compiled fast path, and why the fast path is
worth numba as a dependency) are in :mod:`pegtutor.qlearning_loops`.

Randomness.  ``seed`` seeds ``rng = numpy.random.default_rng(seed)``; the environment is
reset with ``seed=int(rng.integers(2**31))`` at the first episode (and unseeded later,
Gymnasium's convention), then ``rng`` is the agent's.  The first ``k`` episodes of a run are
therefore the same whatever ``n_episodes`` is.

Reward shaping (used by notebook 04).  ``shaping`` adds ``F`` to every reward the learner
sees (the returns recorded stay the environment's).  Either a potential ``Phi`` of shape
(S,), giving ``F = gamma * Phi[s'] - Phi[s]`` with ``Phi[s'] = 0`` when ``s'`` is terminal
(Ng, Harada & Russell 1999), or a callable ``F(s, s_next, terminated) -> float`` (reference
path only).  Q-learning from ``Q0[s, a] = Phi[s]`` and Q-learning from zero with the
potential make the same choices step for step, with ``Q = Q_shaped + Phi`` (Wiewiora 2003).

Symbols follow ``notebooks/notation.md``: states ``s, s'`` (the source's ``x, y``), the update
counter ``t`` (the source's ``n``), step size ``alpha``, exploration rate ``epsilon``.

Taught in ``02_q_learning.ipynb``.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import gymnasium as gym
import numpy as np

from pegtutor import validation as check

if TYPE_CHECKING:
    from matplotlib.axes import Axes

from pegtutor.qlearning_loops import (
    compiled_kernel,
    compiled_loop,
    greedy_episode_succeeds,
    reference_loop,
)
from pegtutor.scene import Scene
from pegtutor.storage import write_rows_csv

__all__ = [
    "QLearningResult",
    "SweepResult",
    "VisitSchedule",
    "exponential_decay",
    "linear_decay",
    "plot_learning_curve",
    "plot_sweep",
    "q_learning",
    "q_update",
    "sweep",
]


# -- schedules ------------------------------------------------------------------------------
@dataclass(frozen=True)
class VisitSchedule:
    """Step size ``alpha = scale / n(s, a) ** power``, ``n`` counting the updates of (s, a).

    With ``1/2 < power <= 1`` the step sizes satisfy the Robbins-Monro conditions
    (sum alpha = inf, sum alpha^2 < inf) under which Q-learning converges to Q*.
    """

    power: float = 0.8
    scale: float = 1.0

    def __post_init__(self) -> None:
        if not 0 < self.power <= 1 or not 0 < self.scale <= 1:
            raise ValueError(
                f"VisitSchedule needs 0 < power <= 1 and 0 < scale <= 1, got power="
                f"{self.power}, scale={self.scale}"
            )


def linear_decay(start: float, end: float, n: int) -> Callable[[int], float]:
    """A schedule of the episode ``k``: from ``start`` to ``end`` linearly over ``n``
    episodes, then ``end``."""
    if n < 1:
        raise ValueError(f"linear_decay needs n >= 1 episodes, got {n}")
    return lambda k: start + (end - start) * min(k, n) / n


def exponential_decay(start: float, end: float, half_life: float) -> Callable[[int], float]:
    """A schedule of the episode ``k``: ``end + (start - end) * 0.5 ** (k / half_life)``."""
    if not half_life > 0:
        raise ValueError(f"half_life must be positive, got {half_life}")
    return lambda k: end + (start - end) * 0.5 ** (k / half_life)


def _per_episode(value, n: int, name: str, low: float, high: float, low_open: bool):
    """A constant, a sequence of length n or a callable f(k) as an array of n floats."""
    if callable(value):
        arr = np.array([float(value(k)) for k in range(n)])
    elif np.ndim(value) == 0:
        arr = np.full(n, float(value))
    else:
        arr = np.asarray(value, dtype=float)
        if arr.shape != (n,):
            raise ValueError(
                f"{name} as a sequence needs one value per episode ({n}), got {arr.shape}"
            )
    below = (arr <= low) if low_open else (arr < low)
    if n and (np.any(below) or np.any(arr > high) or not np.all(np.isfinite(arr))):
        bad = arr[below | (arr > high) | ~np.isfinite(arr)][0]
        interval = f"({low}, {high}]" if low_open else f"[{low}, {high}]"
        raise ValueError(f"{name} must lie in {interval}, got {bad}")
    return arr


# -- the result -----------------------------------------------------------------------------
@dataclass
class QLearningResult:
    """What :func:`q_learning` returns.

    Attributes
    ----------
    Q
        The learned table, shape (S, A).
    returns
        Undiscounted sum of the environment's rewards per episode, shape (n_episodes,)
        (shaping is not included).  On the peg grid this is minus the episode's length.
    lengths
        Steps per episode, shape (n_episodes,).
    terminated
        Whether each episode ended in a terminal state (rather than by truncation).
    reaches_goal
        Whether the final greedy policy (lowest-index ties) reaches the goal: on the peg
        grid, ``greedy_lengths[-1] >= 0``; elsewhere one greedy episode on a copy of the
        environment that ends ``terminated`` (in one of ``goal_states`` when given).
    greedy_lengths
        Peg grid only (None elsewhere): after each episode, the number of steps the greedy
        policy takes from the start to the goal without slipping (:func:`greedy_path`),
        or -1 if it does not get there.  Shape (n_episodes,).
    optimal_length
        Peg grid only: the fewest steps from start to goal (``env.optimal_length``).
    visits
        How often each (s, a) was updated, shape (S, A).
    method
        ``"fast"`` or ``"python"``: which implementation ran.
    """

    Q: np.ndarray
    returns: np.ndarray
    lengths: np.ndarray
    terminated: np.ndarray
    reaches_goal: bool
    greedy_lengths: np.ndarray | None = None
    optimal_length: int | None = None
    visits: np.ndarray | None = None
    method: str = "python"
    params: dict = field(default_factory=dict)

    @property
    def n_episodes(self) -> int:
        """How many episodes the run had."""
        return len(self.lengths)

    @property
    def total_steps(self) -> int:
        """Environment steps over all episodes."""
        return int(np.sum(self.lengths))

    @property
    def first_success(self) -> int | None:
        """The number of episodes after which the greedy policy first reached the goal
        (1 = after the first episode), or None if it never did.  Peg grid only."""
        if self.greedy_lengths is None:
            raise ValueError("first_success needs greedy_lengths, recorded on the peg grid only")
        hits = np.flatnonzero(self.greedy_lengths >= 0)
        return int(hits[0]) + 1 if hits.size else None

    @property
    def converged_at(self) -> int | None:
        """The number of episodes ``k`` after which the greedy policy reaches the goal in the
        optimal number of steps and keeps doing so after every later episode of the run, or
        None if it is not optimal after the last one.  Peg grid only.

        It is "convergence of the greedy path": values elsewhere may still change, but the
        path a learner would read off the table no longer does.
        """
        if self.greedy_lengths is None:
            raise ValueError("converged_at needs greedy_lengths, recorded on the peg grid only")
        ok = self.greedy_lengths == self.optimal_length
        if not ok[-1]:
            return None
        bad = np.flatnonzero(~ok)
        return int(bad[-1]) + 2 if bad.size else 1

    @property
    def episodes_used(self) -> int:
        """``converged_at`` if the run converged, else every episode of the budget."""
        c = self.converged_at
        return self.n_episodes if c is None else c


# -- the algorithm --------------------------------------------------------------------------
def _is_peg_grid(env) -> bool:
    """An unwrapped PegGridEnv (or subclass): greedy paths can be followed on its tables."""
    from pegtutor.grid import PegGridEnv

    return isinstance(env, PegGridEnv)


def _fast_path_applies(env) -> bool:
    """An unwrapped PegGridEnv whose class keeps the grid's own reset and step (a subclass
    that changes them would not be what the fast path simulates)."""
    from pegtutor.grid import PegGridEnv

    cls = type(env)
    return (
        isinstance(env, PegGridEnv)
        and cls.step is PegGridEnv.step
        and cls.reset is PegGridEnv.reset
        and cls.tabular_model is PegGridEnv.tabular_model
    )


def q_update(
    Q: np.ndarray,
    s: int,
    a: int,
    r: float,
    s_next: int,
    terminated: bool,
    truncated: bool,
    alpha: float,
    gamma: float,
) -> np.ndarray:
    """One Q-learning update (Eq 3-5, 3-6) of the table ``Q`` (S, A), in place; returns ``Q``.

    ``Q[s, a] += alpha * (target - Q[s, a])`` with ``target = r`` when ``s_next`` is terminal
    and ``target = r + gamma * max_a' Q[s_next, a']`` otherwise -- also when the episode was
    only *truncated* (a step limit: ``s_next`` still has a future).  No other entry changes.
    The reference for the build-it exercise of ``02_q_learning.ipynb``; pass a function of
    the same signature as ``q_learning(..., update=...)`` to learn with your own.
    """
    future = 0.0 if terminated else gamma * float(np.max(Q[s_next]))
    Q[s, a] += alpha * (r + future - Q[s, a])
    return Q


def q_learning(
    env: gym.Env,
    n_episodes: int,
    alpha: float | Callable[[int], float] | Sequence[float] | VisitSchedule = 0.5,
    gamma: float = 0.99,
    epsilon: float | Callable[[int], float] | Sequence[float] = 0.1,
    Q0: np.ndarray | float | None = None,
    seed: int | None = None,
    max_steps: int | None = None,
    shaping: np.ndarray | Callable[[int, int, bool], float] | None = None,
    method: str = "auto",
    goal_states: Iterable[int] | None = None,
    progress: bool = False,
    update: Callable | None = None,
) -> QLearningResult:
    """Learn a Q-table by Q-learning (Eq 3-5, 3-6) with epsilon-greedy exploration.

    The source's episodes are single steps; here an episode is a Gymnasium episode, from
    ``reset`` to termination or truncation, with one update per step.

    Parameters
    ----------
    env
        Any Gymnasium environment with ``Discrete`` observation and action spaces.
    n_episodes
        Number of episodes to run.
    alpha
        Step size in (0, 1]: a constant, one value per episode, a function of the episode
        index ``k`` (see :func:`linear_decay`), or a :class:`VisitSchedule`.
    gamma
        Discount factor in [0, 1].
    epsilon
        Exploration probability in [0, 1]: a constant, one value per episode, or a function
        of the episode index.
    Q0
        Initial table (S, A), or a constant; zeros by default.  Not modified.
    seed
        Seeds the agent and the environment (see the module docstring).
    max_steps
        The learner stops an episode after this many steps (a truncation: it bootstraps),
        on top of any limit the environment has.
    shaping
        None, a potential ``Phi`` of shape (S,), or a callable ``F(s, s_next, terminated)``;
        see the module docstring.
    method
        ``"auto"`` (the fast path on an unwrapped :class:`PegGridEnv` whose class keeps the
        grid's ``reset`` and ``step``, with no callable shaping; otherwise the reference
        loop), ``"fast"`` or ``"python"``.  Both give identical results.
    goal_states
        States that count as success for ``reaches_goal`` on environments other than the
        peg grid (default: any terminal state).
    progress
        Show a tqdm progress bar over episodes.
    update
        ``update(Q, s, a, r, s_next, terminated, truncated, alpha, gamma) -> Q`` in place of
        :func:`q_update` (reference loop only): notebook 02 learns with the learner's own
        update.  ``r`` is the reward the learner sees (shaped, when ``shaping`` is given).

    Returns
    -------
    QLearningResult
        ``.Q``, ``.returns``, ``.lengths``, ``.reaches_goal`` and, on the peg grid,
        ``.greedy_lengths``, ``.first_success`` and ``.converged_at``.

    Examples
    --------
    >>> from pegtutor.grid import PegGridEnv
    >>> env = PegGridEnv(size=10)
    >>> res = q_learning(env, 400, alpha=0.5, gamma=0.99, epsilon=0.1, seed=0)
    >>> res.reaches_goal, res.greedy_lengths[-1] == env.optimal_length
    (True, np.True_)

    Starting from a potential ``phi`` (S,) is the same as shaping with it (notebook 04):
    ``q_learning(env, n, Q0=np.repeat(phi[:, None], env.n_moves, 1), seed=s)`` and
    ``q_learning(env, n, shaping=phi, seed=s)`` take the same actions.

    Taught in ``02_q_learning.ipynb``.
    """
    if not isinstance(env.observation_space, gym.spaces.Discrete) or not isinstance(
        env.action_space, gym.spaces.Discrete
    ):
        raise ValueError(
            "q_learning needs Discrete observation and action spaces, got "
            f"{env.observation_space} and {env.action_space}"
        )
    if int(n_episodes) != n_episodes or n_episodes < 1:
        raise ValueError(f"n_episodes must be a positive integer, got {n_episodes}")
    n_episodes = int(n_episodes)
    if not 0.0 <= float(gamma) <= 1.0:
        raise ValueError(f"gamma must lie in [0, 1], got {gamma}")
    gamma = float(gamma)
    if max_steps is not None and (int(max_steps) != max_steps or max_steps < 1):
        raise ValueError(f"max_steps must be a positive integer or None, got {max_steps}")
    if method not in ("auto", "fast", "python"):
        raise ValueError(f"method must be 'auto', 'fast' or 'python', got {method!r}")
    S, A = int(env.observation_space.n), int(env.action_space.n)

    visit = alpha if isinstance(alpha, VisitSchedule) else None
    alphas = (
        np.ones(n_episodes)
        if visit
        else _per_episode(alpha, n_episodes, "alpha", 0.0, 1.0, low_open=True)
    )
    epsilons = _per_episode(epsilon, n_episodes, "epsilon", 0.0, 1.0, low_open=False)

    if Q0 is None:
        Q = np.zeros((S, A))
    elif np.ndim(Q0) == 0:
        Q = np.full((S, A), float(Q0))
    else:
        Q = np.array(Q0, dtype=float)
        if Q.shape != (S, A):
            raise ValueError(f"Q0 must have shape (S, A) = ({S}, {A}), got {Q.shape}")
    if not np.all(np.isfinite(Q)):
        raise ValueError("Q0 must be finite")

    potential = None
    if shaping is not None and not callable(shaping):
        potential = np.asarray(shaping, dtype=float)
        if potential.shape != (S,) or not np.all(np.isfinite(potential)):
            raise ValueError(
                f"shaping as a potential must be finite of shape (S,) = ({S},), got "
                f"{potential.shape}"
            )

    if update is not None and not callable(update):
        raise ValueError(f"update must be a function like q_update, got {update!r}")
    grid = _is_peg_grid(env)
    fast_ok = _fast_path_applies(env) and not callable(shaping) and update is None
    if method == "fast" and not fast_ok:
        raise ValueError(
            "method='fast' needs an unwrapped PegGridEnv, no update function and shaping "
            "that is None or a potential array"
        )
    use_fast = method == "fast" or (method == "auto" and fast_ok)
    if use_fast and method == "auto":
        try:
            compiled_kernel()
        except ImportError as err:  # pragma: no cover - numba is a dependency
            warnings.warn(f"{err}; using the reference loop", stacklevel=2)
            use_fast = False

    rng = np.random.default_rng(check.seed("seed", seed))
    env_seed = int(rng.integers(2**31))
    params = {
        "n_episodes": n_episodes,
        "alpha": repr(alpha) if visit or callable(alpha) else alpha,
        "gamma": gamma,
        "epsilon": repr(epsilon) if callable(epsilon) else epsilon,
        "seed": seed,
        "max_steps": max_steps,
    }
    extra = {} if use_fast else {"update_fn": update}
    out = (compiled_loop if use_fast else reference_loop)(
        env,
        Q,
        n_episodes,
        alphas,
        visit,
        epsilons,
        gamma,
        rng,
        env_seed,
        max_steps,
        potential,
        shaping if callable(shaping) else None,
        grid,
        progress,
        **extra,
    )
    returns, lengths, terminated, greedy_lengths, visits = out
    if grid:
        reaches = bool(greedy_lengths[-1] >= 0)
    else:
        reaches = greedy_episode_succeeds(env, Q, env_seed, max_steps, goal_states)
    return QLearningResult(
        Q=Q,
        returns=returns,
        lengths=lengths,
        terminated=terminated,
        reaches_goal=reaches,
        greedy_lengths=greedy_lengths,
        optimal_length=env.optimal_length if grid else None,
        visits=visits,
        method="fast" if use_fast else "python",
        params=params,
    )


# -- plots ------------------------------------------------------------------------------------
def plot_learning_curve(
    result: QLearningResult, ax: Axes | None = None, label: str | None = None, window: int = 10
) -> Axes:
    """Episode length against episode (and its running mean over ``window``); return ax."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 3.5))
    k = np.arange(1, result.n_episodes + 1)
    line = ax.plot(k, result.lengths, alpha=0.3, lw=0.8)[0]
    if result.n_episodes >= window:
        smooth = np.convolve(result.lengths, np.ones(window) / window, mode="valid")
        ax.plot(k[window - 1 :], smooth, color=line.get_color(), lw=2, label=label)
    if result.optimal_length is not None:
        ax.axhline(result.optimal_length, color="k", ls="--", lw=1, label="shortest path")
    ax.set_yscale("log")
    ax.set_xlabel("episode")
    ax.set_ylabel("steps in the episode")
    if label or result.optimal_length is not None:
        ax.legend(fontsize=8)
    return ax


# -- the grid-size sweep ----------------------------------------------------------------------
@dataclass
class SweepResult:
    """Runs of Q-learning on peg grids of several sizes and seeds (see :func:`sweep`).

    ``rows`` holds one dict per (size, seed) run; :meth:`summary` one dict per size.
    """

    rows: list[dict]
    params: dict
    label: str = "zero-initialised"

    def sizes(self) -> list[int]:
        """The grid sizes N of the sweep, ascending."""
        return sorted({r["size"] for r in self.rows})

    def summary(self) -> list[dict]:
        """Per grid size: the number of runs, the share whose final greedy policy reaches the
        goal, the share converged (:attr:`QLearningResult.converged_at`), median episodes to
        first success and to convergence (over the runs that got there), mean episodes used
        (``converged_at``, or the budget if not converged) and mean environment steps."""
        out = []
        for n in self.sizes():
            rs = [r for r in self.rows if r["size"] == n]
            first = [r["first_success"] for r in rs if r["first_success"] is not None]
            conv = [r["converged_at"] for r in rs if r["converged_at"] is not None]
            out.append(
                {
                    "size": n,
                    "runs": len(rs),
                    "success_rate": float(np.mean([r["reaches_goal"] for r in rs])),
                    "converged_rate": len(conv) / len(rs),
                    "median_first_success": float(np.median(first)) if first else None,
                    "median_converged_at": float(np.median(conv)) if conv else None,
                    "mean_episodes_used": float(np.mean([r["episodes_used"] for r in rs])),
                    "mean_steps": float(np.mean([r["total_steps"] for r in rs])),
                    "optimal_length": rs[0]["optimal_length"],
                }
            )
        return out

    def to_markdown(self) -> str:
        """The summary as a Markdown table."""

        def fmt(v):
            return "–" if v is None else f"{v:.0f}"

        lines = [
            "| grid | free cells | shortest path | runs | greedy reaches goal | converged "
            "| median episodes to first success | median episodes to convergence "
            "| mean episodes used | mean steps |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        free = {r["size"]: r["free_cells"] for r in self.rows}
        for row in self.summary():
            lines.append(
                f"| {row['size']}×{row['size']} | {free[row['size']]} | {row['optimal_length']} "
                f"| {row['runs']} | {row['success_rate']:.0%} | {row['converged_rate']:.0%} "
                f"| {fmt(row['median_first_success'])} | {fmt(row['median_converged_at'])} "
                f"| {row['mean_episodes_used']:.0f} | {row['mean_steps']:,.0f} |"
            )
        return "\n".join(lines)

    def to_csv(self, path: str | Path) -> None:
        """Write one line per run to a CSV file."""
        write_rows_csv(path, self.rows)


def sweep(
    sizes: Sequence[int] = (10, 15, 20, 30, 40),
    seeds: Iterable[int] = range(10),
    n_episodes: int = 400,
    alpha: float | Callable[[int], float] | Sequence[float] | VisitSchedule = 0.5,
    gamma: float = 0.99,
    epsilon: float | Callable[[int], float] | Sequence[float] = 0.1,
    max_steps: int | None = None,
    scene: Scene | None = None,
    moves: int = 4,
    slip: float = 0.0,
    init: Callable | None = None,
    shaping: Callable | None = None,
    label: str = "zero-initialised",
    progress: bool = False,
    n_jobs: int | None = None,
) -> SweepResult:
    """Q-learning on :class:`PegGridEnv` grids of every size in ``sizes``, once per seed.

    ``max_steps`` is the environment's step limit per episode (None: ``4 * N * N``).
    ``init(env) -> Q0`` and ``shaping(env) -> Phi`` (both optional) let notebook 04 start
    from a guided table or shape the reward; by default Q starts at zero.  Returns a
    :class:`SweepResult`, whose :meth:`SweepResult.to_markdown` is the table of notebook 02.
    The runs (one per size and seed) go through :func:`pegtutor.parallel.map_seeds` with
    ``n_jobs`` workers (None: the current setting, 1 unless ``reproduce --jobs`` set it); the
    rows are the same, in the same order, for every ``n_jobs``.

    Taught in ``02_q_learning.ipynb``.
    """
    from pegtutor.grid import PegGridEnv
    from pegtutor.parallel import map_seeds

    seeds = list(seeds)
    env_kwargs = {"scene": scene, "moves": moves, "slip": slip, "max_steps": max_steps}
    tables = {}
    for n in sizes:  # the initial tables once per size, here, whatever runs the seeds
        env = PegGridEnv(size=n, **env_kwargs)
        tables[n] = (None if init is None else init(env), None if shaping is None else shaping(env))
    rows = map_seeds(
        _sweep_run,
        [(n, seed) for n in sizes for seed in seeds],
        n_jobs=n_jobs,
        desc=f"Q-learning sweep ({label})",
        progress=progress,
        env_kwargs=env_kwargs,
        tables=tables,
        n_episodes=n_episodes,
        alpha=alpha,
        gamma=gamma,
        epsilon=epsilon,
    )
    params = {
        "sizes": list(sizes),
        "seeds": seeds,
        "n_episodes": n_episodes,
        "alpha": alpha if np.ndim(alpha) == 0 and not callable(alpha) else repr(alpha),
        "gamma": gamma,
        "epsilon": epsilon if np.ndim(epsilon) == 0 and not callable(epsilon) else repr(epsilon),
        "max_steps": max_steps,
        "moves": moves,
        "slip": slip,
    }
    return SweepResult(rows, params, label)


def _sweep_run(
    task: tuple[int, int],
    env_kwargs: dict,
    tables: dict,
    n_episodes: int,
    alpha,
    gamma: float,
    epsilon,
) -> dict:
    """One run of :func:`sweep`: grid size and seed ``task = (n, seed)``, its row."""
    from pegtutor.grid import PegGridEnv

    n, seed = task
    env = PegGridEnv(size=n, **env_kwargs)
    Q0, phi = tables[n]
    res = q_learning(
        env, n_episodes, alpha=alpha, gamma=gamma, epsilon=epsilon, Q0=Q0, seed=seed, shaping=phi
    )
    return {
        "size": n,
        "seed": seed,
        "free_cells": int(env.free.sum()),
        "optimal_length": env.optimal_length,
        "max_steps": env.max_steps,
        "reaches_goal": res.reaches_goal,
        "first_success": res.first_success,
        "converged_at": res.converged_at,
        "episodes_used": res.episodes_used,
        "total_steps": res.total_steps,
        "final_greedy_length": int(res.greedy_lengths[-1]),
        "truncated_episodes": int(np.sum(~res.terminated)),
    }


def plot_sweep(
    results: SweepResult | Sequence[SweepResult], axes: np.ndarray | None = None
) -> np.ndarray:
    """Success rate and episodes used against grid size, one colour per sweep; returns axes.

    Left: the share of seeds whose final greedy policy reaches the goal (solid) and the share
    converged (dashed).  Right: episodes used per run (dots), their mean (line) and the
    budget (dotted).
    """
    import matplotlib.pyplot as plt

    if isinstance(results, SweepResult):
        results = [results]
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(11, 4))
    for i, res in enumerate(results):
        color = f"C{i}"
        summary = res.summary()
        sizes = [r["size"] for r in summary]
        axes[0].plot(
            sizes,
            [r["success_rate"] for r in summary],
            "o-",
            color=color,
            label=f"{res.label}: reaches goal",
        )
        axes[0].plot(
            sizes,
            [r["converged_rate"] for r in summary],
            "s--",
            color=color,
            alpha=0.7,
            label=f"{res.label}: converged",
        )
        per_size = [[r["episodes_used"] for r in res.rows if r["size"] == n] for n in sizes]
        axes[1].plot(sizes, [np.mean(v) for v in per_size], "o-", color=color, label=res.label)
        for n, v in zip(sizes, per_size, strict=True):
            axes[1].scatter([n] * len(v), v, s=10, alpha=0.35, color=color)
        axes[1].axhline(res.params["n_episodes"], color=color, ls=":", lw=1)
    axes[0].set_ylim(-0.05, 1.05)
    axes[0].set_xlabel("grid size N (N × N cells)")
    axes[0].set_ylabel("share of seeds")
    axes[0].set_title("greedy policy after the budget")
    axes[0].legend(fontsize=8)
    axes[1].set_xlabel("grid size N (N × N cells)")
    axes[1].set_ylabel("episodes to convergence (budget if never)")
    axes[1].set_title("episodes used (dotted: the budget)")
    axes[1].legend(fontsize=8)
    return axes
