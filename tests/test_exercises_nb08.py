"""The checkers of notebook 08 accept the right answers and reject wrong ones."""

import numpy as np
import pytest

from pegtutor.exercises import _verdict, is_correct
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


# ---- 08.predicted-cost (assemble it): J from the learner's own pieces ----


def _J(kind="right"):
    """J(psi) chained from the two pieces, as the docstring says, or with a learner's slip."""

    def predicted_cost(gp, A, b, m0, S0, target, width, T, propagate_step, expected_saturating):
        m, S = m0, S0
        costs = [expected_saturating(m, S, target, width)]
        for _ in range(T - 1 if kind == "one-short" else T):
            if kind == "from-start":
                m, S = propagate_step(gp, A, b, m0, S0)
            else:
                m, S = propagate_step(gp, A, b, m, S)
            if kind == "at-mean":
                costs.append(1 - np.exp(-np.sum((m - target) ** 2) / width**2))
            else:
                costs.append(expected_saturating(m, S, target, width))
        if kind == "no-start":
            costs = costs[1:]
        if kind == "average":
            return float(np.mean(costs))
        return float(sum(costs))

    return predicted_cost


def test_predicted_cost_accepts_a_chain_written_from_the_docstring():
    for seed in range(3):
        ok, message = _verdict("08.predicted-cost", _J(), np.random.default_rng(seed))
        assert ok is True, message


def test_predicted_cost_reference_is_the_sum_of_monte_carlo_costs_on_a_linear_model():
    # a GP that is nearly linear: its moment-matched prediction and J against particles
    from pegtutor.exercises.nb08 import _propagate_case, predicted_cost_reference
    from pegtutor.pilco import simulate_gp
    from pegtutor.policies import LinearPolicy

    _, gp, A, b, m0, S0 = _propagate_case(np.random.default_rng(4), 2, 1, 12)
    target, width, T = np.zeros(2), 0.6, 5
    J = predicted_cost_reference(gp, A, b, m0, S0, target, width, T)
    x = simulate_gp(gp, LinearPolicy(A, b), m0, S0, T, n_particles=20_000, seed=0)
    mc = np.sum(1 - np.exp(-np.sum((x - target) ** 2, axis=-1) / width**2), axis=0).mean()
    assert abs(J - mc) < 0.05 * J


@pytest.mark.parametrize(
    ("kind", "diagnosis"),
    [
        ("no-start", "leaves out E_0"),
        ("one-short", "one step short"),
        ("average", "average"),
        ("at-mean", "cost at the mean"),
        ("from-start", "starts again from (m0, S0)"),
    ],
)
def test_predicted_cost_names_the_broken_chains(kind, diagnosis):
    ok, message = _verdict("08.predicted-cost", _J(kind), np.random.default_rng(0))
    assert ok is False and diagnosis in message


def test_predicted_cost_refuses_a_J_that_does_not_use_the_pieces():
    def ignores_them(gp, A, b, m0, S0, target, width, T, propagate_step, expected_saturating):
        return 0.0

    ok, message = _verdict("08.predicted-cost", ignores_them, np.random.default_rng(0))
    assert ok is False and "must chain" in message


# ---- 08.saturating-gradient and 08.gradient-checker ----


def _gradient(kind="right"):
    def saturating_gradient(m, S, target, width):
        D = len(m)
        Q = S + width**2 / 2 * np.eye(D)
        d = m - target
        Qd = np.linalg.solve(Q, d)
        # the expected bump, written out (|Lambda|^1/2 |Q|^-1/2 exp(-d Q^-1 d / 2))
        g = np.sqrt(np.linalg.det(width**2 / 2 * np.eye(D)) / np.linalg.det(Q))
        g *= np.exp(-0.5 * d @ Qd)
        dm = g * Qd
        dS = g / 2 * (np.linalg.inv(Q) - np.outer(Qd, Qd))
        if kind == "sign":
            dm = -dm
        elif kind == "no-half":
            dS = 2 * dS
        elif kind == "no-determinant":
            dS = -g / 2 * np.outer(Qd, Qd)
        return dm, dS

    return saturating_gradient


def test_saturating_gradient_matches_finite_differences_and_the_reference():
    from pegtutor.exercises.nb08 import expected_saturating_reference, saturating_gradient_reference

    rng = np.random.default_rng(1)
    m, target, width = rng.normal(size=3) * 0.3, np.zeros(3), 0.5
    G = rng.normal(size=(3, 3))
    S = G @ G.T / 30 + 0.01 * np.eye(3)
    dm, dS = saturating_gradient_reference(m, S, target, width)
    h = 1e-6
    for i in range(3):
        e = np.eye(3)[i] * h
        fd = (
            expected_saturating_reference(m + e, S, target, width)
            - expected_saturating_reference(m - e, S, target, width)
        ) / (2 * h)
        assert abs(fd - dm[i]) < 1e-6
    # a symmetric perturbation of S: dE = sum_ij dS_ij P_ij
    P = rng.normal(size=(3, 3))
    P = (P + P.T) / 2
    fd = (
        expected_saturating_reference(m, S + h * P, target, width)
        - expected_saturating_reference(m, S - h * P, target, width)
    ) / (2 * h)
    assert abs(fd - np.sum(dS * P)) < 1e-6
    for seed in range(3):
        assert is_correct("08.saturating-gradient", _gradient(), seed=seed)


