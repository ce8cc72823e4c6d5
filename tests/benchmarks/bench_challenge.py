"""Time of exercise 11.challenge's check beside notebook 11's own Pendulum-v1 run, same process.

    PYTHONPATH=$PWD python tests/benchmarks/bench_challenge.py     # about 4 learned trials

Prints:

1. the baseline: notebook 11's section on Pendulum-v1 (``PILCO(...).run(1)`` on seed 3, one
   random and one learned trial, the benchmark's settings), the heaviest cell of the notebook;
2. the check of the challenge answered by its solution (pegtutor's settings) on each of its
   hidden seeds (``CHALLENGE_SEEDS``), and its ratio to the baseline: the time the solution
   edition's challenge cell adds to the notebook.

The machine may be shared, so absolute numbers are noisy; the ratios are the figures.
"""

from __future__ import annotations

import time

import numpy as np

from pegtutor.benchmarks import pendulum_swingup
from pegtutor.exercises import _verdict, nb11
from pegtutor.pilco import PILCO


def main() -> None:
    b = pendulum_swingup(n_restarts=nb11.NOTEBOOK_RESTARTS)  # as notebook 11 runs it
    t0 = time.perf_counter()
    agent = PILCO(
        b.make_env(3), b.make_policy(3), b.cost, b.horizon, seed=3, progress=False, **b.pilco_kwargs
    )
    agent.run(1)
    base = time.perf_counter() - t0
    print(f"notebook 11's Pendulum-v1 run (seed 3, 1 random + 1 learned trial): {base:.1f} s")
    seeds = nb11.CHALLENGE_SEEDS
    for seed in seeds:
        nb11.CHALLENGE_SEEDS = (seed,)
        t0 = time.perf_counter()
        ok, message = _verdict("11.challenge", nb11.CHALLENGE_REFERENCE, np.random.default_rng(0))
        dt = time.perf_counter() - t0
        print(f"11.challenge, reference settings, seed {seed}: {dt:.1f} s = {dt / base:.2f} x")
        print(f"    passed: {ok}; {message[:100]}")
    nb11.CHALLENGE_SEEDS = seeds


if __name__ == "__main__":
    main()
