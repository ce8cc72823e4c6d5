"""pegtutor beside pilco-matlab under GNU Octave, in one run: moment matching and a cart-pole
iteration.

    PILCO_MATLAB=/path/to/pilco-matlab python tests/benchmarks/bench_octave.py
        [--repeats 20] [--rounds 2] [--skip-iteration]

Needs ``octave-cli`` (Debian: ``apt-get install octave``) and a copy of the public
UCL-SML/pilco-matlab tree (not part of the course; nothing of it is copied here).

1. **Moment matching with derivatives**: pilco-matlab's ``gp0d`` (the full GP's prediction at
   an uncertain input, with every derivative; its predicted covariance leaves out the noise)
   against :func:`pegtutor.moment_matching.moment_match` with ``noise=False, grad=True``, on
   the same GP (data and hyperparameters written to text files) at the same input Gaussian:
   the cart-pole's 10 random trials (n = 400; a full GP here, since ``gp0d`` is the full GP's
   code) and the arm's 300 transitions (``bench_pilco.py``'s data), D = 6 inputs, E = 4
   outputs.  Before any time is printed, the two codes' mean, covariance and input-output
   covariance must agree: the mean and the cross-covariance to 1e-9 of their largest entry
   (the two codes solve for the weights beta = (K + sigma^2 I)^-1 y each their own way, and
   on the arm's model, with a signal-to-noise ratio up to 500, the weights' rounding reaches
   1e-11 of the mean), the covariance to 1e-15 of the size of the terms it is a difference
   of (``bench_moment_matching.term_scale``).  The same mathematics, computed
   independently.  ``gp0d`` keeps the Gram matrix's inverse between calls; so does pegtutor's
   fitted GP, so both times are of the prediction alone (the median of ``--repeats`` warm
   calls, the best of ``--rounds`` alternating rounds).
2. **One learned cart-pole iteration at 40 points** (model fit, policy search of 150 line
   searches, the trial), after one random trial: ``tests/benchmarks/pilco_matlab/run_cartpole.m``
   (pilco-matlab's functions with ``settings_cp.m``'s settings, its own random draws) against
   ``PILCO`` with ``cartpole_swingup(n_restarts=0)``'s settings, the original's one start
   (the median of three runs of ours around one of Octave's, which takes minutes); then ours
   with the benchmark's two starts (``CARTPOLE_SEARCH_RESTARTS``), on two seeds.

Every process runs on one thread (BLAS, and pegtutor's sharing of the output pairs among
threads, ``PEGTUTOR_THREADS=1``), as Octave does.  The ratios, measured minutes apart on one
machine, are the figures (issue 39).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
CASES = ("cartpole-400", "arm-300")
# one thread everywhere: BLAS in both codes, and pegtutor's own sharing of the output pairs
# (pegtutor.parallel.thread_map), which Octave's gp0d has no counterpart of
ONE_THREAD = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "PEGTUTOR_THREADS": "1",
}

_GP0D = r"""
more off; warning('off', 'all');
addpath(genpath('{pilco}'));
gpmodel.inputs = load('{d}/X.txt'); gpmodel.targets = load('{d}/Y.txt');
gpmodel.hyp = load('{d}/hyp.txt'); m = load('{d}/m.txt'); s = load('{d}/S.txt');
[M, S, V, dMdm, dSdm, dVdm, dMds, dSds, dVds] = gp0d(gpmodel, m, s);  % warm: K^-1 cached
t = zeros({repeats}, 1);
for k = 1:{repeats}
  t0 = tic; [M, S, V, dMdm, dSdm, dVdm, dMds, dSds, dVds] = gp0d(gpmodel, m, s); t(k) = toc(t0);
