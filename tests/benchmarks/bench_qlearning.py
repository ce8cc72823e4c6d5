"""Speed of tabular Q-learning on ``PegGridEnv(size=40)``, in environment steps per second.

    python tests/benchmarks/bench_qlearning.py [--episodes 20000] [--repeat 3]

Measured in the same run:

- ``fast``: :func:`pegtutor.qlearning.q_learning` on the grid (the compiled path, what the
  notebooks and the sweep use), after one call to compile it;
- ``reference``: the same function with ``method="python"``, the loop through ``env.step``;
- ``baseline``: a plain loop ``env.step(a)`` with random actions and no learning at all, the
  cheapest thing any Python-level learner has to do per step.

It prints the steps per second of each (best of ``--repeat``) and the ratios against the
baseline.  The course's target is at least 1,000,000 steps/s for ``fast``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pegtutor.grid import PegGridEnv
from pegtutor.qlearning import q_learning

SETTINGS = {"alpha": 0.5, "gamma": 0.99, "epsilon": 0.1}


def best_rate(fn, repeat: int) -> tuple[float, int]:
    """Best steps/s over ``repeat`` calls of ``fn() -> steps``."""
    best, steps = 0.0, 0
    for _ in range(repeat):
        t0 = time.perf_counter()
        steps = fn()
        best = max(best, steps / (time.perf_counter() - t0))
    return best, steps


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=40)
    parser.add_argument("--episodes", type=int, default=20000, help="episodes of the fast path")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    env = PegGridEnv(size=args.size)
    print(
        f"PegGridEnv(size={args.size}): {int(env.free.sum())} free cells, step limit "
        f"{env.max_steps}, shortest path {env.optimal_length}; {SETTINGS}"
    )

    t0 = time.perf_counter()
    q_learning(env, 1, seed=0, **SETTINGS)
    print(f"first call (numba compiles the loop): {time.perf_counter() - t0:.2f} s")

    def fast() -> int:
        return q_learning(env, args.episodes, seed=0, **SETTINGS).total_steps

    def reference() -> int:
        return q_learning(env, 20, seed=0, method="python", **SETTINGS).total_steps

    actions = np.random.default_rng(0).integers(4, size=200_000)

    def baseline() -> int:
        env.reset(seed=0)
        for a in actions:
            _, _, terminated, truncated, _ = env.step(int(a))
            if terminated or truncated:
                env.reset()
        return len(actions)

    rates = {}
    for name, fn in (("fast", fast), ("reference", reference), ("baseline", baseline)):
        rates[name], steps = best_rate(fn, args.repeat)
        print(f"{name:10s} {rates[name]:14,.0f} steps/s  ({steps:,} steps a run)")
    print(f"fast / baseline  = {rates['fast'] / rates['baseline']:.0f}x")
    print(f"fast / reference = {rates['fast'] / rates['reference']:.0f}x")
    verdict = "meets" if rates["fast"] >= 1e6 else "MISSES"
    print(f"target 1,000,000 steps/s: {verdict} it")


if __name__ == "__main__":
    main()
