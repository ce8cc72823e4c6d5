"""Where one J + dJ/dpsi of the cart-pole goes, by part, on the NumPy and the compiled kernels.

    python tests/benchmarks/profile_rollout.py [--trials 1 10]

The cart-pole benchmark's own policy (the GP mean through 10 pseudo-inputs, ``gSat``) and
cost, the horizon of 40 steps, a GP fitted on ``--trials`` random trials (1: 40 points, a
full GP; 10: 400 points, the benchmark's FITC model on 300 pseudo-inputs).  Each path in its
own process (compiled: after one warm-up call, which compiles), one thread, under cProfile;
each part's share is its functions' own time (tottime), the parts named by module: moment
matching (``moment_matching``, ``mm_kernels``), the policy's moments (``policies``,
``policy_moments``, ``policy_kernels``), the angles' and costs' moments (``angles``,
``costs``, ``step_kernels``), the chain rule and the rest of a step (``propagation``,
``chain_kernels``, ``fused_step``: the compiled step is three calls around the pair sums, the
angles' and the policy's moments and moment matching's front and back inside them, so on the
compiled kernels this part holds all of those and moment matching only its pair sums),
numpy's and numba's own code (their Python functions and C calls, made from all of these), and
the rest (the standard library, the rollout's bookkeeping).
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
PARTS = {
    "moment matching": ("moment_matching.py", "mm_kernels.py"),
    "policy moments": ("policies.py", "policy_moments.py", "policy_kernels.py"),
    "angles and costs": ("angles.py", "costs.py", "step_kernels.py"),
    "chain rule, rest of a step": ("propagation.py", "chain_kernels.py", "fused_step.py"),
    "numpy's and numba's own code": ("numpy", "numba", "~"),
}


def worker(trials: int) -> dict:
    import numpy as np
    from bench_fused_step import cartpole_model  # (this folder is the script's, so on sys.path)

    import pegtutor.pilco as pilco

    gp, policy, cost, m0, S0, horizon, angle_dims, _ = cartpole_model(trials)

    def run():
        return pilco.rollout(gp, policy, cost, m0, S0, horizon, grad=True,
                             angle_dims=angle_dims, noise=False)  # fmt: skip

    run()  # warm (compiles the kernels on the compiled path)
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        run()
        times.append(time.perf_counter() - t0)
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(3):
        run()
    prof.disable()
    st = pstats.Stats(prof)
    shares = dict.fromkeys([*PARTS, "the rest"], 0.0)
    for (path, _, _), v in st.stats.items():
        name = next((k for k, keys in PARTS.items() if any(s in path for s in keys)), "the rest")
        shares[name] += v[2]
    total = sum(shares.values())
    n = int(getattr(gp, "Xu_", gp.X_).shape[0])
    return {"ms": 1e3 * float(np.median(times)), "n": n,
            "shares": {k: v / total for k, v in shares.items()}}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, nargs="+", default=[1, 10])
    ap.add_argument("--worker", type=int, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker is not None:
        print(json.dumps(worker(a.worker)))
        return
    print("| points | kernels | ms per J + dJ | " + " | ".join([*PARTS, "the rest"]) + " |")
    print("|---" * (len(PARTS) + 4) + "|")
    for trials in a.trials:
        for kernels in ("numpy", "compiled"):
            env = {**os.environ, "PYTHONPATH": str(REPO), "PEGTUTOR_KERNELS": kernels}
            env.update(OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", PEGTUTOR_THREADS="1")
            cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", str(trials)]
            res = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
            r = json.loads(res.stdout.strip().splitlines()[-1])
            cells = " | ".join(f"{100 * v:.0f} %" for v in r["shares"].values())
            print(f"| {r['n']} | {kernels} | {r['ms']:.1f} | {cells} |", flush=True)


if __name__ == "__main__":
    main()
