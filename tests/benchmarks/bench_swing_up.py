"""Speed of PILCO's objective (J and dJ/dpsi) and of one iteration: now against a baseline commit.

    python tests/benchmarks/bench_swing_up.py [--baseline REF] [--repeats 3] [--skip-iterations]
                                              [--only CASE ...] [--rounds 1]
                                              [--kernels numpy|compiled]

Every figure is measured twice in the same run: in a fresh Python process on the working tree
and in one on a checkout of ``REF`` (``git archive``; default ``4bb9fe4``, the code before the
issue-13 speed work), the two alternating, so the ratio compares the two codes on one machine
in one state.  Each process reports its time (the best of ``--repeats``) and the J it computed;
the two J must agree (the speed work changes no number beyond rounding).

Cases:

1. ``arm``: one J + dJ on the arm model of ``bench_pilco.py`` (n = 300, T = 40, the
   ``pilco-arm`` RBF policy of 20 centres);
2. ``cartpole-40``, ``cartpole-400``: one J + dJ on the cart-pole (T = 40, the angle read
   through sin/cos) with the GP fitted on 1 and on 10 random trials (n = 40 and 400), for a
   fixed RBF policy; ``cartpole-gpmean-40`` the same at n = 40 for the benchmark's own policy
   (the GP mean through 10 pseudo-inputs, bounded by ``gSat``), where the policy's moments
   are most of the time (a baseline older than ``GPMeanPolicy`` reports it as n/a);
3. ``iteration-pendulum``, ``iteration-cartpole``: one PILCO iteration (fit the GP, search the
   policy with the benchmark's settings but one start, as in every baseline, run the trial)
   after five random trials (n = 200);
4. ``iteration-arm``: one iteration of the ``pilco-arm`` experiment's configuration (the RBF
   policy of 20 centres, the two-width cost, its iteration limit, its FITC model) on the 300
   arm transitions of ``bench_pilco.py``, as that script's last figure.

``--kernels compiled`` runs the working tree's processes with ``PEGTUTOR_KERNELS=compiled``
(its compiled kernels, :func:`pegtutor.numerics.compiled_kernels`; their first call, which
compiles them, is a warm-up the J + dJ cases leave out and the iteration cases make before
the clock starts); the baseline's run on its NumPy code, or with ``--baseline-kernels
compiled`` on its own compiled kernels (a baseline from 25 December 2026 on).

Both processes get as many threads as this machine has cores (moment matching shares its
output pairs among them since ``a4ab594``; BLAS stays at one thread in both).

The working tree's profile of the arm evaluation (the share in moment matching) comes last.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
CASES = (
    "arm",
    "cartpole-40",
    "cartpole-400",
    "cartpole-gpmean-40",
    "iteration-pendulum",
    "iteration-cartpole",
    "iteration-arm",
)


# -- what one process measures (on whichever pegtutor is first on its path) --------------------
def _cartpole_policy(seed: int = 0):
    """The same 10-centre RBF policy in both trees (not the benchmark's make_policy, which the
    speed work's branch also changed)."""
    from pegtutor.policies import RBFPolicy

    rng = np.random.default_rng(seed)
    cols = [rng.normal(0, 1, 10), rng.normal(0, 1, 10), rng.normal(0, 3, 10)]
    cols += [rng.uniform(-1, 1, 10), rng.uniform(-1, 1, 10)]
    C = np.column_stack(cols)
    return RBFPolicy(C, 0.1 * rng.standard_normal((10, 1)), [1.0, 1.0, 1.0, 0.7, 0.7], 10.0)


def _gp_mean_policy(seed: int = 0):
    """The benchmark's policy as ``cartpole_swingup().make_policy(seed)`` builds it, spelled
    out here so that both trees build the same one."""
    from pegtutor.policies import GPMeanPolicy

    rng = np.random.default_rng(seed)
    x0 = 0.1 * rng.standard_normal((10, 4))
    C = np.column_stack([x0[:, :3], np.sin(x0[:, 3]), np.cos(x0[:, 3])])
    t = 0.1 * rng.standard_normal((10, 1))
    return GPMeanPolicy(C, t, [1.0, 1.0, 1.0, 0.7, 0.7], u_max=10.0, noise=0.01, squash="sat")


def _best(fn, repeats: int) -> float:
    from bench_pilco import best_of

    fn()  # warm: imports, caches
    return best_of(fn, repeats)


def warm_up(gp, policy, cost, m0, S0, horizon: int, angle_dims=()) -> None:
    """With the compiled kernels: compile them before the clock starts (one rollout with and
    one without the gradient, as a policy search and a prediction make, and one on the
    six-call step)."""
    import pegtutor.pilco as pilco

    try:
        from pegtutor.numerics import compiled_kernels
    except ImportError:  # a baseline from before the compiled kernels
        return
    if compiled_kernels():
        for grad in (True, False):
            pilco.rollout(gp, policy, cost, m0, S0, 2, grad=grad, var=not grad,
                          angle_dims=angle_dims, noise=False)  # fmt: skip
        try:  # and the six-call step, which the fused one gives way to (since 25 December)
            import pegtutor.pilco.fused_step as fused
        except ImportError:
            return
        steps = [k for k in ("angles_step", "plain_step") if hasattr(fused, k)]
        real = {k: getattr(fused, k) for k in steps}
        for k in steps:
            setattr(fused, k, lambda *args: None)
        try:
            pilco.rollout(gp, policy, cost, m0, S0, 2, grad=True, angle_dims=angle_dims,
                          noise=False)  # fmt: skip
        finally:
            for k in steps:
                setattr(fused, k, real[k])


def measure(case: str, repeats: int) -> dict:
    import pegtutor
    import pegtutor.pilco as pilco

    out = {"pegtutor": str(Path(pegtutor.__file__).parents[1])}
    if case == "arm":
        from bench_pilco import HORIZON, N_DATA, arm_data

        from pegtutor.arm import PegArmEnv
        from pegtutor.costs import SaturatingCost
        from pegtutor.experiments.pilco_arm import COST_WIDTHS, arm_rbf_policy

        env = PegArmEnv(horizon=HORIZON)
        X, Y = arm_data(N_DATA)
        gp = pilco.DynamicsGP(n_restarts=0, seed=0).fit(X, Y)
        m0, S0 = np.asarray(env.reset(seed=0)[0], float), 1e-4 * np.eye(4)
        cost, policy = SaturatingCost(env.target, width=COST_WIDTHS), arm_rbf_policy(0)

        def run():
            return pilco.rollout(gp, policy, cost, m0, S0, HORIZON, grad=True)

    elif case.startswith("cartpole-"):
        from pegtutor.benchmarks import cartpole_swingup

        b = cartpole_swingup()
        n_trials = int(case.split("-")[-1]) // b.horizon
        kw = {**b.pilco_kwargs, "n_random_trials": n_trials, "progress": False}
        policy = _gp_mean_policy() if "gpmean" in case else _cartpole_policy()
        agent = pilco.PILCO(b.make_env(0), policy, b.cost, b.horizon, seed=0, **kw)
        agent.run(0)
        gp = agent.fit_model()
        m0, S0 = agent.start_distribution()

        def run():
            return pilco.rollout(
                gp, agent.policy, b.cost, m0, S0, b.horizon, grad=True, angle_dims=(3,)
            )

    elif case == "iteration-arm":  # bench_pilco.py's last figure
        from bench_pilco import HORIZON, N_DATA, arm_data

        from pegtutor.arm import PegArmEnv
        from pegtutor.costs import SaturatingCost
        from pegtutor.experiments.pilco_arm import (
            COST_WIDTHS,
            MAX_DATA,
            N_PSEUDO,
            POLICY_MAX_ITER,
            arm_rbf_policy,
        )

        env = PegArmEnv(horizon=HORIZON)
        X, Y = arm_data(N_DATA)
        cost = SaturatingCost(env.target, width=COST_WIDTHS)
        agent = pilco.PILCO(
            env,
            arm_rbf_policy(0),
            cost,
            HORIZON,
            n_restarts=0,
            max_iter=POLICY_MAX_ITER,
            gp_n_restarts=0,
            progress=False,
            max_data=MAX_DATA,
            n_pseudo=N_PSEUDO,
        )
        agent.m0 = np.asarray(env.reset(seed=0)[0], float)
        agent.X, agent.Y = X, Y
        agent.trial_of = np.zeros(len(X), dtype=int)
        small = pilco.DynamicsGP(n_restarts=0, seed=0).fit(X[:40], Y[:40])
        warm_up(small, arm_rbf_policy(0), cost, agent.m0, 1e-4 * np.eye(4), HORIZON)
        t0 = time.perf_counter()
        agent.fit_model()
        info = agent.improve_policy()
        agent.run_trial()
        out.update(seconds=time.perf_counter() - t0, J=info["J"], n=N_DATA)
        out.update(evaluations=info["evaluations"])
        return out
    else:  # one iteration after five random trials
        from pegtutor.benchmarks import cartpole_swingup, pendulum_swingup

        b = pendulum_swingup() if case.endswith("pendulum") else cartpole_swingup()
        # one start of each search in both trees: the two-start defaults adopted since
        # (PENDULUM_SEARCH_RESTARTS, CARTPOLE_SEARCH_RESTARTS) would double the working tree's
        kw = {**b.pilco_kwargs, "n_random_trials": 5, "progress": False, "n_restarts": 0}

        search = {}

        def run():
            policy = b.make_policy(0) if b.name == "pendulum" else _cartpole_policy()
            agent = pilco.PILCO(b.make_env(0), policy, b.cost, b.horizon, seed=0, **kw)
            improve = agent.improve_policy

            def counted(*args, **kwargs):  # keeps the search's summary (its evaluations)
                search.update(improve(*args, **kwargs))
                return search

            agent.improve_policy = counted
            agent.run(1)
            return agent.history[-1]

        # compile the kernels (if asked for) on the model of one random trial
        policy = b.make_policy(0) if b.name == "pendulum" else _cartpole_policy()
        agent = pilco.PILCO(b.make_env(0), policy, b.cost, b.horizon, seed=0,
                            **{**kw, "n_random_trials": 1})  # fmt: skip
        agent.run(0)
        m0, S0 = agent.start_distribution()
        warm_up(agent.fit_model(), policy, b.cost, m0, S0, b.horizon, tuple(agent.angle_dims))
        t0 = time.perf_counter()
        rec = run()  # an iteration is long: timed once
        out.update(seconds=time.perf_counter() - t0, J=rec.predicted_cost, n=rec.n_data)
        out.update(evaluations=search.get("evaluations"))
        return out
    pred = run()
    out.update(seconds=_best(run, repeats), J=pred.J, dJ_norm=float(np.linalg.norm(pred.dJ)))
    return out


# -- the comparison -----------------------------------------------------------------------------
def in_process(tree: Path, case: str, repeats: int, kernels: str = "numpy") -> dict | None:
    env = {**os.environ, "PYTHONPATH": str(tree), "OMP_NUM_THREADS": "1"}
    env["OPENBLAS_NUM_THREADS"] = env["MKL_NUM_THREADS"] = "1"
    env["PEGTUTOR_KERNELS"] = kernels
    cmd = [sys.executable, str(HERE / "bench_swing_up.py"), "--worker", case]
    cmd += ["--repeats", str(repeats)]
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    if res.returncode:
        if "gpmean" in case and "GPMeanPolicy" in res.stderr:
            return None  # a baseline from before the GP-mean policy
        raise SystemExit(f"{case} on {tree} failed:\n{res.stderr[-2000:]}")
    r = json.loads(res.stdout.strip().splitlines()[-1])
    if Path(r["pegtutor"]).resolve() != tree.resolve():
        raise SystemExit(f"the process for {tree} imported pegtutor from {r['pegtutor']}")
    return r


def profile_share() -> None:
    sys.path[:0] = [str(REPO), str(HERE)]
    from bench_pilco import HORIZON, N_DATA, arm_data

    import pegtutor.pilco as pilco
    from pegtutor.arm import PegArmEnv
    from pegtutor.costs import SaturatingCost
    from pegtutor.experiments.pilco_arm import COST_WIDTHS, arm_rbf_policy

    env = PegArmEnv(horizon=HORIZON)
    X, Y = arm_data(N_DATA)
    gp = pilco.DynamicsGP(n_restarts=0, seed=0).fit(X, Y)
    m0, S0 = np.asarray(env.reset(seed=0)[0], float), 1e-4 * np.eye(4)
    cost, policy = SaturatingCost(env.target, width=COST_WIDTHS), arm_rbf_policy(0)
    prof = cProfile.Profile()
    prof.enable()
    pilco.rollout(gp, policy, cost, m0, S0, HORIZON, grad=True)
    prof.disable()
    st = pstats.Stats(prof)
    total = st.total_tt
    mm = sum(
        v[3]
        for k, v in st.stats.items()
        if k[2] == "moment_match_unchecked" and "moment_match" in k[0]
    )
    pol = sum(v[3] for k, v in st.stats.items() if k[2] == "_raw_moments" and "policies" in k[0])
    print(
        f"profile of the arm's J + dJ (working tree): moment matching {mm / total:.0%}, the "
        f"policy's moments {pol / total:.0%}, the rest (costs, chain rule) "
        f"{(total - mm - pol) / total:.0%}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default="4bb9fe4", help="git commit to compare with")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--skip-iterations", action="store_true")
    ap.add_argument("--only", nargs="+", choices=CASES, help="measure only these cases")
    ap.add_argument(
        "--rounds", type=int, default=1, help="alternate the two trees this many times (best kept)"
    )
    ap.add_argument(
        "--kernels", choices=("numpy", "compiled"), default="numpy", help="the working tree's"
    )
    ap.add_argument(
        "--baseline-kernels", choices=("numpy", "compiled"), default="numpy",
        help="the baseline's (compiled: a baseline that has the compiled kernels)",
    )  # fmt: skip
    ap.add_argument("--no-profile", action="store_true", help="leave out the profile")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        print(json.dumps(measure(a.worker, a.repeats)))
        return
    cases = [c for c in CASES if not (a.skip_iterations and c.startswith("iteration"))]
    cases = [c for c in cases if a.only is None or c in a.only]
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "baseline"
        base.mkdir()
        archive = subprocess.run(
            ["git", "-C", str(REPO), "archive", a.baseline], capture_output=True, check=True
        ).stdout
        subprocess.run(["tar", "-x", "-C", str(base)], input=archive, check=True)
        print(
            f"baseline {a.baseline} (its {a.baseline_kernels} kernels) against the working tree "
            f"{REPO} with its {a.kernels} kernels (best of {a.repeats}, {a.rounds} alternating "
            "round(s))"
        )
        print("| case | baseline s | now s | speed-up | J baseline | J now |")
        print("|---|---|---|---|---|---|")
        searches = []  # the iterations' numbers of evaluations, printed under the table
        for case in cases:
            old, new = {"seconds": np.inf}, {"seconds": np.inf}
            for _ in range(a.rounds):  # the best of each tree (this machine's speed varies)
                got = in_process(base, case, a.repeats, a.baseline_kernels)
                if got is None:
                    break
                old = min(old, got, key=lambda r: r["seconds"])
                now = in_process(REPO, case, a.repeats, a.kernels)
                new = min(new, now, key=lambda r: r["seconds"])
            if got is None:
                print(f"| {case} | n/a: {a.baseline} has no GPMeanPolicy | | | | |", flush=True)
                continue
            same = np.isclose(old["J"], new["J"], rtol=1e-9, atol=1e-12)
            if not case.startswith("iteration") and not same:
                raise SystemExit(f"{case}: J differs: {old['J']!r} vs {new['J']!r}")
            print(
                f"| {case} | {old['seconds']:.3f} | {new['seconds']:.3f} | "
                f"{old['seconds'] / new['seconds']:.2f}x | {old['J']:.6f} | {new['J']:.6f} |",
                flush=True,
            )
            if new.get("evaluations") is not None:
                searches.append(
                    f"{case}: the policy search evaluated J + dJ {new['evaluations']} times "
                    f"({old.get('evaluations')} in the baseline)"
                )
    print("\n".join(searches))
    if not a.no_profile:
        profile_share()


if __name__ == "__main__":
    main()
