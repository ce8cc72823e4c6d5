"""One J + dJ on the fused step and on the six-call step, by the size of the model.

    python tests/benchmarks/bench_fused_step.py [--trials 1 5 10] [--threads 2] [--arm]

The cart-pole benchmark's own policy (the GP mean through 10 pseudo-inputs, ``gSat``), cost
and horizon (40 steps), on a model of ``--trials`` random trials (1: 40 points, 5: 200, 10: the
benchmark's FITC model on 300 pseudo-inputs), on the compiled kernels, ``--threads`` threads
(``PEGTUTOR_THREADS``; BLAS at one).  With ``--arm``: the ``pilco-arm`` experiment's step
instead (no angles; its 20-centre RBF policy, its cost, 40 steps, random arm trials of 40
steps: ``--trials`` 1, 2, 4 give 40, 80 and the FITC model on 150 pseudo-inputs).  In one fresh
process for each size: the rollout with the fused step (:mod:`pegtutor.pilco.fused_step`) and
with it switched off (the six-call step), each after a warm-up that compiles it; the best of
five.  The two J must agree to rounding.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path


def arm_model(trials: int):
    """The arm's model on ``trials`` random trials of 40 steps (the ``pilco-arm`` settings:
    a full GP up to 150 transitions, then FITC on 150 pseudo-inputs), its policy and cost."""
    from pegtutor.costs import SaturatingCost
    from pegtutor.experiments.pilco_arm import (
        COST_WIDTHS,
        HORIZON,
        MAX_DATA,
        N_PSEUDO,
        arm_rbf_policy,
        run_pilco_on_arm,
    )
    from pegtutor.scene import default_scene

    scene = default_scene()
    cost = SaturatingCost(scene.target, width=COST_WIDTHS)
    agent, _ = run_pilco_on_arm(scene, cost, 0, 0, policy=arm_rbf_policy(0), max_data=MAX_DATA,
                                n_pseudo=N_PSEUDO)  # fmt: skip
    agent.n_random_trials = trials
    agent.run(0)  # (the random trials still to make)
    gp = agent.fit_model()
    m0, S0 = agent.start_distribution()
    return gp, agent.policy, cost, m0, S0, HORIZON, (), "plain_step"


def cartpole_model(trials: int):
    """The cart-pole benchmark's model on ``trials`` random trials, its own policy (the GP mean
    through 10 pseudo-inputs), cost, start and horizon (40 steps)."""
    import pegtutor.pilco as pilco
    from pegtutor.benchmarks import cartpole_swingup

    b = cartpole_swingup()
    kw = {**b.pilco_kwargs, "n_random_trials": trials, "progress": False}
    agent = pilco.PILCO(b.make_env(0), b.make_policy(0), b.cost, b.horizon, seed=0, **kw)
    agent.run(0)
    gp = agent.fit_model()
    m0, S0 = agent.start_distribution()
    return gp, agent.policy, b.cost, m0, S0, b.horizon, (3,), "angles_step"


def worker(trials: int, arm: bool) -> dict:
    from bench_pilco import best_of  # (this folder is the script's, so on sys.path)

    import pegtutor.pilco as pilco
    import pegtutor.pilco.fused_step as fused

    make = arm_model if arm else cartpole_model
    gp, policy, cost, m0, S0, horizon, angle_dims, name = make(trials)

    def run():
        return pilco.rollout(gp, policy, cost, m0, S0, horizon, grad=True,
                             angle_dims=angle_dims, noise=False)  # fmt: skip

    fused_J = run().J  # (compiles)
    fused_s = best_of(run, 5)
    real, whole = getattr(fused, name), fused.rollout_whole_for
    setattr(fused, name, lambda *args: None)
    fused.rollout_whole_for = lambda *args: None  # (the rollout's loop, over six-call steps)
    try:
        six_J = run().J  # (compiles the six-call step)
        six_s = best_of(run, 5)
    finally:
        setattr(fused, name, real)
        fused.rollout_whole_for = whole
    n = int(gp.weight_inputs_.shape[0])
    return {"n": n, "fused_ms": 1e3 * fused_s, "six_ms": 1e3 * six_s, "J": [fused_J, six_J]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, nargs="+", default=[1, 5, 10])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--arm", action="store_true", help="the arm's step (no angles)")
    ap.add_argument("--worker", type=int, default=None)
    a = ap.parse_args()
    if a.worker is not None:
        print(json.dumps(worker(a.worker, a.arm)))
        return
    env = {**os.environ, "PEGTUTOR_KERNELS": "compiled", "PEGTUTOR_THREADS": str(a.threads)}
    env["OMP_NUM_THREADS"] = env["OPENBLAS_NUM_THREADS"] = env["MKL_NUM_THREADS"] = "1"
    print(f"{'the arm' if a.arm else 'the cart-pole'}, {a.threads} thread(s)")
    print("| weight points | fused ms | six-call ms | ratio | J relative difference |")
    print("|---|---|---|---|---|")
    for trials in a.trials:
        cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", str(trials)]
        cmd += ["--arm"] if a.arm else []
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
