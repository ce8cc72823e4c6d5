"""Checkers for the exercises of ``07_moment_matching.ipynb``."""

from __future__ import annotations

import numpy as np

from pegtutor.exercises import exercise


@exercise(
    "07.q-value",
    hint="q_i = sigma_f^2 / sqrt(s^2 / l^2 + 1) exp(-1/2 (x_i - m)^2 / (s^2 + l^2)) in one "
    "dimension (Eq 3-16).",
    kind="compute",
)
def _q_value(answer: object) -> tuple[bool, str]:
    # sigma_f^2 = 1, l^2 = 1, s^2 = 3, x_i - m = 2: 1/2 exp(-1/2)
    right = 1.0 / np.sqrt(3.0 / 1.0 + 1.0) * np.exp(-0.5 * 4.0 / (3.0 + 1.0))
    value = float(answer)
    if abs(value - right) < 1e-4:
        return True, f"q = {right:.4f}: the input's spread widens the kernel to s^2 + l^2."
    if abs(value - np.exp(-0.5 * 4.0)) < 1e-4:
        return False, "That is k(x_i, m): the uncertain input changes both factors."
    return False, f"{value:.4f} is not q_i for these numbers."


@exercise(
    "07.correlation",
    hint="corr = Cov[x, y] / sqrt(Var[x] Var[y]): use mm.cross_cov, s^2 and mm.cov.",
    kind="compute",
)
def _correlation(answer: object) -> tuple[bool, str]:
    from pegtutor.moment_matching import moment_match
    from pegtutor.widgets.moment_matching import figure_3_2_gp

    mm = moment_match(figure_3_2_gp(), [0.6], [[0.35**2]])
    right = mm.cross_cov[0, 0] / np.sqrt(0.35**2 * mm.cov[0, 0])
    value = float(answer)
    if abs(value - right) < 1e-3:
        return True, f"corr = {right:.3f}: a Gaussian over (x, y) needs this number too."
    return False, f"{value:.3f} is not the correlation of x and y."


# Numbers of draws of x: the notebook's 4000 and two others.  The answer is an estimate from
# the draws; rtol = 2e-3 accepts either normalisation of the spread of the means (ddof 0 or
# 1 differ by a relative 1/N <= 1e-3 here) and still rejects a missing noise variance (2.6 %
# of the total on this GP) or a missing term.
TOTAL_VARIANCE_DRAWS = (4000, 1000, 10000)
TOTAL_VARIANCE_RTOL = 2e-3


@exercise(
    "07.total-variance",
    hint="Var[y] = Var_x[m_f(x)] + E_x[var(x)]: with mu, var = gp.predict(x), the spread of "
    "the means plus the mean of the variances (predict's var already holds the noise).",
    kind="implement",
    points=1,
    refuses=(
        "pegtutor.moment_matching.moment_match",
        "pegtutor.moment_matching.moment_match_unchecked",
        "pegtutor.pilco.propagation._moment_match",
    ),
    may_call=("gp.predict (pegtutor.gp.GaussianProcess.predict)",),
)
def _total_variance(answer: object, rng: np.random.Generator) -> tuple[bool, str]:
    from pegtutor.exercises._mistakes import judge
    from pegtutor.widgets.moment_matching import figure_3_2_gp

    if not callable(answer):
        raise TypeError("give a function total_variance(gp, x) that returns a number")
    gp = figure_3_2_gp()
    cases = []
    for N in TOTAL_VARIANCE_DRAWS:
        m, s = float(rng.uniform(-2, 2)), float(rng.uniform(0.2, 0.8))
        x = m + s * rng.standard_normal((N, 1))
        mu, var = gp.predict(x)
        _, var_f = gp.predict(x, noise=False)
        want = float(mu.var() + var.mean())
        mistakes = {
            "that is only the spread of the means: add the mean of the variances.": mu.var(),
            "that is only the mean of the variances: add the spread of the means.": var.mean(),
            "the noise is missing: predict(x) (noise=True) gives var_f + sigma_n^2.": mu.var()
            + var_f.mean(),
        }
        cases.append((f"N = {N} draws of x ~ N({m:.2f}, {s:.2f}^2)", (gp, x), want, mistakes))
    ok, message = judge(answer, cases, "total_variance", rtol=TOTAL_VARIANCE_RTOL, atol=0.0)
    if ok:
        message = "The law of total variance, on draws it had never shown you."
    return ok, message


