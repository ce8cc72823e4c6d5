"""The checkers of notebook 08 accept the right answers and reject wrong ones."""

import numpy as np

from pegtutor.exercises import is_correct
from pegtutor.exercises.nb08 import A, S


def test_command_covariance():
    assert is_correct("08.command-covariance", A @ S @ A.T)
    assert not is_correct("08.command-covariance", A @ A.T)
    assert not is_correct("08.command-covariance", np.eye(3))


def test_spread_that_explores():
    from scipy.optimize import brentq

    def gap(d):  # by Monte Carlo-free quadrature: E[c] on a fine grid of x
        xs = np.linspace(-4, 4, 40001)
        c = 1 - np.exp(-(xs**2) / 0.4**2)
        wide = np.trapezoid(c * np.exp(-0.5 * ((xs - d) / 0.3) ** 2), xs) / (
            0.3 * np.sqrt(2 * np.pi)
        )
        sharp = np.trapezoid(c * np.exp(-0.5 * ((xs - d) / 0.01) ** 2), xs) / (
            0.01 * np.sqrt(2 * np.pi)
        )
        return wide - sharp

    right = brentq(gap, 0.05, 1.0)
    assert is_correct("08.spread-that-explores", right)
    assert not is_correct("08.spread-that-explores", 0.239)  # the crossover for width 0.25
    assert not is_correct("08.spread-that-explores", 0.3)  # the old answer, read off a table


def test_gradient_rule():
    assert is_correct(
        "08.gradient-rule",
        lambda gm, gS, dm, dS: gm @ dm + np.einsum("ij,ijp->p", gS, dS),
    )
    assert not is_correct("08.gradient-rule", lambda gm, gS, dm, dS: gm @ dm)
    assert not is_correct("08.gradient-rule", 3.0)
    assert not is_correct("08.gradient-rule", lambda gm, gS, dm, dS: None)


def test_pit_reach():
    from pegtutor.puck import PitEnv

    env = PitEnv()
    xs = np.linspace(0.001, 0.3, 30_000)  # an independent grid search for the first crossing
    first = xs[np.argmax(env.potential(xs) - env.potential(0.0) > env.u_max * xs)]
    assert is_correct("08.pit-reach", first)
    assert is_correct("08.pit-reach", round(first, 2))
    assert not is_correct("08.pit-reach", 0.444)
    assert not is_correct("08.pit-reach", 0.2)


# -- build it: the expected saturating cost and one propagation step ------------------------------
from pegtutor.exercises import registry  # noqa: E402
from pegtutor.moment_matching import moment_match  # noqa: E402


def _message(key, fn, seed=0):
    """The checker's verdict and message for ``fn`` on the cases of ``seed``."""
    return registry()[key].checker(fn, np.random.default_rng(seed))


def expected_saturating(m, S, target, width):
    """E[1 - exp(-|x - z|^2 / sigma_c^2)] for x ~ N(m, S) (Eq 3-18).

    m (D,), S (D, D), target z (D,), width sigma_c > 0.  Returns a float.
    """
    D = len(m)
    W = 2 / width**2 * np.eye(D)  # exp(-d^2/sigma_c^2) = exp(-1/2 d^T W d)
    IS = np.eye(D) + S @ W
    d = m - target
    bump = np.exp(-0.5 * d @ W @ np.linalg.solve(IS, d)) / np.sqrt(np.linalg.det(IS))
    return float(1 - bump)


def propagate_step(gp, A, b, m, S):
    """One step p(x_t) -> p(x_t+1) for the policy u = A x + b (Eq 3-11, 3-13, 3-14).

    gp: the dynamics GP, inputs (x, u) (D + F), outputs Delta = x_t+1 - x_t (D).
    A (F, D), b (F,), m (D,), S (D, D).  Returns the next mean (D,) and covariance (D, D).
    """
    D = len(m)
    # Eq 3-11: the joint Gaussian of (x, u)
    mean_u, cov_u, cross = A @ m + b, A @ S @ A.T, S @ A.T
    m_joint = np.concatenate([m, mean_u])
    S_joint = np.block([[S, cross], [cross.T, cov_u]])
    mm = moment_match(gp, m_joint, S_joint)  # the change Delta (notebook 07)
    C = mm.cross_cov[:D]  # Cov[x_t, Delta]: the first D rows of Cov[(x, u), Delta]
    m_next = m + mm.mean  # Eq 3-13
    S_next = S + mm.cov + C + C.T  # Eq 3-14
    return m_next, S_next


