"""Speed of building guided tables, and of the guided-vs-zero experiment.

    python tests/benchmarks/bench_guidance.py [--repeat 5]

Measured in the same run, per grid size (the poor demo's path, tracked once):

- ``potential``: :func:`pegtutor.guidance.potential` (the bucketed breadth-first search of
  :func:`~pegtutor.guidance.steps_to`, in Python);
- ``scipy``: the same steps-to-go from scipy's compiled ``shortest_path`` on the move graph
  with the path cells as sinks (what ``tests/test_guidance.py`` checks against), as the
  baseline;
- ``model``: :func:`~pegtutor.guidance.q0_from_model` given Phi;
- ``value iteration``: V* of the grid's exact MDP (what a learner with the model could do
  instead), up to 40 x 40 (the (S, A, S) array is 415 MB at 60 x 60).

Then the wall time of the notebook's :func:`~pegtutor.guidance.compare` (grids 10-40, 10 seeds,
400 episodes).  The course's targets: a potential in well under a second on 60 x 60, the
notebook's experiment in a few seconds.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path

from pegtutor.grid import PegGridEnv
from pegtutor.guidance import compare, demo_paths, potential, q0_from_model
from pegtutor.mdp import value_iteration


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def scipy_steps(env: PegGridEnv, path: np.ndarray) -> np.ndarray:
    states = path[:, 1] * env.size + path[:, 0]
    m = {int(s): len(states) - 1 - i for i, s in enumerate(states)}
    entries = np.array(sorted(m))
    sinks = set(m)
    src = np.repeat(np.arange(env.n_states), env.n_moves)
    dst = env.next_state.ravel()
    keep = (src != dst) & env.free[src] & ~np.isin(src, list(sinks))
    graph = csr_matrix(
        (np.ones(keep.sum()), (src[keep], dst[keep])), shape=(env.n_states, env.n_states)
    )
    d = shortest_path(graph.T, unweighted=True, indices=entries)
    return (d + np.array([m[e] for e in entries])[:, None]).min(axis=0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    print(f"{'grid':>7} {'potential':>10} {'scipy':>9} {'ratio':>6} {'model':>8} {'value it.':>10}")
    for n in (10, 20, 30, 40, 60):
        env = PegGridEnv(size=n)
        (path,) = demo_paths(env, "poor")
        t_phi = best(lambda env=env, path=path: potential(env, path), args.repeat)
        t_sp = best(lambda env=env, path=path: scipy_steps(env, path), args.repeat)
        phi = potential(env, path)
        t_model = best(lambda env=env, phi=phi: q0_from_model(env, phi), args.repeat)
        vi = "–"
        if n <= 40:
            mdp = env.to_mdp(0.99)
            vi = f"{1000 * best(lambda mdp=mdp: value_iteration(mdp), 1):8.1f}ms"
        print(
            f"{n:>3}x{n:<3} {1000 * t_phi:8.2f}ms {1000 * t_sp:7.2f}ms {t_phi / t_sp:6.1f} "
            f"{1000 * t_model:6.2f}ms {vi:>10}"
        )
    compare(sizes=(10,), seeds=range(1), n_episodes=10)  # compile, track once
    t0 = time.perf_counter()
    compare(sizes=(10, 20, 30, 40), seeds=range(10), n_episodes=400)
    print(
        f"notebook experiment (grids 10-40, 10 seeds, 400 episodes): {time.perf_counter() - t0:.1f} s"
    )


if __name__ == "__main__":
    main()