end
C = s * V;  % V is inv(s) times the input-output covariance
printf('median %.17g\n', median(t));
printf('M'); printf(' %.17g', M); printf('\n');
printf('S'); printf(' %.17g', S); printf('\n');
printf('C'); printf(' %.17g', C); printf('\n');
"""


# -- moment matching ----------------------------------------------------------------------------
def full_gp(case: str):
    """A full GP of the case, its hyperparameters fitted once, and an input Gaussian like a
    rollout's (the mean a data point, the covariance 5 % of the data's)."""
    import pegtutor.pilco as pilco

    if case == "arm-300":
        sys.path.insert(0, str(HERE))
        from bench_pilco import arm_data

        X, Y = arm_data(300)
    else:
        from pegtutor.benchmarks import cartpole_swingup
        from pegtutor.policies import RBFPolicy

        b = cartpole_swingup(n_restarts=0)
        kw = {**b.pilco_kwargs, "n_random_trials": 10, "progress": False}
        rng = np.random.default_rng(0)
        policy = RBFPolicy(rng.normal(0, 1, (10, 5)), 0.1 * rng.standard_normal((10, 1)),
                           [1.0] * 5, 10.0)  # fmt: skip
        agent = pilco.PILCO(b.make_env(0), policy, b.cost, b.horizon, seed=0, **kw)
        agent.run(0)
        X, Y = agent.X, agent.Y
    gp = pilco.DynamicsGP(n_restarts=0, seed=0).fit(X, Y)
    return gp, X[len(X) // 2].copy(), 0.05 * np.cov(X.T)


def python_times(case: str, repeats: int, path: str) -> dict:
    """pegtutor's moment matching on the case in this process (``path``: numpy or compiled)."""
    from pegtutor.moment_matching import moment_match

    gp, m, S = full_gp(case)
    os.environ["PEGTUTOR_KERNELS"] = path
    mm = moment_match(gp, m, S, noise=False, grad=True)  # warm (and compile)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        moment_match(gp, m, S, noise=False, grad=True)
        times.append(time.perf_counter() - t0)
    return {
        "median": float(np.median(times)),
        "M": mm.mean.tolist(),
        "S": mm.cov.ravel().tolist(),
        "C": mm.cross_cov.ravel().tolist(),
    }


def octave_times(case: str, repeats: int, pilco_dir: str, work: Path) -> dict:
    """pilco-matlab's gp0d on the same GP and Gaussian, in a fresh octave-cli."""
    gp, m, S = full_gp(case)
    hyp = np.vstack(
        [np.log(gp.lengthscales).T, 0.5 * np.log(gp.signal_var), 0.5 * np.log(gp.noise_var)]
    )  # (D + 2, E): log l, log sigma_f, log sigma_n, as gp0d reads them
    for name, a in {"X": gp.X_, "Y": gp.Y_, "hyp": hyp, "m": m[:, None], "S": S}.items():
        np.savetxt(work / f"{name}.txt", np.atleast_2d(a), fmt="%.17g")
    script = work / "gp0d_time.m"
    script.write_text(_GP0D.format(pilco=pilco_dir, d=work, repeats=repeats))
    res = subprocess.run(
        ["octave-cli", "--no-gui", "-q", str(script)],
        env={**os.environ, **ONE_THREAD},
        capture_output=True,
        text=True,
        check=False,
    )
    if res.returncode:
        raise SystemExit(f"gp0d under Octave failed:\n{res.stderr[-2000:]}")
    out = {}
    for line in res.stdout.splitlines():
        key, *vals = line.split()
        out[key] = float(vals[0]) if key == "median" else [float(v) for v in vals]
    E, D = len(out["M"]), m.size
    # Octave prints column-major: S (E, E) is symmetric; C = s V is (D, E)
    out["C"] = np.asarray(out["C"]).reshape(E, D).T.ravel().tolist()
    return out


