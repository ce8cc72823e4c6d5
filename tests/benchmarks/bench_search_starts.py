"""One learned cart-pole iteration with its two search starts in turn and side by side.

    python tests/benchmarks/bench_search_starts.py [--trials 1 3 5] [--kernels numpy compiled]

The cart-pole benchmark's own iteration (``pegtutor.benchmarks.cartpole_swingup``'s
defaults: the GP-mean policy, BFGS for 150 iterations, one extra start, so two searches)
after ``--trials`` random trials (40 points each): fit the model, search the policy, run the
trial.  Each figure is one iteration in a fresh process: with one thread
(``PEGTUTOR_THREADS=1``: the starts one after the other); with two threads and the starts in
turn, as before (each moment matching sharing its output pairs between the threads); with two
and the starts side by side (:func:`pegtutor.pilco.optimise_policy`'s ``parallel=True``, its
default on the compiled kernels).  The ratio is the
last two's.  BLAS at one thread in all three.  All three must find the same J, bit for bit.  With the compiled kernels each process
compiles them first, before its clock starts.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def worker(trials: int, serial: bool) -> dict:
    import numpy as np

    import pegtutor.pilco as pilco

    # the starts in turn (as until 25 December 2026, each moment matching threaded) or side
    # by side, whatever the kernels (optimise_policy's default chooses by the kernels)
    search_policy = pilco.agent.optimise_policy
    pilco.agent.optimise_policy = lambda *a, **k: search_policy(*a, **k, parallel=not serial)
    from pegtutor.benchmarks import cartpole_swingup
    from pegtutor.numerics import compiled_kernels

    b = cartpole_swingup()
    kw = {**b.pilco_kwargs, "n_random_trials": trials, "progress": False}
    agent = pilco.PILCO(b.make_env(0), b.make_policy(0), b.cost, b.horizon, seed=0, **kw)
    agent.run(0)  # the random trials
    if compiled_kernels():  # compile before the clock: a rollout with and one without dJ
        gp = agent.fit_model()
        m0, S0 = agent.start_distribution()
        for grad in (True, False):
            pilco.rollout(gp, agent.policy, b.cost, m0, S0, 2, grad=grad, var=not grad,
                          angle_dims=(3,), noise=False)  # fmt: skip
    search = {}
    improve = agent.improve_policy

    def counted():
        search.update(improve())
        return search

    agent.improve_policy = counted
    t0 = time.perf_counter()
    agent.run(1)
    seconds = time.perf_counter() - t0
    rec = agent.history[-1]
    return {"seconds": seconds, "J": float(rec.predicted_cost), "n": int(rec.n_data),
            "evaluations": search["evaluations"], "runs": search["runs"],
            "params": float(np.sum(agent.policy.params))}  # fmt: skip


def in_process(trials: int, threads: int, kernels: str, serial: bool = False) -> dict:
    env = {**os.environ, "PEGTUTOR_THREADS": str(threads), "PEGTUTOR_KERNELS": kernels}
    env["OMP_NUM_THREADS"] = env["OPENBLAS_NUM_THREADS"] = env["MKL_NUM_THREADS"] = "1"
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", str(trials)]
    cmd += ["--serial-starts"] if serial else []
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    if res.returncode:
        raise SystemExit(f"trials={trials} threads={threads} failed:\n{res.stderr[-2000:]}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, nargs="+", default=[1, 3, 5])
    ap.add_argument("--kernels", nargs="+", default=["numpy", "compiled"])
    ap.add_argument("--worker", type=int, default=None)
    ap.add_argument("--serial-starts", action="store_true")
    a = ap.parse_args()
    if a.worker is not None:
        print(json.dumps(worker(a.worker, a.serial_starts)))
        return
    print(f"{'kernels':9} {'n':>4} {'evals':>6} {'1 thread s':>11} {'2, in turn s':>13} "
          f"{'2, side by side s':>18} {'ratio':>6}  same J")  # fmt: skip
    for kernels in a.kernels:
        for trials in a.trials:
            one = in_process(trials, 1, kernels)
            turn = in_process(trials, 2, kernels, serial=True)
            two = in_process(trials, 2, kernels)
            for other in (turn, two):
                same = one["J"] == other["J"] and one["runs"] == other["runs"]
                if not (same and one["params"] == other["params"]):
                    raise SystemExit(f"the searches differ: {one} against {other}")
            print(f"{kernels:9} {one['n']:4d} {one['evaluations']:6d} {one['seconds']:11.1f} "
                  f"{turn['seconds']:13.1f} {two['seconds']:18.1f} "
                  f"{turn['seconds'] / two['seconds']:5.2f}x  yes", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
