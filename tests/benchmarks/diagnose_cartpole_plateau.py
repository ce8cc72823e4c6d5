"""Why a cart-pole seed stays on its plateau: ask its model about another seed's solving policy.

    python tests/benchmarks/diagnose_cartpole_plateau.py [--runs DIR] [--solved 0] [--stuck 3]
        [--n-trials 4]

Runs (or, if ``DIR/seed_<k>`` already holds a checkpoint, loads) two seeds of the cart-pole
as the benchmark was until December 2026 (``cartpole_swingup(policy="rbf", squash="sat")``
with PILCO's own defaults for the search and the model: L-BFGS-B of at most 100 iterations,
each fit from the data-scaled default, noisy predictions; see ``OLD_SETTINGS``) for
``--n-trials`` learned trials each, saving every trial (``PILCO(save_dir=...)``).  Then it
refits the stuck seed's model on all its data and prints:

1. the expected cost J its model gives its own policy and the solving seed's policy, next to
   the solving policy's real cost and the solving seed's own prediction of it, and the J of
   that policy's mirror image (the same swing-up on the other side of the top);
2. along the solving trial's real trajectory, the angle the stuck model predicts for that
   policy (mean and standard deviation) and its expected step cost;
3. for each trial of both seeds, where the pole came within 0.6 rad of upright: the step, the
   angle and the angular velocity (which side of the top, and how fast).

Notebook 11 quotes these figures for seeds 0 and 3, as this script printed them on 22 December
2026 with numpy's and OpenBLAS's AVX2 code paths (the course's machine; elsewhere set the
variables of ``pegtutor/numerics.py``): seed 0 solved after 3 learned trials, seed 3 at
28.66 after 4; seed 3's model gives seed 0's solving policy J = 31.3 and its own 33.6.  The
model preferred a policy that the search had not found.  The original's search
(``optimiser="BFGS"``, now the benchmark's) does not stall there.
"""

from __future__ import annotations

import argparse
import copy
from pathlib import Path

import numpy as np

from pegtutor.benchmarks import cartpole_swingup, upright_error
from pegtutor.pilco import PILCO
from pegtutor.pilco.checkpoint import MANIFEST

#: the search and model settings the diagnosed runs used (PILCO's defaults)
OLD_SETTINGS = {
    "optimiser": "L-BFGS-B",
    "max_iter": 100,
    "gp_warm_start": False,
    "predict_noise": True,
}


def run_or_load(seed: int, folder: Path, n_trials: int) -> PILCO:
    b = cartpole_swingup(policy="rbf", squash="sat")
    if (folder / MANIFEST).exists():
        agent = PILCO.load(folder, env=b.make_env(seed), progress=False)
    else:
        kwargs = {**b.pilco_kwargs, **OLD_SETTINGS, "progress": True, "save_dir": folder}
        agent = PILCO(b.make_env(seed), b.make_policy(seed), b.cost, b.horizon, seed=seed, **kwargs)
        agent.run(0)
    while len(agent.history) - agent.n_random_trials < n_trials and not b.solved(agent):
        agent.run(1)
    return agent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, default=Path("cartpole_plateau_runs"))
    ap.add_argument("--solved", type=int, default=0, help="a seed that solves it")
    ap.add_argument("--stuck", type=int, default=3, help="a seed that stays on the plateau")
    ap.add_argument("--n-trials", type=int, default=4)
    a = ap.parse_args()
    good = run_or_load(a.solved, a.runs / f"seed_{a.solved}", a.n_trials)
    stuck = run_or_load(a.stuck, a.runs / f"seed_{a.stuck}", a.n_trials)
    for name, agent in (("solved", good), ("stuck", stuck)):
        print(
            f"seed {agent.seed} ({name}): real costs",
            [round(r.real_cost, 2) for r in agent.history],
        )

    stuck.fit_model()
    own = stuck.predict().J
    own_policy, stuck.policy = stuck.policy, good.policy  # the solving policy, on this model
    pred = stuck.predict()
    # its mirror image, swinging up on the other side: pi'(x) = -pi(M x) with M the pole's
    # reflection on the policy's inputs (x, x_dot, theta_dot, sin theta, cos theta)
    stuck.policy = copy.deepcopy(good.policy)
    stuck.policy.centres = good.policy.centres * np.array([-1.0, -1.0, -1.0, -1.0, 1.0])
    stuck.policy.weights = -good.policy.weights
    mirrored = stuck.predict().J
    stuck.policy = own_policy
    last = good.history[-1]
    print(
        f"\n1. seed {a.stuck}'s model: J of its own policy {own:.1f}; of seed {a.solved}'s "
        f"solving policy {pred.J:.1f} (real cost {last.real_cost:.1f}; seed {a.solved}'s model "
        f"predicted {last.predicted_cost:.1f}); of its mirror image {mirrored:.1f}"
    )

    real = np.asarray(last.states)
    print(f"\n2. along seed {a.solved}'s solving trial: real theta | seed {a.stuck}'s model")
    for t in sorted({*range(0, len(real), 3), len(real) - 1}):  # every third step, and the last
        sd = np.sqrt(pred.covs[t, 3, 3])
        print(
            f"   step {t:2d}: {real[t, 3]:6.2f} | {pred.means[t, 3]:6.2f} +- {sd:5.2f}, "
            f"expected cost {pred.cost_means[t]:.2f}"
        )

    print("\n3. where each trial came within 0.6 rad of upright: (step, theta, theta_dot)")
    for agent in (good, stuck):
        for r in agent.history:
            st = np.asarray(r.states)
            near = np.flatnonzero(upright_error(st[:, 3], np.pi) < 0.6)
            pts = [(int(k), round(float(st[k, 3]), 2), round(float(st[k, 2]), 1)) for k in near]
            print(f"   seed {agent.seed} trial {r.trial}: {pts[:8]}")


if __name__ == "__main__":
    main()
