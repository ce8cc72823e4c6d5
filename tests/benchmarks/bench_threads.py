"""Moment matching's output pairs on one thread and on the pool: where the threads start to pay.

    python tests/benchmarks/bench_threads.py [--rounds 25] [--sizes 50 100 150 200 250 300 400]

One call of moment matching with derivatives (:func:`pegtutor.moment_matching.moment_match_unchecked`,
as PILCO's long-term prediction calls it) on a GP of n training points, D = 6 inputs
(the cart-pole's (x, x_dot, theta_dot, sin, cos, u)) and E = 4 outputs (10 output pairs),
for each n: the pairs in this thread, then shared among :func:`pegtutor.parallel.thread_map`'s
threads (every core).  The two alternate, ``--rounds`` times, five calls each; the figure is
the best round of each (this machine's neighbours make single timings noisy) and their ratio.
The two give the same numbers bit for bit (checked here, as in ``tests/test_moment_matching.py``).

:data:`pegtutor.moment_matching.THREADS_FROM_N` is set from this table: below it the
hand-over of the pairs (and of the GIL between numpy's calls) costs more than it saves.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import pegtutor.moment_matching as mm
from pegtutor.gp import GaussianProcess, single_threaded_blas
from pegtutor.parallel import cpu_count


def make_gp(n: int, D: int = 6, E: int = 4, seed: int = 0) -> GaussianProcess:
    rng = np.random.default_rng(seed)
    X = rng.uniform(-2, 2, (n, D))
    gp = GaussianProcess().set_data(X, np.sin(X @ rng.normal(size=(D, E))))
    gp.lengthscales = rng.uniform(0.6, 2.0, (E, D))
    gp.signal_var = np.ones(E)
    gp.noise_var = np.full(E, 0.01)
    return gp


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=25)
    ap.add_argument("--sizes", type=int, nargs="+", default=[50, 100, 150, 200, 250, 300, 400])
    a = ap.parse_args()
    threshold = mm.THREADS_FROM_N
    print(f"{cpu_count()} cores; THREADS_FROM_N = {threshold}; best of {a.rounds} rounds")
    print("| n | one thread ms | threads ms | speed-up |")
    print("|---|---|---|---|")
    try:
        for n in a.sizes:
            gp = make_gp(n)
            gp._require_data()
            m, S = np.zeros(6), 0.1 * np.eye(6)
            best = {"one": np.inf, "threads": np.inf}
            out = {}
            with single_threaded_blas():
                for _ in range(a.rounds):
                    for how, from_n in (("one", 10**9), ("threads", 0)):
                        mm.THREADS_FROM_N = from_n
                        t0 = time.perf_counter()
                        for _ in range(5):
                            out[how] = mm.moment_match_unchecked(gp, gp.X_, m, S, False, True)
                        best[how] = min(best[how], (time.perf_counter() - t0) / 5)
            for field in ("mean", "cov", "dcov_dm", "dcov_dS"):
                if not np.array_equal(getattr(out["one"], field), getattr(out["threads"], field)):
                    raise SystemExit(f"n = {n}: {field} differs between one thread and several")
            print(
                f"| {n} | {1e3 * best['one']:.2f} | {1e3 * best['threads']:.2f} | "
                f"{best['one'] / best['threads']:.2f}x |",
                flush=True,
            )
    finally:
        mm.THREADS_FROM_N = threshold


if __name__ == "__main__":
    main()
