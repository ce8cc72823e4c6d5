"""The episode loop of Q-learning, twice: the reference loop and its compiled twin.

:func:`pegtutor.qlearning.q_learning` checks its arguments and then hands the episodes to one
of two loops that take the same random draws (the module docstring of
:mod:`pegtutor.qlearning` spells them out) and give identical Q, returns and lengths:

- :func:`reference_loop`: a plain Python loop through ``env.reset`` and ``env.step``, for any
  Gymnasium environment with ``Discrete`` spaces;
- :func:`compiled_loop`: the same loop compiled with numba (:func:`compiled_kernel`) over the
  arrays of :meth:`PegGridEnv.tabular_model <pegtutor.grid.PegGridEnv.tabular_model>`.

Why a compiled fast path (and numba as a dependency).  The reference loop costs about
10 microseconds a step in Python (``env.step`` alone 3-5: a few 100,000 steps/s at best),
while the grid-size sweeps of notebooks 02 and 04 need tens of millions of steps and the
course's target is 1,000,000 steps/s.  No NumPy vectorisation helps: every update depends
on the previous one.  The fast path runs the *same* loop, with the *same* draws from the
same :class:`numpy.random.Generator` objects (numba calls their bit generators directly),
over the arrays of :meth:`PegGridEnv.tabular_model`, compiled with numba: 20-40 million
steps/s on a 40 x 40 grid, some 100 times the bare ``env.step`` loop.
``tests/test_qlearning.py`` checks that both give identical Q, returns and lengths;
``tests/benchmarks/bench_qlearning.py`` measures both.

:func:`greedy_episode_succeeds` follows the learned greedy policy once, on environments other
than the peg grid (where the greedy path is followed on the grid's tables instead).

These are the internal, unchecked API of :func:`~pegtutor.qlearning.q_learning`, which
validates every argument first.

Taught in ``02_q_learning.ipynb``.
"""

from __future__ import annotations

import copy
import math

import numpy as np

from pegtutor.mdp import TIE_TOL

__all__ = [
    "compiled_kernel",
    "compiled_loop",
    "greedy_episode_succeeds",
    "reference_loop",
]


# -- the reference loop -----------------------------------------------------------------------


def _choose(Q_s: np.ndarray, eps: float, rng: np.random.Generator) -> int:
    """Epsilon-greedy with tolerant random tie-breaking (the draws of the module docstring)."""
    A = Q_s.shape[0]
    if rng.random() < eps:
        return min(int(rng.random() * A), A - 1)
    ties = np.flatnonzero(Q_s >= Q_s.max() - TIE_TOL)
    if ties.size == 1:
        return int(ties[0])
    return int(ties[min(int(rng.random() * ties.size), ties.size - 1)])


def _greedy_length(Q: np.ndarray, next_state: np.ndarray, start: int, goal: int) -> int:
    """Steps of the greedy path (lowest-index ties, no slip) from start to goal, -1 if none."""
    seen = {start}
    s, steps = start, 0
    while s != goal:
        row = Q[s]
        a = int(np.argmax(row >= row.max() - TIE_TOL))
        s = int(next_state[s, a])
        steps += 1
        if s in seen:
            return -1
        seen.add(s)
    return steps


def _bar(progress: bool, n: int):
    if not progress:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=n, desc="Q-learning", unit="episode")


