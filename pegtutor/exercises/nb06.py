"""Checkers for the exercises of ``06_gaussian_processes.ipynb``."""

from __future__ import annotations

import numpy as np

from pegtutor.exercises import exercise


@exercise(
    "06.kernel-value",
    hint="k = sigma_f^2 exp(-1/2 sum_d (x_d - x'_d)^2 / l_d^2): here each dimension "
    "contributes (difference / length scale)^2.",
    kind="compute",
)
def _kernel_value(answer: object) -> tuple[bool, str]:
    # sigma_f^2 = 2, l = (1, 2), x = (0, 0), x' = (1, 2): 2 exp(-(1 + 1) / 2) = 2 / e
    right = 2.0 * np.exp(-0.5 * ((1 / 1) ** 2 + (2 / 2) ** 2))
    value = float(answer)
    if abs(value - right) < 1e-4:
        return True, f"k = 2/e = {right:.4f}: one length scale away in every direction."
    return False, f"{value:.4f} is not k(x, x') for these hyperparameters."


@exercise(
    "06.far-variance",
    hint="Far from the data k_* is zero, so Eq 3-10 keeps only k_** and the noise term.",
    kind="concept",
)
def _far_variance(answer: object) -> tuple[bool, str]:
    # sigma_f^2 = 1.5, sigma_n^2 = 0.1: far from the data var[y*] = 1.5 + 0.1
    value = float(answer)
    if abs(value - 1.6) < 1e-6:
        return True, "Far from the data the GP falls back to its prior: sigma_f^2 + sigma_n^2."
    if abs(value - 1.5) < 1e-6:
        return False, "That is the variance of the latent f; the question asks about y."
    return False, f"{value} is not the variance of y far from all data."


@exercise(
    "06.irrelevant-inputs",
    hint="Write the puck's velocity update: the change of the x-velocity depends on the "
    "x-velocity and the x-force only.",
    kind="concept",
)
def _irrelevant_inputs(answer: object) -> tuple[bool, str]:
    # Inputs (x_c, y_c, xdot_c, ydot_c, u_x, u_y); output Delta xdot_c depends on xdot_c, u_x.
    right = {0, 1, 3, 5}
    if isinstance(answer, str):
        raise TypeError("give a list of input indices, e.g. [0, 2], not a string")
    try:
        values = [float(i) for i in answer]
    except TypeError:
        raise TypeError("give a list of input indices, e.g. [0, 2]") from None
    if not all(v == int(v) for v in values):
        raise ValueError("input indices are whole numbers 0..5")
    given = {int(v) for v in values}
    if given == right:
        return True, "Positions, the other velocity and the other force: all switched off."
    missing, extra = sorted(right - given), sorted(given - right)
    return False, f"missing {missing}, wrongly included {extra}."


