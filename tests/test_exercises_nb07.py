"""The checkers of notebook 07, each with right and wrong answers."""

import numpy as np

from pegtutor.exercises import is_correct
from pegtutor.gp import GaussianProcess
from pegtutor.moment_matching import moment_match, sample_outputs
from pegtutor.widgets.moment_matching import figure_3_2_gp


def test_q_value_against_moment_matching():
    # a one-point GP with beta = 1 has mean(m, s^2) = q_1: build it and read q off
    gp = GaussianProcess().set_data([[2.0]], [[1.0]])
    gp.lengthscales, gp.signal_var, gp.noise_var = 1.0, 1.0, 1e-300
    q = moment_match(gp, [0.0], [[3.0]]).mean[0] / gp.beta_[0, 0]
    assert is_correct("07.q-value", q)
    assert not is_correct("07.q-value", np.exp(-2.0))
    assert not is_correct("07.q-value", 0.25)


def test_correlation():
    x, y = sample_outputs(figure_3_2_gp(), [0.6], [[0.35**2]], 200_000, seed=0)
    mc = np.corrcoef(x[:, 0], y[:, 0])[0, 1]
    mm = moment_match(figure_3_2_gp(), [0.6], [[0.35**2]])
    exact = mm.cross_cov[0, 0] / np.sqrt(0.35**2 * mm.cov[0, 0])
    assert abs(mc - exact) < 0.01
    assert is_correct("07.correlation", exact)
    assert not is_correct("07.correlation", mm.cross_cov[0, 0])


# -- build it: the moment-matched mean and variance (the notebook's solutions, plain numpy) -------
from pegtutor.exercises import registry  # noqa: E402


def _message(key, fn, seed=0):
    """The checker's verdict and message for ``fn`` on the cases of ``seed``."""
    return registry()[key].checker(fn, np.random.default_rng(seed))


def mm_mean(X, beta, lengthscales, signal_var, m, S):
    """E[f(x)] for x ~ N(m, S): beta^T q with q_i of Eq 3-16 (one output).

    X (n, D) training inputs, beta (n,) = (K + sigma_n^2 I)^-1 y, lengthscales (D,),
    signal_var sigma_f^2, m (D,), S (D, D).  Returns a float.
    """
    Lam = np.diag(np.asarray(lengthscales, dtype=float) ** 2)
    nu = X - m  # (n, D): x_i - m
    expo = np.einsum("id,de,ie->i", nu, np.linalg.inv(S + Lam), nu)
    det = np.linalg.det(S @ np.linalg.inv(Lam) + np.eye(len(m)))
    q = signal_var / np.sqrt(det) * np.exp(-0.5 * expo)  # Eq 3-16
    return float(beta @ q)


def mm_variance(X, beta, Kinv, lengthscales, signal_var, noise_var, m, S):
    """Var[y] for x ~ N(m, S), y = f(x) + omega: Eq 3-17 (one output).

    X (n, D), beta (n,), Kinv (n, n) = (K + sigma_n^2 I)^-1, lengthscales (D,),
    signal_var sigma_f^2, noise_var sigma_n^2, m (D,), S (D, D).  Returns a float.
    """
    ell = np.asarray(lengthscales, dtype=float)
    Lam, Lam_inv = np.diag(ell**2), np.diag(ell**-2.0)
    D = len(m)
    nu = X - m
    # the mean, Eq 3-16
    expo = np.einsum("id,de,ie->i", nu, np.linalg.inv(S + Lam), nu)
    q = signal_var / np.sqrt(np.linalg.det(S @ Lam_inv + np.eye(D))) * np.exp(-0.5 * expo)
    mu = beta @ q
    # Omega_ij = k(x_i, m) k(x_j, m) |Gamma|^-1/2 exp(1/2 zeta_ij^T Gamma^-1 S zeta_ij)
    k = signal_var * np.exp(-0.5 * np.einsum("id,de,ie->i", nu, Lam_inv, nu))
    Gamma = 2 * S @ Lam_inv + np.eye(D)
    zeta = (nu[:, None, :] + nu[None, :, :]) @ Lam_inv  # (n, n, D)
    GinvS = np.linalg.solve(Gamma, S)
    Omega = (
        np.outer(k, k)
        / np.sqrt(np.linalg.det(Gamma))
        * np.exp(0.5 * np.einsum("ijd,de,ije->ij", zeta, GinvS, zeta))
    )
    # Eq 3-17
    return float(beta @ Omega @ beta - mu**2 + signal_var - np.trace(Kinv @ Omega) + noise_var)


