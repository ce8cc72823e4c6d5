"""One J + dJ as one compiled call against the rollout's loop, alone and two side by side.

    python tests/benchmarks/bench_whole_rollout.py [--trials 1 3] [--arm] [--rounds 5]

The model, policy and cost of ``bench_fused_step.py`` (the cart-pole's, or with ``--arm`` the
``pilco-arm`` experiment's) on ``--trials`` random trials (1: 40 points, 3: 120), on the compiled
kernels, in one process: J + dJ with the whole rollout in one compiled call
(:func:`pegtutor.pilco.fused_step.rollout_whole_for`) and with it switched off (the rollout's
loop over the same one-call steps), each alone on one thread and as two searches run it, two
threads side by side, each on one thread (``thread_limit(1)``, as
:func:`pegtutor.pilco.optimise_policy` runs its starts).  Prints the time per J + dJ, the best
of ``--rounds`` rounds of 20, and how much work the two threads together did (the throughput of
two against one).  The two ways give the same J, bit for bit.
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
os.environ["PEGTUTOR_KERNELS"] = "compiled"
for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[var] = "1"


def per_call(run, threads: int, rounds: int, calls: int = 20) -> float:
    """Seconds per call of ``run``, the best of ``rounds``, on ``threads`` threads side by side."""
    best = float("inf")
    for _ in range(rounds):
        workers = [threading.Thread(target=lambda: [run() for _ in range(calls)])
                   for _ in range(threads)]  # fmt: skip
        t0 = time.perf_counter()
        for w in workers:
            w.start()
        for w in workers:
            w.join()
        best = min(best, (time.perf_counter() - t0) / (threads * calls))
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, nargs="+", default=[1, 3])
    ap.add_argument("--arm", action="store_true", help="the arm's model, policy and cost")
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args()
    from bench_fused_step import arm_model, cartpole_model

    print(f"{'the arm' if a.arm else 'the cart-pole'}: ms per J + dJ")
    print("| points | whole, alone | loop, alone | ratio | whole, two side by side | "
          "loop, two side by side | ratio | throughput of two: whole / loop |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    for trials in a.trials:
        print(row((arm_model if a.arm else cartpole_model)(trials), a.rounds), flush=True)


def row(model, rounds: int) -> str:
    """The table's row of one model: both ways, alone and two side by side."""
    import pegtutor.pilco as pilco
    import pegtutor.pilco.fused_step as fused
    from pegtutor.parallel import thread_limit

    gp, policy, cost, m0, S0, horizon, angle_dims, _ = model

    def run():
        with thread_limit(1):
            return pilco.rollout(gp, policy, cost, m0, S0, horizon, grad=True,
                                 angle_dims=angle_dims, noise=False)  # fmt: skip

    whole = fused.rollout_whole_for
    times, Js = {}, {}
    try:
        for name, fn in (("whole", whole), ("loop", lambda *args: None)):
            fused.rollout_whole_for = fn
            Js[name] = run().J  # (compiles)
            times[name] = [per_call(run, k, rounds) for k in (1, 2)]
    finally:
        fused.rollout_whole_for = whole
    if Js["whole"] != Js["loop"]:
        raise SystemExit(f"the two ways' J differ: {Js}")
    (w1, w2), (l1, l2) = times["whole"], times["loop"]
    return (f"| {gp.weight_inputs_.shape[0]} | {1e3 * w1:.2f} | {1e3 * l1:.2f} | {l1 / w1:.2f}x | "
            f"{1e3 * w2:.2f} | {1e3 * l2:.2f} | {l2 / w2:.2f}x | {w1 / w2:.2f} / {l1 / l2:.2f} |")  # fmt: skip


if __name__ == "__main__":
    main()