# -- build it: the GP posterior (Eq 3-9, 3-10) and the log evidence ------------------------------
def gp_predict_reference(
    X: np.ndarray,
    y: np.ndarray,
    Xs: np.ndarray,
    lengthscales: np.ndarray,
    signal_var: float,
    noise_var: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Posterior mean and latent variance ``(m_f (m,), sigma_f^2 (m,))``, by pegtutor's GP.

    Eq 3-9 and Eq 3-10 without the noise term, for one output with training inputs ``X``
    (n, D), targets ``y`` (n,) and test inputs ``Xs`` (m, D).  The reference of exercise
    06.gp-predict; taught in ``06_gaussian_processes.ipynb``.
    """
    from pegtutor.gp import GaussianProcess

    X = np.asarray(X, dtype=float)
    gp = GaussianProcess().set_data(X, np.asarray(y, dtype=float)[:, None])
    gp.lengthscales = np.asarray(lengthscales, dtype=float)[None, :]
    gp.signal_var, gp.noise_var = float(signal_var), float(noise_var)
    mean, var = gp.predict(np.asarray(Xs, dtype=float), noise=False)
    return mean[:, 0], var[:, 0]


# (n training points, D inputs, m test inputs) the checkers try: the notebook's 1-D data with
# 300 test inputs (and a single one, as its last cell asks), and two sizes in more dimensions.
GP_SIZES = ((6, 1, 300), (7, 2, 1), (12, 3, 5), (5, 1, 1))
EVIDENCE_SIZES = ((20, 1), (7, 2), (12, 3))


def _gp_case(rng: np.random.Generator, n: int, D: int, m: int = 1):
    X = rng.uniform(-2, 2, size=(n, D))
    y = np.sin(X @ rng.normal(size=D)) + 0.1 * rng.normal(size=n)
    Xs = rng.uniform(-3, 3, size=(m, D))
    ell = rng.uniform(0.6, 2.0, size=D)
    a2, s2 = float(rng.uniform(0.5, 2.0)), float(rng.uniform(0.01, 0.2))
    return f"n = {n} points in D = {D}, m = {m} test input(s)", X, y, Xs, ell, a2, s2


@exercise(
    "06.gp-predict",
    hint="factorise K + sigma_n^2 I = L L^T once (np.linalg.cholesky), beta by two triangular "
    "solves (scipy.linalg.cho_solve), mean k_*^T beta, variance sigma_f^2 - |L^-1 k_*|^2.",
    kind="implement",
    reference="pegtutor.exercises.nb06.gp_predict_reference",
    refuses=(
        "pegtutor.exercises.nb06.gp_predict_reference",
        "pegtutor.gp.GaussianProcess.predict",
        "pegtutor.gp.GaussianProcess.sample_posterior",
        "pegtutor.gp.GaussianProcess._compute_factors",
        "pegtutor.gp.se_ard_kernel: the exercise asks you to write the kernel (Eq 3-8) too",
        "pegtutor.moment_matching.moment_match",
        "pegtutor.moment_matching.moment_match_unchecked",
        "numpy.linalg.inv: the text asks for a Cholesky factor and triangular solves, never an explicit inverse",
        "numpy.linalg.pinv: the text asks for a Cholesky factor and triangular solves, never an explicit inverse",
        "scipy.linalg.inv: the text asks for a Cholesky factor and triangular solves, never an explicit inverse",
    ),
    may_call=("numpy.linalg.cholesky", "scipy.linalg.cho_solve", "scipy.linalg.solve_triangular"),
)
def _gp_predict(fn: object, rng: np.random.Generator) -> tuple[bool, str]:
    from pegtutor.exercises._mistakes import judge

    if not callable(fn):
        raise TypeError("give your function gp_predict itself (no brackets)")
    cases = []
    for n, D, m in GP_SIZES:
        text, X, y, Xs, ell, a2, s2 = _gp_case(rng, n, D, m)
        mean, var = gp_predict_reference(X, y, Xs, ell, a2, s2)
        no_noise = gp_predict_reference(X, y, Xs, ell, a2, 1e-9 * a2)
        sqrt_ell = gp_predict_reference(X, y, Xs, np.sqrt(ell), a2, s2)
        mistakes = {
            "the variance is that of a noisy observation y*; the exercise asks for the "
            "latent f* (no + sigma_n^2 at the end).": (mean, var + s2),
            "the variance is the prior sigma_f^2: the term k_*^T (K + sigma_n^2 I)^-1 k_* that the "
            "data explain is missing.": (mean, np.full_like(var, a2)),
            "the noise variance is missing from the diagonal: use K + sigma_n^2 I, not K.": no_noise,
            "the kernel divides by l_d, not by l_d^2: Lambda = diag(l^2).": sqrt_ell,
            "the mean is right but the variance adds k_*^T (K + sigma_n^2 I)^-1 k_* instead of "
            "subtracting it.": (mean, 2 * a2 - var),
        }
        cases.append((text, (X, y, Xs, ell, a2, s2), (mean, var), mistakes))
    return judge(fn, cases, "gp_predict", unpack=("the mean", "the variance"), rtol=1e-5)


@exercise(
    "06.log-evidence",
    hint="with L = cholesky(K + sigma_n^2 I): -1/2 y^T beta - sum(log diag L) - n/2 log(2 pi); "
    "log|K + sigma_n^2 I| = 2 sum(log diag L).",
    kind="implement",
    reference="pegtutor.gp.log_evidence",
    refuses=(
        "pegtutor.gp.log_evidence",
        "pegtutor.gp.GaussianProcess.log_marginal_likelihood",
        "pegtutor.gp.GaussianProcess._compute_factors",
    ),
    may_call=("pegtutor.gp.se_ard_kernel", "numpy.linalg.cholesky", "scipy.linalg.cho_solve"),
)
def _log_evidence(fn: object, rng: np.random.Generator) -> tuple[bool, str]:
    from pegtutor.exercises._mistakes import judge
    from pegtutor.gp import log_evidence, se_ard_kernel

    if not callable(fn):
        raise TypeError("give your function log_evidence itself (no brackets)")
    cases = []
    for n, D in EVIDENCE_SIZES:
        text, X, y, _, ell, a2, s2 = _gp_case(rng, n, D)
        text = f"n = {n} points in D = {D}"
        n = len(y)
        want = log_evidence(X, y, ell, a2, s2)
        Ky = se_ard_kernel(X, X, ell, a2) + s2 * np.eye(n)
        fit = -0.5 * y @ np.linalg.solve(Ky, y)
        logdet = np.linalg.slogdet(Ky)[1]
        const = -0.5 * n * np.log(2 * np.pi)
        mistakes = {
            "the constant -n/2 log(2 pi) is missing.": fit - 0.5 * logdet,
            "the complexity term is half what it should be: log|K + sigma_n^2 I| is "
            "2 sum(log diag L), so -1/2 of it is -sum(log diag L).": fit - 0.25 * logdet + const,
            "the complexity term is twice what it should be: -1/2 log|K + sigma_n^2 I| is "
            "-sum(log diag L), not -2 sum(log diag L).": fit - logdet + const,
            "the data-fit term lacks its factor 1/2: -1/2 y^T (K + sigma_n^2 I)^-1 y.": 2 * fit
            - 0.5 * logdet
            + const,
            "the noise variance is missing from K + sigma_n^2 I.": log_evidence(
                X, y, ell, a2, 1e-6 * a2
            ),
        }
        cases.append((text, (X, y, ell, a2, s2), want, mistakes))
    return judge(fn, cases, "log_evidence", rtol=1e-6, atol=1e-6)