def reference_loop(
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
    shaping_fn,
    grid,
    progress,
    update_fn=None,
):
    """The reference implementation: a plain loop through ``env.reset`` and ``env.step``."""
    obs_start = int(getattr(env.observation_space, "start", 0))
    act_start = int(getattr(env.action_space, "start", 0))
    S, A = Q.shape
    returns = np.zeros(n_episodes)
    lengths = np.zeros(n_episodes, dtype=np.int64)
    terminated_out = np.zeros(n_episodes, dtype=bool)
    visits = np.zeros((S, A), dtype=np.int64)
    greedy_lengths = np.zeros(n_episodes, dtype=np.int64) if grid else None
    bar = _bar(progress, n_episodes)
    for k in range(n_episodes):
        obs, _ = env.reset(seed=env_seed if k == 0 else None)
        s = int(obs) - obs_start
        eps, alpha = epsilons[k], alphas[k]
        total, t = 0.0, 0
        while True:
            a = _choose(Q[s], eps, rng)
            obs, r, terminated, truncated, _ = env.step(a + act_start)
            s2 = int(obs) - obs_start
            r = float(r)
            t += 1
            total += r
            r_learn = r
            if potential is not None:
                r_learn = r + ((0.0 if terminated else gamma * potential[s2]) - potential[s])
            elif shaping_fn is not None:
                r_learn = r + float(shaping_fn(s, s2, bool(terminated)))
            target = r_learn if terminated else r_learn + gamma * Q[s2].max()
            visits[s, a] += 1
            if visit is not None:
                n = int(visits[s, a])
                alpha = visit.scale / (n if visit.power == 1.0 else math.pow(n, visit.power))
            stop = terminated or truncated or (max_steps is not None and t >= max_steps)
            if update_fn is None:
                Q[s, a] += alpha * (target - Q[s, a])
            else:
                cut = bool(truncated) or (max_steps is not None and t >= max_steps)
                new = update_fn(Q, s, a, r_learn, s2, bool(terminated), cut, alpha, gamma)
                if new is not None and new is not Q:
                    new = np.asarray(new, dtype=float)
                    if new.shape != Q.shape:
                        raise ValueError(f"update returned shape {new.shape}, not {Q.shape}")
                    Q[...] = new
            s = s2
            if stop:
                break
        returns[k], lengths[k], terminated_out[k] = total, t, bool(terminated)
        if grid:
            greedy_lengths[k] = _greedy_length(Q, env.next_state, env.start_state, env.goal_state)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return returns, lengths, terminated_out, greedy_lengths, visits