def in_worker(args: list[str]) -> dict:
    env = {**os.environ, **ONE_THREAD, "PYTHONPATH": str(REPO)}
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", *args]
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    if res.returncode:
        raise SystemExit(f"{' '.join(args)} failed:\n{res.stderr[-2000:]}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def compare_moment_matching(repeats: int, rounds: int, pilco_dir: str) -> None:
    print(
        f"moment matching with derivatives, pegtutor against pilco-matlab's gp0d under Octave "
        f"(median of {repeats} warm calls, best of {rounds} alternating rounds; ms, one thread)"
    )
    print("| case | n | gp0d (Octave) | pegtutor NumPy | pegtutor compiled | Octave / NumPy | "
          "Octave / compiled | largest difference / its scale |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    for case in CASES:
        got = {"octave": [], "numpy": [], "compiled": []}
        got["terms"] = in_worker(["terms", case])["terms"]
        for _ in range(rounds):
            with tempfile.TemporaryDirectory() as tmp:
                got["octave"].append(octave_times(case, repeats, pilco_dir, Path(tmp)))
            for path in ("numpy", "compiled"):
                got[path].append(in_worker(["mm", case, str(repeats), path]))
        ref = got["octave"][0]
        # the covariance is a difference of terms as large as ``term_scale`` (3e8 on the arm's
        # model, whose signal-to-noise ratio reaches 500): both codes' rounding is of that size
        scale = {"M": np.abs(ref["M"]).max(), "C": np.abs(ref["C"]).max(), "S": got["terms"]}
        tol = {"M": 1e-9, "C": 1e-9, "S": 1e-15}
        worst = 0.0
        for name in ("numpy", "compiled"):
            for key in ("M", "S", "C"):
                a, b = np.asarray(ref[key]), np.asarray(got[name][0][key])
                diff = float(np.abs(a - b).max() / scale[key])
                if diff > tol[key]:
                    raise SystemExit(f"{case}: pegtutor's {name} {key} differs from gp0d's: {diff}")
                worst = max(worst, diff)
        med = {k: min(r["median"] for r in got[k]) for k in ("octave", "numpy", "compiled")}
        n = 400 if case.startswith("cartpole") else 300
        print(
            f"| {case} | {n} | {1e3 * med['octave']:.1f} | {1e3 * med['numpy']:.2f} | "
            f"{1e3 * med['compiled']:.2f} | {med['octave'] / med['numpy']:.1f}x | "
            f"{med['octave'] / med['compiled']:.1f}x | {worst:.0e} |",
            flush=True,
        )


# -- one cart-pole iteration ----------------------------------------------------------------------
def python_iteration(seed: int, n_restarts: int = 0, kernels: str = "numpy") -> dict:
    """One learned cart-pole iteration at 40 points (the benchmark's settings, with
    ``n_restarts`` extra starts of the search: 0 is the original's one), on the NumPy or the
    compiled kernels (compiled before the clock starts, by one short rollout each way)."""
    import pegtutor.pilco as pilco
    from pegtutor.benchmarks import cartpole_swingup

    os.environ["PEGTUTOR_KERNELS"] = kernels
    b = cartpole_swingup(n_restarts=n_restarts)
    kw = {**b.pilco_kwargs, "progress": False}
    agent = pilco.PILCO(b.make_env(seed), b.make_policy(seed), b.cost, b.horizon, seed=seed, **kw)
    agent.run(0)  # the random trial: 40 points
    if kernels == "compiled":
        m0, S0 = agent.start_distribution()
        for grad in (True, False):
            pilco.rollout(agent.fit_model(), agent.policy, b.cost, m0, S0, 2, grad=grad,
                          var=not grad, angle_dims=(3,), noise=False)  # fmt: skip
    t0 = time.perf_counter()
    agent.run(1)
    return {"seconds": time.perf_counter() - t0, "n": int(agent.history[-1].n_data)}


def octave_iteration(seed: int, pilco_dir: str) -> float:
    """One learned iteration of run_cartpole.m (pilco-matlab's functions) at 40 points."""
    with tempfile.TemporaryDirectory() as tmp:
        # pilco-matlab's propagate*.m use the variable `do`, a keyword in Octave: a renamed copy
        tree = Path(tmp) / "pilco"
        shutil.copytree(pilco_dir, tree)
        for f in ("propagate.m", "propagated.m"):
            p = tree / "base" / f
            p.write_text(re.sub(r"\bdo\b", "dox", p.read_text()))
        code = (
            f"addpath(genpath('{tree}')); addpath('{HERE / 'pilco_matlab'}'); "
            f"run_cartpole({seed}, 1, '{tmp}/cp.txt')"
        )
        res = subprocess.run(
            ["octave-cli", "--no-gui", "-q", "--eval", f"more off; warning('off', 'all'); {code}"],
            env={**os.environ, **ONE_THREAD},
            capture_output=True,
            text=True,
            check=False,
        )
    found = re.findall(r"trial 1: .*?, ([0-9.]+) s$", res.stdout, flags=re.M)
    if res.returncode or not found:
        raise SystemExit(f"run_cartpole.m under Octave failed:\n{res.stdout[-1000:]}"
                         f"{res.stderr[-2000:]}")  # fmt: skip
    return float(found[0])


def compare_iteration(pilco_dir: str) -> None:
    ours = [in_worker(["iteration", "0"])]
    t0 = time.perf_counter()
    theirs = octave_iteration(1, pilco_dir)
    wall = time.perf_counter() - t0
    ours += [in_worker(["iteration", "0"]), in_worker(["iteration", "1"])]
    med = float(np.median([r["seconds"] for r in ours]))
    each = ", ".join(f"{r['seconds']:.1f}" for r in ours)
    print(
        f"one learned cart-pole iteration at {ours[0]['n']} points: pilco-matlab under Octave "
        f"{theirs:.0f} s (its process {wall:.0f} s with start-up), pegtutor {med:.1f} s "
        f"(median of {each}): {theirs / med:.1f}x"
    )
    two = [in_worker(["iteration", str(s), "1"])["seconds"] for s in (0, 1)]
    print(
        "the same iteration with the benchmark's two starts of the search "
        f"(CARTPOLE_SEARCH_RESTARTS = 1), seeds 0 and 1: {two[0]:.1f} s, {two[1]:.1f} s"
    )
    fast = [in_worker(["iteration", "0", "0", "compiled"]) for _ in range(3)]
    med_c = float(np.median([r["seconds"] for r in fast]))
    each = ", ".join(f"{r['seconds']:.1f}" for r in fast)
    print(
        f"on the compiled kernels (PEGTUTOR_KERNELS=compiled), one start: {med_c:.1f} s "
        f"(median of {each}): {theirs / med_c:.1f}x pilco-matlab's, {med / med_c:.1f}x the "
        "NumPy kernels'"
    )
    two = [in_worker(["iteration", str(s), "1", "compiled"])["seconds"] for s in (0, 1)]
    print(f"  with two starts, seeds 0 and 1: {two[0]:.1f} s, {two[1]:.1f} s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--skip-iteration", action="store_true")
    ap.add_argument("--worker", nargs="+", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        kind, *rest = a.worker
        if kind == "mm":
            print(json.dumps(python_times(rest[0], int(rest[1]), rest[2])))
        elif kind == "terms":
            from bench_moment_matching import term_scale

            print(json.dumps({"terms": term_scale(full_gp(rest[0])[0])}))
        else:
            seed, *more = rest
            n_restarts = int(more[0]) if more else 0
            kernels = more[1] if len(more) > 1 else "numpy"
            print(json.dumps(python_iteration(int(seed), n_restarts, kernels)))
        return
    pilco_dir = os.environ.get("PILCO_MATLAB")
    if not pilco_dir or not (Path(pilco_dir) / "gp" / "gp0d.m").is_file():
        raise SystemExit("set PILCO_MATLAB to a copy of the pilco-matlab tree (gp/gp0d.m in it)")
    if shutil.which("octave-cli") is None:
        raise SystemExit("octave-cli is not installed (Debian: apt-get install octave)")
    compare_moment_matching(a.repeats, a.rounds, str(Path(pilco_dir).resolve()))
    if not a.skip_iteration:
        compare_iteration(str(Path(pilco_dir).resolve()))


if __name__ == "__main__":
    main()
