"""Speed of pegtutor.gp and pegtutor.moment_matching, with baselines measured in the same run.

    python tests/benchmarks/bench_gp.py            # about a minute
    python tests/benchmarks/bench_gp.py --quick    # fewer repetitions, no n = 1000 fit
    python tests/benchmarks/bench_gp.py --accuracy # also the agreement figures (about 30 s)

Prints:

1. ``moment_match`` at n = 300, D = 6, E = 4, without and with derivatives (targets: 4 ms
   and 12 ms), against a straightforward NumPy transcription of PILCO's ``gp0`` (loops over
   output pairs, explicit inverses) as the baseline;
2. ``GaussianProcess.fit`` on those data against scikit-learn's ``GaussianProcessRegressor``
   (one regressor per output, the same kernel, the same starts), time and log evidence;
3. how both grow with n = 100, 300, 1000;
4. with ``--accuracy``: agreement with scikit-learn at fixed hyperparameters, of the evidence
   gradient and of every moment-matching derivative with finite differences, and of the
   moments with 10^6 Monte Carlo draws (as z-scores) and with quadrature in 1-D.

Times are medians of repeated runs; the machine is shared, so absolute numbers are noisy and
the ratios are what to read.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, WhiteKernel
from sklearn.gaussian_process.kernels import ConstantKernel as C
from threadpoolctl import threadpool_limits

from pegtutor.gp import GaussianProcess
from pegtutor.moment_matching import moment_match


def data(n, D=6, E=4, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((n, D))
    Y = np.sin(X @ rng.standard_normal((D, E)) / np.sqrt(D)) + 0.05 * rng.standard_normal((n, E))
    return X, Y


def input_gaussian(D=6, seed=1):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((D, D))
    return 0.2 * rng.standard_normal(D), 0.1 * A @ A.T / D


def median_ms(fn, repeats, best=None):
    """Median wall time of ``fn`` in ms; the fastest run is appended to ``best`` if given."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    if best is not None:
        best.append(1e3 * min(times))
    return 1e3 * float(np.median(times))


def gp0_transcription(gp, m, S):
    """Baseline: PILCO's gp0 written line by line in NumPy (no derivatives, latent f)."""
    X, beta = gp.X_, gp.beta_.T  # beta (n, E)
    n, D = X.shape
    E = beta.shape[1]
    ell = gp.lengthscales
    inp = X - m
    M = np.zeros(E)
    V = np.zeros((D, E))
    k = np.zeros((n, E))
    for i in range(E):
        iL = np.diag(1.0 / ell[i])
        inn = inp @ iL
        B = iL @ S @ iL + np.eye(D)
        t = np.linalg.solve(B.T, inn.T).T
        lvec = np.exp(-np.sum(inn * t, 1) / 2)
        lb = lvec * beta[:, i]
        tL = t @ iL
        c = gp.signal_var[i] / np.sqrt(np.linalg.det(B))
        M[i] = lb.sum() * c
        V[:, i] = tL.T @ lb * c
        k[:, i] = np.log(gp.signal_var[i]) - np.sum(inn * inn, 1) / 2
    Sout = np.zeros((E, E))
    iK = np.stack([np.linalg.inv(La @ La.T) for La in gp.L_])
    for i in range(E):
        ii = inp / ell[i] ** 2
        for j in range(i + 1):
            R = S @ np.diag(1 / ell[i] ** 2 + 1 / ell[j] ** 2) + np.eye(D)
            t = 1 / np.sqrt(np.linalg.det(R))
            ij = inp / ell[j] ** 2
            Q = np.linalg.solve(R, S) / 2
            a, b = ii, -ij
            maha = (
                np.sum((a @ Q) * a, 1)[:, None]
                + np.sum((b @ Q) * b, 1)[None, :]
                - 2 * (a @ Q) @ b.T
            )
            L = np.exp(k[:, i][:, None] + k[:, j][None, :] + maha)
            if i == j:
                Sout[i, i] = t * (beta[:, i] @ L @ beta[:, i] - np.sum(iK[i] * L))
            else:
                Sout[i, j] = Sout[j, i] = beta[:, i] @ L @ beta[:, j] * t
        Sout[i, i] += gp.signal_var[i]
    Sout -= np.outer(M, M)
    return M, Sout, S @ V


