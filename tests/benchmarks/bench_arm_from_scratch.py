"""Wall time of learning the arm from scratch, seed by seed: the NumPy kernels against the
compiled ones, in one run.

    python tests/benchmarks/bench_arm_from_scratch.py [--seeds 0 1 ... 9] [--threads 2]

The ``pilco-arm`` experiment's seed (:func:`pegtutor.experiments.pilco_arm.arm_run`: the RBF
policy of 20 centres, the two-width cost, one random trial, then learned trials until the
block rests at the target, at most ``MAX_TRIALS``), each seed run twice, in two processes:
one with ``PEGTUTOR_KERNELS=numpy`` (the course's default, what notebooks 08 and 10 run)
and one with ``PEGTUTOR_KERNELS=compiled``.  The compiled process compiles its kernels first
(one short rollout with and without the gradient), and that time is printed apart: it is
paid once per process, not per seed.  Each process runs the seeds in turn with ``--threads``
threads for moment matching's output pairs and BLAS at one.

The two paths agree to rounding, not bit for bit, and a PILCO run is chaotic in those bits:
a seed's trials can differ between the two, so the table gives each path's own trials to
success beside its time.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]


def warm_up() -> float:
    """Compile the kernels the arm's run takes (if compiled), on a small model; seconds."""
    from pegtutor.costs import SaturatingCost
    from pegtutor.experiments.pilco_arm import COST_WIDTHS, arm_rbf_policy
    from pegtutor.numerics import compiled_kernels
    from pegtutor.pilco import DynamicsGP, fused_step, rollout
    from pegtutor.scene import default_scene

    if not compiled_kernels():
        return 0.0
    t0 = time.perf_counter()
    rng = np.random.default_rng(0)
    gp = DynamicsGP(n_restarts=0, seed=0).fit(rng.normal(size=(30, 6)), rng.normal(size=(30, 4)))
    cost = SaturatingCost(default_scene().target, width=COST_WIDTHS)
    for grad in (True, False):
        rollout(gp, arm_rbf_policy(0), cost, np.zeros(4), 1e-4 * np.eye(4), 2, grad=grad,
                var=not grad)  # fmt: skip
    # and the six-call step, which a step takes where the fused one gives way (a lifted
    # covariance), so that no seed's time holds its compilation
    real, fused_step.plain_step = fused_step.plain_step, lambda *args: None
    try:
        rollout(gp, arm_rbf_policy(0), cost, np.zeros(4), 1e-4 * np.eye(4), 2, grad=True)
    finally:
        fused_step.plain_step = real
    return time.perf_counter() - t0


def worker(seeds: list[int]) -> None:
    from pegtutor.experiments.pilco_arm import arm_run

    out = {"compile_s": warm_up(), "seeds": {}}
    for seed in seeds:
        res = arm_run(seed)
        out["seeds"][seed] = {
            "wall_s": res["wall_s"],
            "first_success": res["first_success"],
            "trials": len(res["rows"]),
        }
    print(json.dumps(out))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(10)))
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        worker(a.seeds)
        return
    got = {}
    for kernels in ("numpy", "compiled"):
        env = {**os.environ, "PYTHONPATH": str(REPO), "PEGTUTOR_KERNELS": kernels}
        env.update(OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
        env["PEGTUTOR_THREADS"] = str(a.threads)
        cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", "--seeds"]
        res = subprocess.run(
            [*cmd, *map(str, a.seeds)], env=env, capture_output=True, text=True, check=False
        )
        if res.returncode:
            raise SystemExit(f"the {kernels} run failed:\n{res.stderr[-2000:]}")
        got[kernels] = json.loads(res.stdout.strip().splitlines()[-1])
    print(f"the arm from scratch (pilco-arm's seeds), {a.threads} threads; wall time per seed")
    print(f"compiling the kernels first: {got['compiled']['compile_s']:.1f} s (once per process)")
    print("| seed | NumPy s | trials to success | compiled s | trials to success | speed-up |")
    print("|---|---|---|---|---|---|")
    for seed in a.seeds:
        u, v = got["numpy"]["seeds"][str(seed)], got["compiled"]["seeds"][str(seed)]

        def trials(r):
            return "none" if r["first_success"] is None else str(r["first_success"])

        print(
            f"| {seed} | {u['wall_s']:.1f} | {trials(u)} | {v['wall_s']:.1f} | {trials(v)} | "
            f"{u['wall_s'] / v['wall_s']:.2f}x |"
        )
    for k in ("numpy", "compiled"):
        w = [r["wall_s"] for r in got[k]["seeds"].values()]
        print(f"{k}: median {np.median(w):.1f} s, max {np.max(w):.1f} s")


if __name__ == "__main__":
    main()
