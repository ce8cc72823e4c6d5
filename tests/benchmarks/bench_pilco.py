"""Speed of PILCO on the arm model: analytic vs finite-difference policy gradients, and one
iteration of the loop.

    python tests/benchmarks/bench_pilco.py

Figures printed:

1. one evaluation of J and dJ/dpsi (Eq 3-19) on a GP model of the arm (n = 300 transitions,
   inputs (x, u) in R^6, outputs Delta x in R^4), horizon T = 40, for the linear policy
   (10 parameters) and RBF policies of 10 centres (64 parameters) and of 20 (124, the
   ``pilco-arm`` policy): analytic forward-mode
   gradient against central finite differences (2P + 1 rollouts without gradients), measured
   in the same run (target: analytic >= 5x faster); then the ``pilco-arm`` policy's J + dJ on
   the experiment's FITC model of the same 300 transitions, against the full GP's;
2. the wall time of one PILCO iteration (fit the GP on 300 transitions, optimise the policy,
   run the 40-step trial) (target <= 30 s): for the linear policy with at most 50 L-BFGS-B
   iterations, and for the configuration of the ``pilco-arm`` experiment (an RBF policy of
   20 centres, the two-width cost, at most 80 iterations): first with a full GP on all 300
   transitions, then with the experiment's own model, FITC with ``N_PSEUDO`` pseudo-inputs
   on all of them once they pass ``MAX_DATA`` (:data:`pegtutor.experiments.pilco_arm.N_PSEUDO`);
   the ratio of the two, both from this run, and what each planned policy really did.
"""

from __future__ import annotations

import time

import numpy as np

from pegtutor.arm import PegArmEnv
from pegtutor.costs import SaturatingCost
from pegtutor.pilco import PILCO, DynamicsGP, rollout
from pegtutor.policies import LinearPolicy, RBFPolicy
from pegtutor.sparse_gp import SparseGP

HORIZON = 40
N_DATA = 300


