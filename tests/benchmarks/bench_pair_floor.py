"""How far the compiled pair sums are from their exponentials, and moment matching from its pairs.

    python tests/benchmarks/bench_pair_floor.py [--repeats 200]

Moment matching's covariance needs, for every pair of outputs (a, b), sums over the n x n
matrix A = W * exp(log Q): every entry of it takes one exponential, and no exact algorithm
skips one.  So the exponentials of one call (n^2 for each of the six pairs a < b, n(n + 1)/2
for each of the four a = b, with E = 4) are a floor under the pair sums, and the pair sums one
under the call.  At the course's three sizes (the arm's FITC model's 150 pseudo-inputs, the
cart-pole's 300, and a full GP on 400 points; D = 6 inputs, E = 4 outputs; the hand-set GPs
of ``tests/test_mm_kernels.py`` of those sizes), on one thread, in one process, the best of
``--repeats``, alternating:

- ``exp``: the compiled exponential (:func:`pegtutor.mm_kernels.exp`'s loop) over as many
  arguments as the call's pairs take, from a buffer of their size;
- ``pairs``: the pair sums with derivatives (:func:`pegtutor.mm_kernels.pair_sums`);
- ``call``: one compiled moment matching with derivatives (:func:`pegtutor.mm_kernels.moment_match`).

It prints each per entry of A (ns) and the shares: the exponentials' part of the pair sums
and the pair sums' part of the call.  The rest of a pair's work per entry is the log Q
products (D + 1 multiply-adds), the weights, and the sums that the derivatives need (D
multiply-adds into Za^T A, the row and column sums).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[0]))  # tests/: the hand-set GPs of test_mm_kernels

SIZES = (("the arm's (FITC)", 150), ("the cart-pole's (FITC)", 300), ("a full GP's", 400))


def measure(n: int, repeats: int) -> tuple[int, dict]:
    """The number of entries of A in one call at ``n`` points, and the best seconds of each
    of the three (``exp``, ``pairs``, ``call``), on one thread."""
    from test_mm_kernels import course_gp, input_gaussian

    from pegtutor import mm_kernels as K
    from pegtutor.parallel import thread_limit

    D, E = 6, 4
    gp = course_gp(n, D, E, seed=0)
    m, S = input_gaussian(D, 0)
    X = np.ascontiguousarray(gp.X_)
    beta, Kinv = np.ascontiguousarray(gp.beta_), np.ascontiguousarray(gp.Kinv_)
    ell2 = np.ascontiguousarray(gp.lengthscales**2, dtype=float).reshape(E, -1)
    sf = np.ascontiguousarray(gp.signal_var, dtype=float).reshape(E)
    ia, ib = (np.ascontiguousarray(v, dtype=np.int64) for v in np.triu_indices(E))
    f = K.front(X, m, S, beta, ell2, sf, ia, ib)
    entries = sum(n * n if p != q else n * (n + 1) // 2 for p, q in zip(ia, ib, strict=True))
    x = np.random.default_rng(0).uniform(-30.0, 0.0, entries)
    out = np.empty_like(x)
    work = {
        "exp": lambda: K.exp_array(x, out),
        "pairs": lambda: K.pair_sums(ia, ib, f[10], f[11], beta, Kinv, f[7], True, 1),
        "call": lambda: K.moment_match(gp, X, m, S, True, True, threads=1),
    }
    best = dict.fromkeys(work, np.inf)
    with thread_limit(1):
        for fn in work.values():
            fn()  # warm (compiles)
        for _ in range(repeats):
            for k, fn in work.items():
                t0 = time.perf_counter()
                fn()
                best[k] = min(best[k], time.perf_counter() - t0)
    return entries, best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=200)
    a = ap.parse_args()
    print("one thread; ns per entry of A (the entries the pairs compute)")
    print("| size | n | exp | pairs | call | exp / pairs | pairs / call |")
    print("|---|---|---|---|---|---|---|")
    for name, n in SIZES:
        entries, best = measure(n, a.repeats)
        ns = {k: 1e9 * v / entries for k, v in best.items()}
        print(f"| {name} | {n} | {ns['exp']:.2f} | {ns['pairs']:.2f} | {ns['call']:.2f} | "
              f"{best['exp'] / best['pairs']:.0%} | {best['pairs'] / best['call']:.0%} |",
              flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