# -- build it: the moment-matched mean (Eq 3-16) and variance (Eq 3-17) --------------------------
def _one_output_gp(X, beta, lengthscales, signal_var, noise_var):
    """A one-output GP whose weights are ``beta``: targets y = (K + sigma_n^2 I) beta."""
    from pegtutor.gp import GaussianProcess, se_ard_kernel

    X = np.asarray(X, dtype=float)
    ell = np.asarray(lengthscales, dtype=float)
    Ky = se_ard_kernel(X, X, ell, float(signal_var)) + float(noise_var) * np.eye(len(X))
    gp = GaussianProcess().set_data(X, (Ky @ np.asarray(beta, dtype=float))[:, None])
    gp.lengthscales, gp.signal_var, gp.noise_var = ell[None, :], signal_var, noise_var
    return gp


def mm_mean_reference(X, beta, lengthscales, signal_var, m, S) -> float:
    """``E[f(x)]`` for ``x ~ N(m, S)`` (Eq 3-16, one output), by :func:`moment_match`.

    ``X`` (n, D) training inputs, ``beta`` (n,) = (K + sigma_n^2 I)^-1 y, ``lengthscales``
    (D,), ``m`` (D,), ``S`` (D, D).  The reference of exercise 07.mm-mean.
    """
    from pegtutor.moment_matching import moment_match

    gp = _one_output_gp(X, beta, lengthscales, signal_var, 1e-2)
    return float(moment_match(gp, m, S, noise=False).mean[0])


def mm_variance_reference(X, beta, Kinv, lengthscales, signal_var, noise_var, m, S) -> float:
    """``Var[y]`` for ``x ~ N(m, S)``, ``y = f(x) + eps`` (Eq 3-17, one output).

    ``Kinv`` (n, n) = (K + sigma_n^2 I)^-1; the other arguments as in
    :func:`mm_mean_reference`.  Computed by :func:`moment_match` from the GP with these
    hyperparameters (``Kinv`` is implied by them).  The reference of exercise
    07.mm-variance.
    """
    from pegtutor.moment_matching import moment_match

    gp = _one_output_gp(X, beta, lengthscales, signal_var, noise_var)
    return float(moment_match(gp, m, S, noise=True).cov[0, 0])


# (n training points, D inputs): the notebook's Fig 3-2 GP (20 points in 1-D) and two others.
MM_SIZES = ((20, 1), (6, 2), (9, 3))


def _mm_case(rng: np.random.Generator, n: int, D: int):
    from pegtutor.exercises._mistakes import spd
    from pegtutor.gp import se_ard_kernel

    X = rng.uniform(-2, 2, size=(n, D))
    ell = rng.uniform(0.7, 2.0, size=D)
    a2, s2 = float(rng.uniform(0.5, 2.0)), float(rng.uniform(0.02, 0.2))
    y = np.sin(X @ rng.normal(size=D)) + 0.1 * rng.normal(size=n)
    Ky = se_ard_kernel(X, X, ell, a2) + s2 * np.eye(n)
    Kinv = np.linalg.inv(Ky)
    beta = Kinv @ y
    m = rng.uniform(-1.5, 1.5, size=D)
    S = spd(rng, D, float(rng.uniform(0.1, 0.6)))
    return f"n = {n} training points in D = {D}", X, beta, Kinv, ell, a2, s2, m, S


def _q(X, ell, a2, m, S, det=True, widen=True):
    Lam = np.diag(ell**2)
    nu = X - m
    C = S + Lam if widen else Lam
    q = a2 * np.exp(-0.5 * np.einsum("id,de,ie->i", nu, np.linalg.inv(C), nu))
    if det:
        q = q / np.sqrt(np.linalg.det(S @ np.linalg.inv(Lam) + np.eye(len(m))))
    return q


def _Q(X, ell, a2, m, S, invert_R=True):
    Lam_inv = np.diag(ell**-2.0)
    nu = X - m
    k = a2 * np.exp(-0.5 * np.einsum("id,de,ie->i", nu, Lam_inv, nu))
    R = 2 * S @ Lam_inv + np.eye(len(m))
    z = (nu[:, None, :] + nu[None, :, :]) @ Lam_inv
    M = np.linalg.solve(R, S) if invert_R else R @ S
    return (
        np.outer(k, k)
        / np.sqrt(np.linalg.det(R))
        * np.exp(0.5 * np.einsum("ijd,de,ije->ij", z, M, z))
    )