def _monte_carlo_case():
    from pegtutor.exercises.nb07 import _mm_case

    return _mm_case(np.random.default_rng(5), 7, 2)


def test_mm_solutions_agree_with_monte_carlo():
    _, X, beta, Kinv, ell, a2, s2, m, S = _monte_carlo_case()
    gp = GaussianProcess().set_data(X, (np.linalg.inv(Kinv) @ beta)[:, None])
    gp.lengthscales, gp.signal_var, gp.noise_var = ell[None, :], a2, s2
    _, y = sample_outputs(gp, m, S, 200_000, seed=0)
    assert abs(mm_mean(X, beta, ell, a2, m, S) - y.mean()) < 4 * y.std() / np.sqrt(len(y))
    var = mm_variance(X, beta, Kinv, ell, a2, s2, m, S)
    assert abs(var - y.var()) < 0.02 * var


def test_mm_mean_accepts_the_solution_and_names_mistakes():
    from pegtutor.exercises.nb07 import _q

    for seed in range(3):
        assert _message("07.mm-mean", mm_mean, seed)[0]

    def no_det(X, beta, ell, a2, m, S):
        return beta @ _q(X, ell, a2, m, S, det=False)

    def at_mean(X, beta, ell, a2, m, S):
        d = (X - m) / ell
        return beta @ (a2 * np.exp(-0.5 * (d**2).sum(1)))

    def ell_not_squared(X, beta, ell, a2, m, S):
        return mm_mean(X, beta, np.sqrt(ell), a2, m, S)

    def as_array(X, beta, ell, a2, m, S):
        return np.array([mm_mean(X, beta, ell, a2, m, S)] * 2)

    for wrong, words in [
        (no_det, "determinant factor"),
        (at_mean, "GP's mean at m"),
        (ell_not_squared, "squared length scales"),
        (as_array, "shape"),
    ]:
        ok, message = _message("07.mm-mean", wrong)
        assert not ok and words in message, message


def test_mm_variance_accepts_the_solution_and_names_mistakes():
    from pegtutor.exercises.nb07 import _Q

    for seed in range(3):
        assert _message("07.mm-variance", mm_variance, seed)[0]

    def no_trace(X, beta, Kinv, ell, a2, s2, m, S):
        Q = _Q(X, ell, a2, m, S)
        return mm_variance(X, beta, Kinv, ell, a2, s2, m, S) + np.trace(Kinv @ Q)

    def no_noise(X, beta, Kinv, ell, a2, s2, m, S):
        return mm_variance(X, beta, Kinv, ell, a2, s2, m, S) - s2

    def no_mu2(X, beta, Kinv, ell, a2, s2, m, S):
        return mm_variance(X, beta, Kinv, ell, a2, s2, m, S) + mm_mean(X, beta, ell, a2, m, S) ** 2

    def source_typo(X, beta, Kinv, ell, a2, s2, m, S):
        Q = _Q(X, ell, a2, m, S, invert_R=False)
        mu = mm_mean(X, beta, ell, a2, m, S)
        return beta @ Q @ beta - mu**2 + a2 - np.trace(Kinv @ Q) + s2

    for wrong, words in [
        (no_trace, "trace term"),
        (no_noise, "noise variance"),
        (no_mu2, "-mu^2"),
        (source_typo, "Gamma^-1 S"),
    ]:
        ok, message = _message("07.mm-variance", wrong)
        assert not ok and words in message, message


def test_total_variance_is_asked_as_a_function():
    def total_variance(gp, x):
        mu, var = gp.predict(x)
        return mu.var() + var.mean()

    assert _message("07.total-variance", total_variance)[0]
    ok, message = _message("07.total-variance", lambda gp, x: gp.predict(x)[0].var())
    assert not ok and "only the spread of the means" in message
    ok, message = _message(
        "07.total-variance", lambda gp, x: gp.predict(x)[0].var() + gp.predict(x, False)[1].mean()
    )
    assert not ok and "noise is missing" in message
    # the number printed in the notebook is not an answer any more
    assert not is_correct("07.total-variance", 0.1466)
