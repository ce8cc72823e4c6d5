"""Speed of one moment matching with derivatives, now against a baseline commit, in one run.

    python tests/benchmarks/bench_moment_matching.py [--baseline REF] [--repeats 30] [--rounds 3]

The two sizes PILCO's models have: the cart-pole's GP on 10 random trials (n = 400, D = 6,
E = 4, as ``bench_swing_up.py``'s ``cartpole-400``: the benchmark's FITC model, 300
pseudo-inputs) and the arm's on 300 transitions (n = 300,
D = 6, E = 4, ``bench_pilco.py``'s data), each at an input Gaussian like those of a rollout
(the mean a data point, the covariance 5 % of the data's).  Three codes, each in a fresh
process: ``REF`` (``git archive``; default ``7f1bc35``, the code before the compiled kernels),
the working tree with the NumPy path (``PEGTUTOR_KERNELS=numpy``, the course's reading)
and the working tree's compiled path, alternating ``--rounds`` times.  A process times
``moment_match(gp, m, S, grad=True)`` ``--repeats`` times after one warm call (the compiled
path's first call also compiles or loads its cache) and reports the median and the best; the
table keeps each code's best median over the rounds.  Every process also prints its mean,
covariance and d cov / dS; the table gives the compiled path's largest difference from the
baseline's relative to the size of the terms the covariance is a difference of
(:func:`term_scale`: 3e8 on the arm's model, whose signal-to-noise ratio reaches 500, 5e9 on the
cart-pole's FITC one; their rounding, which either code carries, is what the two can differ
by), and the script stops above 1e-15.

Moment matching runs with as many threads as the machine has cores in all three (its pairs of
outputs are shared among them), BLAS at one.  On a shared machine the absolute times move with
the load; the ratios, measured seconds apart, are the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
CASES = ("cartpole-400", "arm-300")


def model(case: str):
    """The GP and an input Gaussian of the case (built the same way in every tree)."""
    import pegtutor.pilco as pilco

    if case == "arm-300":
        sys.path.insert(0, str(HERE))
        from bench_pilco import arm_data

        X, Y = arm_data(300)
        gp = pilco.DynamicsGP(n_restarts=0, seed=0).fit(X, Y)
    else:
        from pegtutor.benchmarks import cartpole_swingup

        b = cartpole_swingup()
        kw = {**b.pilco_kwargs, "n_random_trials": 10, "progress": False}
        rng = np.random.default_rng(0)
        from pegtutor.policies import RBFPolicy

        C = rng.normal(0, 1, (10, 5))
        policy = RBFPolicy(C, 0.1 * rng.standard_normal((10, 1)), [1.0] * 5, 10.0)
        agent = pilco.PILCO(b.make_env(0), policy, b.cost, b.horizon, seed=0, **kw)
        agent.run(0)
        gp = agent.fit_model()
    X = gp.X_
    return gp, X[len(X) // 2].copy(), 0.05 * np.cov(X.T)


def term_scale(gp) -> float:
    """How large the terms are that the covariance is a difference of (as in
    ``tests/test_mm_kernels.py``): alpha_a^2 alpha_b^2 (|beta_a|_1 |beta_b|_1 + delta_ab
    |Kinv_a|_1), at most."""
    sf, B = gp.signal_var, np.abs(gp.beta_).sum(1)
    K = np.abs(gp.Kinv_).sum((1, 2))
    return float(np.max(np.outer(sf, sf) * (np.outer(B, B) + np.diag(K))))


def basis(gp) -> int:
    """The points the moments sum over: the data, or a sparse GP's pseudo-inputs."""
    return int(getattr(gp, "Xu_", gp.X_).shape[0])


def measure(case: str, repeats: int) -> dict:
    import pegtutor
    from pegtutor.moment_matching import moment_match

    gp, m, S = model(case)
    mm = moment_match(gp, m, S, grad=True)  # warm (and compile or load the kernels)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        moment_match(gp, m, S, grad=True)
        times.append(time.perf_counter() - t0)
    return {
        "pegtutor": str(Path(pegtutor.__file__).parents[1]),
        "n": basis(gp),
        "median": float(np.median(times)),
        "best": float(np.min(times)),
        "values": [mm.mean.tolist(), mm.cov.ravel().tolist(), mm.dcov_dS.ravel().tolist()],
        "terms": term_scale(gp),
    }


def run(tree: Path, case: str, repeats: int, path: str | None) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree), "OMP_NUM_THREADS": "1"}
    env["OPENBLAS_NUM_THREADS"] = env["MKL_NUM_THREADS"] = "1"
    env.pop("PEGTUTOR_KERNELS", None)
    if path is not None:
        env["PEGTUTOR_KERNELS"] = path
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", case]
    res = subprocess.run(
        [*cmd, "--repeats", str(repeats)], env=env, capture_output=True, text=True, check=False
    )
    if res.returncode:
        raise SystemExit(f"{case} on {tree} ({path}) failed:\n{res.stderr[-2000:]}")
    r = json.loads(res.stdout.strip().splitlines()[-1])
    if Path(r["pegtutor"]).resolve() != tree.resolve():
        raise SystemExit(f"the process for {tree} imported pegtutor from {r['pegtutor']}")
    return r


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default="7f1bc35", help="git commit to compare with")
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        print(json.dumps(measure(a.worker, a.repeats)))
        return
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "baseline"
        base.mkdir()
        archive = subprocess.run(
            ["git", "-C", str(REPO), "archive", a.baseline], capture_output=True, check=True
        ).stdout
        subprocess.run(["tar", "-x", "-C", str(base)], input=archive, check=True)
        codes = {"baseline": (base, None), "numpy": (REPO, "numpy"), "compiled": (REPO, "compiled")}
        print(
            f"moment_match(grad=True): baseline {a.baseline} against the working tree {REPO} "
            f"(median of {a.repeats} calls, best of {a.rounds} alternating rounds; ms)"
        )
        print(
            "| case | n | baseline | NumPy path | compiled | speed-up | largest difference / terms |"
        )
        print("|---|---|---|---|---|---|---|")
        for case in CASES:
            got: dict[str, list[dict]] = {k: [] for k in codes}
            for _ in range(a.rounds):
                for name, (tree, path) in codes.items():
                    got[name].append(run(tree, case, a.repeats, path))
            ref = [np.asarray(v) for v in got["baseline"][0]["values"]]
            terms = got["baseline"][0]["terms"]
            worst = 0.0  # the compiled path's largest difference, relative to the terms' size
            for name in codes:
                for u, v in zip(ref, got[name][0]["values"], strict=True):
                    diff = np.abs(np.asarray(v) - u).max() / terms
                    if diff > 1e-15:
                        raise SystemExit(f"{case}: the {name} moments differ from the baseline's")
                    worst = max(worst, diff) if name == "compiled" else worst
            med = {k: min(r["median"] for r in rs) for k, rs in got.items()}
            print(
                f"| {case} | {got['compiled'][0]['n']} | {1e3 * med['baseline']:.2f} | "
                f"{1e3 * med['numpy']:.2f} | {1e3 * med['compiled']:.2f} | "
                f"{med['baseline'] / med['compiled']:.2f}x | {worst:.0e} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