@exercise(
    "07.mm-mean",
    hint="q_i = sigma_f^2 |S Lambda^-1 + I|^-1/2 exp(-1/2 (x_i - m)^T (S + Lambda)^-1 (x_i - m)), "
    "Lambda = diag(l^2), and the mean is beta^T q.",
    kind="implement",
    reference="pegtutor.exercises.nb07.mm_mean_reference",
    refuses=(
        "pegtutor.exercises.nb07.mm_mean_reference",
        "pegtutor.moment_matching.moment_match",
        "pegtutor.moment_matching.moment_match_unchecked",
        "pegtutor.pilco.propagation._moment_match",
        "pegtutor.costs.expected_bump",
        "pegtutor.costs.expected_bump_unchecked",
    ),
    may_call=("pegtutor.gp.se_ard_kernel",),
)
def _mm_mean(fn: object, rng: np.random.Generator) -> tuple[bool, str]:
    from pegtutor.exercises._mistakes import judge

    if not callable(fn):
        raise TypeError("give your function mm_mean itself (no brackets)")
    cases = []
    for n, D in MM_SIZES:
        text, X, beta, _, ell, a2, _, m, S = _mm_case(rng, n, D)
        want = mm_mean_reference(X, beta, ell, a2, m, S)
        mistakes = {
            "the determinant factor |S Lambda^-1 + I|^-1/2 of q_i is missing.": beta
            @ _q(X, ell, a2, m, S, det=False),
            "that is the GP's mean at m, beta^T k(X, m): the input's covariance S must widen "
            "the kernel to S + Lambda (and lower it by the determinant).": beta
            @ _q(X, ell, a2, m, S, det=False, widen=False),
            "the determinant factor must be square-rooted: |S Lambda^-1 + I|^-1/2.": beta
            @ (_q(X, ell, a2, m, S, det=False) / np.linalg.det(S / ell**2 + np.eye(len(m)))),
            "Lambda must hold the squared length scales, diag(l^2), not diag(l).": beta
            @ _q(X, np.sqrt(ell), a2, m, S),
        }
        cases.append((text, (X, beta, ell, a2, m, S), want, mistakes))
    return judge(fn, cases, "mm_mean", rtol=1e-6, atol=1e-9)


@exercise(
    "07.mm-variance",
    hint="Var[y] = beta^T Omega beta - mu^2 + sigma_f^2 - tr(Kinv Omega) + sigma_n^2, with "
    "Omega_ij from the text (Gamma = 2 S Lambda^-1 + I and Gamma^-1 S in the exponent).",
    kind="implement",
    reference="pegtutor.exercises.nb07.mm_variance_reference",
    refuses=(
        "pegtutor.exercises.nb07.mm_variance_reference",
        "pegtutor.exercises.nb07.mm_mean_reference",
        "pegtutor.moment_matching.moment_match",
        "pegtutor.moment_matching.moment_match_unchecked",
        "pegtutor.pilco.propagation._moment_match",
        "pegtutor.costs.expected_bump",
        "pegtutor.costs.expected_bump_unchecked",
        "pegtutor.costs.expected_bump_product",
    ),
    may_call=("pegtutor.gp.se_ard_kernel", "your own mm_mean of exercise 07.2"),
)
def _mm_variance(fn: object, rng: np.random.Generator) -> tuple[bool, str]:
    from pegtutor.exercises._mistakes import judge

    if not callable(fn):
        raise TypeError("give your function mm_variance itself (no brackets)")
    cases = []
    for n, D in MM_SIZES:
        text, X, beta, Kinv, ell, a2, s2, m, S = _mm_case(rng, n, D)
        want = mm_variance_reference(X, beta, Kinv, ell, a2, s2, m, S)
        Q = _Q(X, ell, a2, m, S)
        mu = float(beta @ _q(X, ell, a2, m, S))
        trace = float(np.trace(Kinv @ Q))
        Q_src = _Q(X, ell, a2, m, S, invert_R=False)
        mistakes = {
            "the trace term -tr((K + sigma_n^2 I)^-1 Omega) is missing: E_x[sigma_*^2(x)] is "
            "sigma_f^2 minus that trace.": want + trace,
            "the noise variance sigma_n^2 is missing: the exercise asks for Var[y], y = f + omega.": want
            - s2,
            "-mu^2 is missing: beta^T Omega beta is E[mu_*(x)^2], not its variance.": want + mu**2,
            "sigma_f^2 is missing: E_x[sigma_*^2(x)] = sigma_f^2 - tr((K + sigma_n^2 I)^-1 Omega).": want
            - a2,
            "Omega uses Gamma S in its exponent, as the source prints it; it must be Gamma^-1 S.": float(
                beta @ Q_src @ beta - mu**2 + a2 - np.trace(Kinv @ Q_src) + s2
            ),
        }
        cases.append((text, (X, beta, Kinv, ell, a2, s2, m, S), want, mistakes))
    return judge(fn, cases, "mm_variance", rtol=1e-6, atol=1e-9)