def sklearn_fit(X, Y, restarts, seed=0):
    lml = []
    for a in range(Y.shape[1]):
        kernel = C(float((Y[:, a] ** 2).mean())) * RBF(X.std(0)) + WhiteKernel(
            float((Y[:, a] ** 2).mean()) / 100
        )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            reg = GaussianProcessRegressor(
                kernel, alpha=0.0, n_restarts_optimizer=restarts, random_state=seed
            ).fit(X, Y[:, a])
        lml.append(reg.log_marginal_likelihood_value_)
    return np.array(lml)


def time_fit(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def accuracy() -> None:
    from scipy.integrate import quad

    from pegtutor.gp import log_evidence

    print("\n== accuracy ==")
    rng = np.random.default_rng(0)
    n, D, E = 40, 3, 2
    X = rng.uniform(-2, 2, (n, D))
    Y = np.sin(X @ rng.standard_normal((D, E))) + 0.1 * rng.standard_normal((n, E))
    Xs = rng.uniform(-2.5, 2.5, (25, D))
    ell = np.array([[0.7, 1.3, 2.0], [1.1, 0.4, 0.9]])
    sf, sn = np.array([1.5, 0.6]), np.array([0.02, 0.1])
    gp = GaussianProcess().set_data(X, Y)
    gp.lengthscales, gp.signal_var, gp.noise_var = ell, sf, sn
    mean, var = gp.predict(Xs)
    lml = gp.log_marginal_likelihood(per_output=True)
    err = [0.0, 0.0, 0.0]
    for a in range(E):
        kernel = C(sf[a], "fixed") * RBF(ell[a], "fixed") + WhiteKernel(sn[a], "fixed")
        sk = GaussianProcessRegressor(kernel, alpha=0.0, optimizer=None).fit(X, Y[:, a])
        m_sk, s_sk = sk.predict(Xs, return_std=True)
        err = [
            max(err[0], np.abs(mean[:, a] - m_sk).max()),
            max(err[1], np.abs(var[:, a] - s_sk**2).max()),
            max(err[2], abs(lml[a] - sk.log_marginal_likelihood_value_)),
        ]
    print(f"  vs scikit-learn: mean {err[0]:.1e}, variance {err[1]:.1e}, log evidence {err[2]:.1e}")

    theta = np.log(np.r_[0.7, 1.3, 2.0, 1.5, 0.05])

    def ev(t):
        return log_evidence(X, Y[:, 0], np.exp(t[:3]), np.exp(t[3]), np.exp(t[4]), grad=True)

    g = ev(theta)[1]
    num = np.array([(ev(theta + 1e-5 * e)[0] - ev(theta - 1e-5 * e)[0]) / 2e-5 for e in np.eye(5)])
    print(
        f"  evidence gradient vs finite differences: max relative error {np.max(np.abs(g - num) / np.abs(num)):.1e}"
    )

    # moment matching: a GP with D = 3, E = 3
    n, D, E = 30, 3, 3
    X = rng.uniform(-2, 2, (n, D))
    Y = np.sin(X @ rng.standard_normal((D, E))) + 0.05 * rng.standard_normal((n, E))
    gp = GaussianProcess().set_data(X, Y)
    gp.lengthscales = rng.uniform(0.6, 2.0, (E, D))
    gp.signal_var = rng.uniform(0.3, 1.5, E)
    gp.noise_var = rng.uniform(0.005, 0.05, E)
    A = rng.standard_normal((D, D))
    m, S = 0.3 * rng.standard_normal(D), 0.5 * A @ A.T / D
    mm = moment_match(gp, m, S, grad=True)
    h = 1e-6
    for name in ("mean", "cov", "cross"):
        attr = "cross_cov" if name == "cross" else name
        f = lambda m_, S_, a=attr: getattr(moment_match(gp, m_, S_), a)  # noqa: E731
        dm = np.stack([(f(m + h * e, S) - f(m - h * e, S)) / (2 * h) for e in np.eye(D)], -1)
        dS = np.zeros(getattr(mm, f"d{name}_dS").shape)
        for i in range(D):
            for j in range(D):
                Eij = np.zeros((D, D))
                Eij[i, j] += 0.5
                Eij[j, i] += 0.5
                dS[..., i, j] = (f(m, S + h * Eij) - f(m, S - h * Eij)) / (2 * h)
        r_m = np.abs(getattr(mm, f"d{name}_dm") - dm).max() / np.abs(dm).max()
        r_S = np.abs(getattr(mm, f"d{name}_dS") - dS).max() / np.abs(dS).max()
        print(
            f"  d{name}/dm, d{name}/dS vs finite differences: relative error {r_m:.1e}, {r_S:.1e}"
        )

    N = 10**6
    x = m + rng.standard_normal((N, D)) @ np.linalg.cholesky(S).T
    mu, v = np.empty((N, E)), np.empty((N, E))
    for k in range(0, N, 200_000):
        mu[k : k + 200_000], v[k : k + 200_000] = gp.predict(x[k : k + 200_000])
    dmu, dx = mu - mu.mean(0), x - x.mean(0)
    z_mean = (mm.mean - mu.mean(0)) / (mu.std(0) / np.sqrt(N))
    terms = dmu[:, :, None] * dmu[:, None, :] + np.eye(E) * v[:, :, None]
    z_cov = (mm.cov - terms.mean(0)) / (terms.std(0) / np.sqrt(N))
    terms = dx[:, :, None] * dmu[:, None, :]
    z_cross = (mm.cross_cov - terms.mean(0)) / (terms.std(0) / np.sqrt(N))
    print(
        f"  vs Monte Carlo (10^6 draws, D = 3, E = 3): max |z| mean {np.abs(z_mean).max():.2f}, "
        f"cov {np.abs(z_cov).max():.2f}, cross-cov {np.abs(z_cross).max():.2f}"
    )

    gp1 = GaussianProcess().set_data(X[:12, :1], Y[:12, :2])
    gp1.lengthscales, gp1.signal_var, gp1.noise_var = [[0.8], [1.3]], [1.0, 0.5], [0.01, 0.02]
    m1, s2 = 0.4, 0.5
    mm1 = moment_match(gp1, [m1], [[s2]])

    def integral(fn):
        dens = lambda t: np.exp(-0.5 * (t - m1) ** 2 / s2) / np.sqrt(2 * np.pi * s2)  # noqa: E731
        sd = np.sqrt(s2)
        return quad(
            lambda t: fn(t) * dens(t),
            m1 - 12 * sd,
            m1 + 12 * sd,
            epsabs=1e-13,
            epsrel=1e-13,
            limit=200,
        )[0]

    pm = lambda t: gp1.predict([[t]])  # noqa: E731
    mean1 = np.array([integral(lambda t, a=a: pm(t)[0][0, a]) for a in range(2)])
    cov1 = np.array(
        [
            [
                integral(
                    lambda t, a=a, b=b: pm(t)[0][0, a] * pm(t)[0][0, b] + (a == b) * pm(t)[1][0, a]
                )
                for b in range(2)
            ]
            for a in range(2)
        ]
    ) - np.outer(mean1, mean1)
    cross1 = np.array([integral(lambda t, a=a: (t - m1) * pm(t)[0][0, a]) for a in range(2)])
    e1 = max(
        np.abs(mm1.mean - mean1).max(),
        np.abs(mm1.cov - cov1).max(),
        np.abs(mm1.cross_cov[0] - cross1).max(),
    )
    print(f"  1-D vs quadrature: largest difference {e1:.1e}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--accuracy", action="store_true")
    args = parser.parse_args()
    reps = 30 if args.quick else 200

    print("== moment_match, n = 300, D = 6, E = 4 ==")
    X, Y = data(300)
    gp = GaussianProcess(n_restarts=1, seed=0).fit(X, Y)
    m, S = input_gaussian()
    ref = moment_match(gp, m, S, noise=False)
    M, Sout, Cxy = gp0_transcription(gp, m, S)
    err = max(
        np.abs(ref.mean - M).max(), np.abs(ref.cov - Sout).max(), np.abs(ref.cross_cov - Cxy).max()
    )
    fastest = []
    t_plain = median_ms(lambda: moment_match(gp, m, S), reps, fastest)
    t_grad = median_ms(lambda: moment_match(gp, m, S, grad=True), reps, fastest)
    with threadpool_limits(1, "blas"):
        t_base = median_ms(lambda: gp0_transcription(gp, m, S), reps, fastest)
    print(
        f"  gp0 transcription (baseline, 1 BLAS thread): {t_base:7.2f} ms   (agrees to {err:.1e})"
    )
    print(
        f"  moment_match                : {t_plain:7.2f} ms   target <= 4 ms   ({t_base / t_plain:.1f}x faster)"
    )
    print(
        f"  moment_match(grad=True)     : {t_grad:7.2f} ms   target <= 12 ms  ({t_grad / t_plain:.1f}x the plain call)"
    )
    print(
        f"  fastest runs (less sensitive to a busy machine): plain {fastest[0]:.2f} ms, "
        f"grad {fastest[1]:.2f} ms, gp0 transcription {fastest[2]:.2f} ms"
    )

    print("\n== fit, n = 300, D = 6, E = 4 (same kernel, same data-scaled first start) ==")
    for restarts in (0, 2):
        t_ours, ours = time_fit(lambda r=restarts: GaussianProcess(n_restarts=r, seed=0).fit(X, Y))
        lml_ours = ours.log_marginal_likelihood(per_output=True)
        t_sk, lml_sk = time_fit(lambda r=restarts: sklearn_fit(X, Y, r))
        with threadpool_limits(1, "blas"):
            t_sk1, lml_sk1 = time_fit(lambda r=restarts: sklearn_fit(X, Y, r))
        best_sk = min(t_sk, t_sk1)
        print(f"  restarts = {restarts}:")
        print(
            f"    pegtutor fit : {t_ours:6.2f} s   log evidence {np.round(lml_ours, 3)}  sum {lml_ours.sum():.3f}"
        )
        print(
            f"    scikit-learn : {t_sk:6.2f} s (default threads), {t_sk1:6.2f} s (1 thread)   "
            f"sum {lml_sk.sum():.3f}"
        )
        print(
            f"    speed-up vs scikit-learn's faster setting: {best_sk / t_ours:.1f}x;  "
            f"evidence difference (ours - sklearn) per output: {np.round(lml_ours - lml_sk1, 4)}"
        )

    print("\n== growth with n (D = 6, E = 4) ==")
    print(
        f"  {'n':>5} {'mm (ms)':>9} {'mm+grad (ms)':>13} {'fit, 0 restarts (s)':>20} {'sklearn fit (s)':>16}"
    )
    for n in (100, 300, 1000):
        Xn, Yn = data(n)
        t_fit, g = time_fit(lambda Xn=Xn, Yn=Yn: GaussianProcess(n_restarts=0, seed=0).fit(Xn, Yn))
        r = max(10, reps // (n // 100))
        tp = median_ms(lambda g=g: moment_match(g, m, S), r)
        tg = median_ms(lambda g=g: moment_match(g, m, S, grad=True), r)
        if n < 1000 or not args.quick:
            with threadpool_limits(1, "blas"):
                t_sk, _ = time_fit(lambda Xn=Xn, Yn=Yn: sklearn_fit(Xn, Yn, 0))
            sk = f"{t_sk:16.2f}"
        else:
            sk = f"{'(skipped)':>16}"
        print(f"  {n:5d} {tp:9.2f} {tg:13.2f} {t_fit:20.2f} {sk}")
    if args.accuracy:
        accuracy()


if __name__ == "__main__":
    main()
