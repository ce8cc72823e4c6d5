"""One cart-pole J + dJ on the fused step and on the six-call step, by the size of the model.

    python tests/benchmarks/bench_fused_step.py [--trials 1 5 10] [--threads 2]

The cart-pole benchmark's own policy (the GP mean through 10 pseudo-inputs, ``gSat``), cost
and horizon (40 steps), on a model of ``--trials`` random trials (1: 40 points, 5: 200, 10: the
benchmark's FITC model on 300 pseudo-inputs), on the compiled kernels, ``--threads`` threads
(``PEGTUTOR_THREADS``; BLAS at one).  In one fresh process for each size: the rollout with the
fused step (:mod:`pegtutor.pilco.fused_step`, where it applies: below ``FUSED_BELOW_N``
points; above, both columns are the six-call step) and with the fused step switched off, each
after a warm-up that compiles it; the best of five.  The two J must agree to rounding.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path


def worker(trials: int) -> dict:
    from bench_pilco import best_of  # (this folder is the script's, so on sys.path)

    import pegtutor.pilco as pilco
    import pegtutor.pilco.fused_step as fused
    from pegtutor.benchmarks import cartpole_swingup

    b = cartpole_swingup()
    kw = {**b.pilco_kwargs, "n_random_trials": trials, "progress": False}
    agent = pilco.PILCO(b.make_env(0), b.make_policy(0), b.cost, b.horizon, seed=0, **kw)
    agent.run(0)
    gp = agent.fit_model()
    m0, S0 = agent.start_distribution()

    def run():
        return pilco.rollout(gp, agent.policy, b.cost, m0, S0, b.horizon, grad=True,
                             angle_dims=(3,), noise=False)  # fmt: skip

    fused_J = run().J  # (compiles)
    fused_s = best_of(run, 5)
    real, fused.angles_step = fused.angles_step, lambda *args: None
    try:
        six_J = run().J  # (compiles the six-call step)
        six_s = best_of(run, 5)
    finally:
        fused.angles_step = real
    n = int(gp.weight_inputs_.shape[0])
    return {"n": n, "fused_ms": 1e3 * fused_s, "six_ms": 1e3 * six_s, "J": [fused_J, six_J]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, nargs="+", default=[1, 5, 10])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--worker", type=int, default=None)
    a = ap.parse_args()
    if a.worker is not None:
        print(json.dumps(worker(a.worker)))
        return
    env = {**os.environ, "PEGTUTOR_KERNELS": "compiled", "PEGTUTOR_THREADS": str(a.threads)}
    env["OMP_NUM_THREADS"] = env["OPENBLAS_NUM_THREADS"] = env["MKL_NUM_THREADS"] = "1"
    print(f"{a.threads} thread(s)")
    print("| weight points | fused ms | six-call ms | ratio | J relative difference |")
    print("|---|---|---|---|---|")
    for trials in a.trials:
        cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", str(trials)]
        res = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
        if res.returncode:
            raise SystemExit(f"trials={trials} failed:\n{res.stderr[-2000:]}")
        r = json.loads(res.stdout.strip().splitlines()[-1])
        rel = abs(r["J"][0] - r["J"][1]) / abs(r["J"][1])
        if rel > 1e-9:
            raise SystemExit(f"the two steps' J differ: {r['J']}")
        print(f"| {r['n']} | {r['fused_ms']:.1f} | {r['six_ms']:.1f} | "
              f"{r['six_ms'] / r['fused_ms']:.2f}x | {rel:.1e} |", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