@pytest.mark.parametrize(
    ("kind", "diagnosis"),
    [("sign", "sign of dE/dm"), ("no-half", "factor 1/2"), ("no-determinant", "determinant")],
)
def test_saturating_gradient_names_the_wrong_derivatives(kind, diagnosis):
    ok, message = _verdict("08.saturating-gradient", _gradient(kind), np.random.default_rng(0))
    assert ok is False and diagnosis in message


def _checker(kind="right"):
    def gradient_ok(f, grad, x):
        x = np.asarray(x, dtype=float)
        g = np.asarray(grad(x), dtype=float)
        h = 1e-1 if kind == "big-step" else 1e-5
        fd = np.zeros_like(x)
        for i in range(len(x)):
            e = np.zeros_like(x)
            e[i] = h
            if kind == "big-step":
                fd[i] = (f(x + e) - f(x)) / h  # one-sided, and a large step
            else:
                fd[i] = (f(x + e) - f(x - e)) / (2 * h)
        if kind == "always":
            return True
        if kind == "first-only":
            return bool(abs(fd[0] - g[0]) <= 1e-4 * (abs(fd[0]) + abs(g[0]) + 1e-8))
        if kind == "norms":
            return bool(abs(np.linalg.norm(fd) - np.linalg.norm(g)) <= 1e-4 * np.linalg.norm(g))
        if kind == "loose":
            return bool(np.all(np.abs(fd - g) <= 0.1 * (np.abs(fd) + np.abs(g)) + 1e-8))
        return bool(np.all(np.abs(fd - g) <= 1e-4 * (np.abs(fd) + np.abs(g)) + 1e-8))

    return gradient_ok


def test_gradient_checker_accepts_central_differences():
    for seed in range(4):
        ok, message = _verdict("08.gradient-checker", _checker(), np.random.default_rng(seed))
        assert ok is True, message


@pytest.mark.parametrize(
    ("kind", "diagnosis"),
    [
        ("always", "accepted a wrong gradient"),
        ("first-only", "accepted a wrong gradient"),
        ("norms", "accepted a wrong gradient"),
        ("loose", "accepted a wrong gradient"),
        ("big-step", "rejected a right gradient"),
    ],
)
def test_gradient_checker_is_graded_on_what_it_catches(kind, diagnosis):
    ok, message = _verdict("08.gradient-checker", _checker(kind), np.random.default_rng(0))
    assert ok is False and diagnosis in message


def test_gradient_checker_must_evaluate_f_and_return_a_bool():
    ok, message = _verdict("08.gradient-checker", lambda f, g, x: True, np.random.default_rng(0))
    assert ok is False and "never evaluates f" in message
    ok, message = _verdict("08.gradient-checker", lambda f, g, x: f(x), np.random.default_rng(0))
    assert ok is False and "True or False" in message


# ---- 08.debug-width: a PILCO that does not learn, diagnosed from its model's prediction ----


def test_the_broken_setup_predicts_a_flat_cost_and_never_moves_its_policy():
    from pegtutor.exercises.nb08 import DEBUG_WIDTH, debug_agent

    agent = debug_agent(DEBUG_WIDTH, seed=0)
    history = agent.run(1)
    assert np.allclose(agent.prediction.cost_means, 1.0, atol=1e-6)  # J is flat ...
    assert np.allclose(agent.policy.params, 0.0)  # ... so the search never moves psi
    assert not history[-1].success


@pytest.mark.parametrize(
    ("answer", "diagnosis"),
    [
        ({"cause": "horizon", "width": 0.25}, "time enough"),
        ({"cause": "saturation", "width": 0.25}, "never saturates"),
        ({"cause": "width", "width": 0.03}, "still too narrow"),
    ],
)
def test_debug_width_names_the_wrong_causes_and_fixes(answer, diagnosis):
    ok, message = _verdict("08.debug-width", answer, np.random.default_rng(0))
    assert ok is False and diagnosis in message


def test_debug_width_is_graded_on_the_fixed_run():
    ok, message = _verdict(
        "08.debug-width", {"cause": "width", "width": 0.25}, np.random.default_rng(0)
    )
    assert ok is True and "from the target" in message, message
    assert not is_correct("08.debug-width", {"cause": "width"})