def compiled_loop(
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
    shaping_fn,
    grid,
    progress,
):
    """The same loop compiled with numba over the grid's arrays (see the module docstring)."""
    run_episodes = compiled_kernel()
    model = env.tabular_model()
    env.reset(seed=env_seed)  # the env's np_random as the reference path's first reset
    S, A = Q.shape
    returns = np.zeros(n_episodes)
    lengths = np.zeros(n_episodes, dtype=np.int64)
    terminated_out = np.zeros(n_episodes, dtype=bool)
    visits = np.zeros((S, A), dtype=np.int64)
    greedy_lengths = np.zeros(n_episodes, dtype=np.int64)
    phi = np.zeros(S) if potential is None else potential
    cap = 0 if max_steps is None else int(max_steps)
    power = 0.0 if visit is None else float(visit.power)
    scale = 1.0 if visit is None else float(visit.scale)
    bar = _bar(progress, n_episodes)
    chunk = n_episodes if bar is None else max(1, n_episodes // 100)
    seen = np.zeros(S, dtype=np.int64)
    for k0 in range(0, n_episodes, chunk):
        k1 = min(n_episodes, k0 + chunk)
        run_episodes(
            Q,
            model.next_state,
            model.start,
            model.goal,
            model.slip,
            model.max_steps,
            cap,
            model.step_reward,
            alphas,
            epsilons,
            visit is not None,
            power,
            scale,
            gamma,
            phi,
            potential is not None,
            rng,
            env.np_random,
            k0,
            k1,
            returns,
            lengths,
            terminated_out,
            greedy_lengths,
            visits,
            seen,
        )
        if bar is not None:
            bar.update(k1 - k0)
    if bar is not None:
        bar.close()
    return returns, lengths, terminated_out, greedy_lengths, visits


# -- the fast path: the same loop, compiled ---------------------------------------------------
def _episodes_kernel(
    Q,
    next_state,
    start,
    goal,
    slip,
    env_max_steps,
    cap,
    step_reward,
    alphas,
    epsilons,
    use_visits,
    power,
    scale,
    gamma,
    phi,
    use_phi,
    rng,
    env_rng,
    k0,
    k1,
    returns,
    lengths,
    terminated_out,
    greedy_lengths,
    visits,
    seen,
):  # pragma: no cover - compiled by numba; tested against reference_loop
    """Episodes ``k0..k1-1`` of Q-learning on a grid model, in place.  Line for line the
    reference loop (``reference_loop`` with ``_choose`` and ``PegGridEnv.step``), with the
    same draws from ``rng`` (the agent) and ``env_rng`` (the environment's slip)."""
    A = Q.shape[1]
    ties = np.empty(A, np.int64)
    tie_tol = 1e-9  # TIE_TOL
    for k in range(k0, k1):
        eps = epsilons[k]
        alpha = alphas[k]
        s = start
        t = 0
        total = 0.0
        term = False
        while True:
            # epsilon-greedy with tolerant random tie-breaking (_choose)
            if rng.random() < eps:
                a = min(int(rng.random() * A), A - 1)
            else:
                m = Q[s, 0]
                for b in range(1, A):
                    if Q[s, b] > m:
                        m = Q[s, b]
                n_ties = 0
                for b in range(A):
                    if Q[s, b] >= m - tie_tol:
                        ties[n_ties] = b
                        n_ties += 1
                if n_ties == 1:
                    a = ties[0]
                else:
                    a = ties[min(int(rng.random() * n_ties), n_ties - 1)]
            # the environment's step (PegGridEnv.step)
            move = a
            if slip > 0.0:
                if env_rng.random() < slip:
                    move = min(int(env_rng.random() * A), A - 1)
            s2 = next_state[s, move]
            t += 1
            r = step_reward
            total += r
            term = s2 == goal
            trunc = (not term) and t >= env_max_steps
            # the target with Eq 3-6 (no future after a terminal state), the update Eq 3-5
            r_learn = r
            if use_phi:
                if term:
                    r_learn = r + (0.0 - phi[s])
                else:
                    r_learn = r + (gamma * phi[s2] - phi[s])
            if term:
                target = r_learn
            else:
                m2 = Q[s2, 0]
                for b in range(1, A):
                    if Q[s2, b] > m2:
                        m2 = Q[s2, b]
                target = r_learn + gamma * m2
            visits[s, a] += 1
            if use_visits:
                n = visits[s, a]
                if power == 1.0:
                    alpha = scale / n
                else:
                    alpha = scale / math.pow(n, power)
            Q[s, a] += alpha * (target - Q[s, a])
            s = s2
            if term or trunc or (cap > 0 and t >= cap):
                break
        returns[k] = total
        lengths[k] = t
        terminated_out[k] = term
        # the greedy path without slip, lowest-index ties (_greedy_length)
        stamp = k + 1
        g = start
        seen[g] = stamp
        steps = 0
        while g != goal:
            m = Q[g, 0]
            for b in range(1, A):
                if Q[g, b] > m:
                    m = Q[g, b]
            best = 0
            for b in range(A):
                if Q[g, b] >= m - tie_tol:
                    best = b
                    break
            g = next_state[g, best]
            steps += 1
            if seen[g] == stamp:
                steps = -1
                break
            seen[g] = stamp
        greedy_lengths[k] = steps


_KERNEL = None


def compiled_kernel():
    """``_episodes_kernel`` compiled by numba, once per process (about a second).

    Not cached on disk: numba's cache pickles, and a cache written while the module was
    imported under another name (``python -m doctest``) breaks later imports.
    """
    global _KERNEL
    if _KERNEL is None:
        try:
            import numba
        except ImportError as err:  # pragma: no cover - numba is a dependency
            raise ImportError(
                "the fast Q-learning path needs numba (pip install numba); "
                "method='python' runs without it"
            ) from err
        _KERNEL = numba.njit(nogil=True)(_episodes_kernel)
    return _KERNEL


def greedy_episode_succeeds(env, Q, seed, max_steps, goal_states) -> bool:
    """One greedy episode (lowest-index ties) on a copy of ``env``: did it reach a goal?"""
    try:
        e = copy.deepcopy(env)
    except Exception:  # pragma: no cover - environments that cannot be copied
        e = env
    obs_start = int(getattr(e.observation_space, "start", 0))
    act_start = int(getattr(e.action_space, "start", 0))
    goals = None if goal_states is None else {int(g) for g in goal_states}
    obs, _ = e.reset(seed=seed)
    limit = max_steps or 100_000
    for _ in range(limit):
        row = Q[int(obs) - obs_start]
        a = int(np.argmax(row >= row.max() - TIE_TOL))
        obs, _, terminated, truncated, _ = e.step(a + act_start)
        if terminated:
            return goals is None or int(obs) - obs_start in goals
        if truncated:
            return False
    return False