def arm_data(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Transitions of the arm under smooth random commands towards the hole."""
    env = PegArmEnv(horizon=HORIZON)
    rng = np.random.default_rng(seed)
    X, Y = [], []
    while len(X) < n:
        x, _ = env.reset(seed=len(X))
        x = np.asarray(x, float)
        u = np.zeros(2)
        for _ in range(HORIZON):
            u = np.clip(0.6 * u + 0.15 * rng.normal(size=2) + [0.05, -0.05], -0.3, 0.3)
            x1, _, term, trunc, _ = env.step(u)
            x1 = np.asarray(x1, float)
            X.append(np.concatenate([x, u]))
            Y.append(x1 - x)
            x = x1
            if term or trunc:
                break
    return np.array(X[:n]), np.array(Y[:n])


def best_of(fn, repeats: int = 3) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    # imported here, not at the top: bench_swing_up.py imports arm_data from this file on
    # checkouts older than these settings
    from pegtutor.experiments.pilco_arm import (
        COST_WIDTHS,
        MAX_DATA,
        N_CENTRES,
        N_PSEUDO,
        POLICY_MAX_ITER,
        arm_rbf_policy,
    )

    env = PegArmEnv(horizon=HORIZON)
    X, Y = arm_data(N_DATA)
    gp = DynamicsGP(n_restarts=0, seed=0).fit(X, Y)
    m0 = np.asarray(env.reset(seed=0)[0], float)
    S0 = 1e-4 * np.eye(4)
    cost = SaturatingCost(env.target, width=0.25)
    print(
        f"arm model: n = {N_DATA} transitions, D = 6 inputs, E = 4 outputs, horizon T = {HORIZON}"
    )
    policies = {
        "linear (P=10)": LinearPolicy(0.1 * np.ones((2, 4)), [0.1, -0.1], u_max=0.3),
        "rbf (P=64)": RBFPolicy.random(m0, [0.2, 0.2, 0.2, 0.2], 2, n_basis=10, u_max=0.3, seed=0),
        f"rbf (P={arm_rbf_policy(0).n_params})": arm_rbf_policy(0),
    }
    for name, policy in policies.items():
        P = policy.n_params
        analytic = best_of(
            lambda policy=policy: rollout(gp, policy, cost, m0, S0, HORIZON, grad=True)
        )
        plain = best_of(lambda policy=policy: rollout(gp, policy, cost, m0, S0, HORIZON))

        def finite_differences(policy=policy, h=1e-4):
            p0 = policy.params.copy()
            P = p0.size
            rollout(gp, policy, cost, m0, S0, HORIZON)
            for k in range(P):
                for s in (h, -h):
                    e = np.zeros(P)
                    e[k] = s
                    policy.params = p0 + e
                    rollout(gp, policy, cost, m0, S0, HORIZON)
            policy.params = p0

        fd = best_of(finite_differences, repeats=1)
        print(
            f"{name:14s}: J alone {plain * 1e3:7.1f} ms | J + analytic dJ {analytic * 1e3:7.1f} ms | "
            f"J + finite-difference dJ ({2 * P + 1} rollouts) {fd * 1e3:8.1f} ms | "
            f"analytic is {fd / analytic:5.1f}x faster"
        )

    # the pilco-arm policy's J + dJ on the experiment's model of the same 300 transitions
    fitc = SparseGP(N_PSEUDO, seed=0, n_restarts=0, max_lengthscale=30.0).fit(X, Y)
    policy, cost_2 = arm_rbf_policy(0), SaturatingCost(env.target, width=COST_WIDTHS)
    on_full = best_of(lambda: rollout(gp, policy, cost_2, m0, S0, HORIZON, grad=True))
    on_fitc = best_of(lambda: rollout(fitc, policy, cost_2, m0, S0, HORIZON, grad=True))
    print(
        f"pilco-arm policy, J + analytic dJ: full GP on {N_DATA} points {on_full * 1e3:.1f} ms | "
        f"FITC with {N_PSEUDO} pseudo-inputs on the same points {on_fitc * 1e3:.1f} ms | "
        f"{on_full / on_fitc:.2f}x faster"
    )

    # one PILCO iteration with a full training set: the linear policy, and the configuration
    # of the pilco-arm experiment (RBF policy, two-width cost, its iteration limit)
    arm_name = (
        f"pilco-arm: RBF policy of {N_CENTRES} centres (P = {arm_rbf_policy(0).n_params}), "
        f"cost widths {COST_WIDTHS}, at most {POLICY_MAX_ITER} iterations"
    )
    full_name = f"{arm_name}, full GP"
    fitc_name = f"{arm_name}, the experiment's FITC with {N_PSEUDO} pseudo-inputs"
    configs = {  # name: (policy, cost, iteration limit, model settings)
        "linear policy, at most 50 L-BFGS-B iterations, full GP": (
            LinearPolicy.zeros(4, 2, u_max=0.3),
            cost,
            50,
            {"max_data": N_DATA},
        ),
        full_name: (
            arm_rbf_policy(0),
            SaturatingCost(env.target, width=COST_WIDTHS),
            POLICY_MAX_ITER,
            {"max_data": N_DATA},
        ),
        fitc_name: (
            arm_rbf_policy(0),
            SaturatingCost(env.target, width=COST_WIDTHS),
            POLICY_MAX_ITER,
            {"max_data": MAX_DATA, "n_pseudo": N_PSEUDO},
        ),
    }
    seconds = {}
    for name, (policy, cost_k, max_iter, model) in configs.items():
        agent = PILCO(
            env,
            policy,
            cost_k,
            HORIZON,
            n_restarts=0,
            max_iter=max_iter,
            gp_n_restarts=0,
            progress=False,
            **model,
        )
        agent.m0 = m0
        agent.X, agent.Y = X, Y
        agent.trial_of = np.zeros(len(X), dtype=int)
        t0 = time.perf_counter()
        agent.fit_model()
        t1 = time.perf_counter()
        info = agent.improve_policy()
        t2 = time.perf_counter()
        states, _, infos = agent.run_trial()
        t3 = time.perf_counter()
        seconds[name] = t3 - t0
        print(
            f"one PILCO iteration (n = {N_DATA}, T = {HORIZON}; {name}): {t3 - t0:.1f} s "
            f"(GP fit {t1 - t0:.1f} s, policy search {t2 - t1:.1f} s with "
            f"{info['evaluations']} evaluations, {(t2 - t1) / info['evaluations']:.3f} s each; "
            f"trial {t3 - t2:.2f} s); the planned trial: real cost {cost_k(states).sum():.1f}, "
            f"block at rest on the target: {bool(infos[-1]['success'])}"
        )
    full, fitc = seconds[full_name], seconds[fitc_name]
    print(
        f"pilco-arm iteration: FITC {fitc:.1f} s against the full GP's {full:.1f} s, {full / fitc:.2f}x faster"
    )


if __name__ == "__main__":
    main()