def test_expected_saturating_solution_agrees_with_monte_carlo():
    rng = np.random.default_rng(0)
    m, S, z = np.array([0.3, -0.1]), np.array([[0.02, 0.005], [0.005, 0.01]]), np.zeros(2)
    x = rng.multivariate_normal(m, S, 400_000)
    c = 1 - np.exp(-((x - z) ** 2).sum(1) / 0.3**2)
    assert abs(expected_saturating(m, S, z, 0.3) - c.mean()) < 4 * c.std() / np.sqrt(len(c))


def test_expected_saturating_accepts_the_solution_and_names_mistakes():
    for seed in range(3):
        assert _message("08.expected-saturating", expected_saturating, seed)[0]

    def at_mean(m, S, z, w):
        return 1 - np.exp(-((m - z) ** 2).sum() / w**2)

    def papers_width(m, S, z, w):
        return expected_saturating(m, S, z, w * np.sqrt(2))

    def no_det(m, S, z, w):
        W = 2 / w**2 * np.eye(len(m))
        d = m - z
        return 1 - np.exp(-0.5 * d @ W @ np.linalg.solve(np.eye(len(m)) + S @ W, d))

    def bump_only(m, S, z, w):
        return 1 - expected_saturating(m, S, z, w)

    for wrong, words in [
        (at_mean, "cost at the mean"),
        (papers_width, "PILCO's papers"),
        (no_det, "determinant factor"),
        (bump_only, "1 minus it"),
    ]:
        ok, message = _message("08.expected-saturating", wrong)
        assert not ok and words in message, message


def test_propagate_solution_agrees_with_monte_carlo():
    from pegtutor.exercises.nb08 import _propagate_case
    from pegtutor.pilco import simulate_gp
    from pegtutor.policies import LinearPolicy

    _, gp, A_, b_, m, S_ = _propagate_case(np.random.default_rng(1), 4, 2, 20)
    m1, S1 = propagate_step(gp, A_, b_, m, S_)
    x = simulate_gp(gp, LinearPolicy(A_, b_), m, S_, horizon=1, n_particles=20_000, seed=0)[-1]
    assert np.allclose(m1, x.mean(0), atol=4 * np.sqrt(np.diag(S1).max() / len(x)))
    assert np.allclose(S1, np.cov(x.T), rtol=0.05, atol=0.05 * np.abs(S1).max())


def test_propagate_accepts_the_solution_and_names_mistakes():
    for seed in range(3):
        assert _message("08.propagate", propagate_step, seed)[0]

    def no_cross(gp, A, b, m, S):
        mt = np.concatenate([m, A @ m + b])
        St = np.block([[S, S @ A.T], [A @ S, A @ S @ A.T]])
        mm = moment_match(gp, mt, St)
        return m + mm.mean, S + mm.cov

    def independent_u(gp, A, b, m, S):
        D, F = len(m), len(b)
        mt = np.concatenate([m, A @ m + b])
        St = np.block([[S, np.zeros((D, F))], [np.zeros((F, D)), A @ S @ A.T]])
        mm = moment_match(gp, mt, St)
        C = mm.cross_cov[:D]
        return m + mm.mean, S + mm.cov + C + C.T

    def eq_3_15(gp, A, b, m, S):
        D = len(m)
        mt = np.concatenate([m, A @ m + b])
        Cxu, Su = S @ A.T, A @ S @ A.T
        mm = moment_match(gp, mt, np.block([[S, Cxu], [Cxu.T, Su]]))
        C = Cxu @ np.linalg.solve(Su, mm.cross_cov[D:])
        return m + mm.mean, S + mm.cov + C + C.T

    def change_only(gp, A, b, m, S):
        m1, S1 = propagate_step(gp, A, b, m, S)
        return m1 - m, S1

    for wrong, words in [
        (no_cross, "Cov[x_t, Delta] + Cov[Delta, x_t]"),
        (independent_u, "independent of x"),
        (eq_3_15, "Eq 3-15"),
        (change_only, "Eq 3-13"),
        (lambda gp, A, b, m, S: propagate_step(gp, A, b, m, S)[1], "must return 2 things"),
    ]:
        ok, message = _message("08.propagate", wrong)
        assert not ok and words in message, message
