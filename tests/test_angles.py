"""Angles: the (sin, cos) augmentation's moments against Monte Carlo, its derivatives and the
tip cost's against finite differences."""

import numpy as np
import pytest

from pegtutor.angles import TipCost, augment, input_dims, trig_moments

D = 4
ANGLES = (1, 3)
M = np.array([0.3, 2.5, -0.4, 0.7])
_B = np.random.default_rng(0).normal(size=(D, D))
S = 0.15 * _B @ _B.T + 0.05 * np.eye(D)


def test_trig_moments_match_monte_carlo():
    tm = trig_moments(M, S, ANGLES)
    x = np.random.default_rng(1).multivariate_normal(M, S, size=400_000)
    z = augment(x, ANGLES)
    assert tm.mean.shape == (D + 4,)
    np.testing.assert_allclose(tm.mean, z.mean(0), atol=4e-3)
    np.testing.assert_allclose(tm.cov, np.cov(z.T), atol=6e-3)
    np.testing.assert_array_equal(tm.cov[:D, :D], S)


def test_trig_moments_of_a_point_are_the_functions():
    tm = trig_moments(M, np.zeros((D, D)), ANGLES)
    np.testing.assert_allclose(tm.mean, augment(M, ANGLES), atol=1e-15)
    np.testing.assert_allclose(tm.cov, 0.0, atol=1e-15)


def sym_fd(fn, m, S, h=1e-6):
    """Central differences of fn(m, S) in m (..., D) and in S (symmetric convention)."""
    f0 = np.asarray(fn(m, S))
    dm = np.zeros((*f0.shape, D))
    dS = np.zeros((*f0.shape, D, D))
    for i in range(D):
        e = np.zeros(D)
        e[i] = h
        dm[..., i] = (np.asarray(fn(m + e, S)) - np.asarray(fn(m - e, S))) / (2 * h)
        for j in range(i, D):
            E = np.zeros((D, D))
            E[i, j] = E[j, i] = h
            g = (np.asarray(fn(m, S + E)) - np.asarray(fn(m, S - E))) / (2 * h)
            dS[..., i, j] = dS[..., j, i] = g if i == j else g / 2
    return dm, dS


def test_trig_moment_derivatives_match_finite_differences():
    tm = trig_moments(M, S, ANGLES, grad=True)
    fdm, fdS = sym_fd(lambda m, s: trig_moments(m, s, ANGLES).mean, M, S)
    np.testing.assert_allclose(tm.dmean_dm, fdm, atol=1e-8)
    np.testing.assert_allclose(tm.dmean_dS, fdS, atol=1e-8)
    fdm, fdS = sym_fd(lambda m, s: trig_moments(m, s, ANGLES).cov, M, S)
    np.testing.assert_allclose(tm.dcov_dm, fdm, atol=1e-8)
    np.testing.assert_allclose(tm.dcov_dS, fdS, atol=1e-8)


def cart_pole_tip_cost(l=0.6):
    # a cart at x[0] carrying a pendulum of angle x[1] (0 hanging down; x[3] is another angle)
    G = np.zeros((2, D + 4))
    G[0, 0], G[0, D] = 1.0, l  # x_c + l sin(theta_1)
    G[1, D + 2] = -l  # -l cos(theta_1)
    return TipCost(G, [0.0, l], width=0.4, angle_dims=ANGLES)


def test_tip_cost_is_the_distance_of_the_tip_and_its_expectation_is_exact():
    cost = cart_pole_tip_cost()
    up = np.array([0.0, np.pi, 0.3, 1.0])  # pendulum 1 up, cart at the origin
    assert cost(up) == pytest.approx(0.0, abs=1e-15)
    down = np.array([0.0, 0.0, 0.0, 0.0])  # hanging: tip 2 l below the target
    assert cost(down) == pytest.approx(1 - np.exp(-(1.2**2) / 0.4**2))
    # z is not Gaussian, so E[c] is moment matching: close to Monte Carlo for a narrow state ...
    rng = np.random.default_rng(2)
    m = np.array([0.05, np.pi - 0.3, 0.0, 1.0])
    s = 0.02 * S
    c = cost(rng.multivariate_normal(m, s, size=400_000))
    e = cost.expected(m, s, var=True)
    assert e.mean == pytest.approx(c.mean(), abs=2e-3)
    assert np.sqrt(e.var) == pytest.approx(c.std(), rel=0.05)
    # ... and exactly the bump's expectation under the Gaussian with z's moments
    tm = trig_moments(M, S, ANGLES)
    z = rng.multivariate_normal(tm.mean, tm.cov, size=400_000)
    d = z @ cost.G.T - cost.target
    ref = 1 - np.exp(-np.sum(d**2, -1) / cost.width**2)
    assert cost.expected(M, S).mean == pytest.approx(ref.mean(), abs=3e-3)


def test_tip_cost_derivatives_match_finite_differences():
    cost = cart_pole_tip_cost()
    e = cost.expected(M, S, grad=True)
    fdm, fdS = sym_fd(lambda m, s: cost.expected(m, s).mean, M, S)
    np.testing.assert_allclose(e.dm, fdm, atol=1e-8)
    np.testing.assert_allclose(e.dS, fdS, atol=1e-8)


def test_input_dims_and_bad_angles():
    np.testing.assert_array_equal(input_dims(D, ANGLES), [0, 2, 4, 5, 6, 7])
    with pytest.raises(ValueError, match="angle_dims"):
        trig_moments(M, S, (1, 4))
    with pytest.raises(ValueError, match="angle_dims"):
        trig_moments(M, S, (1, 1))


def test_gp_gain_is_the_input_output_covariance_over_s_and_its_derivatives_match():
    from pegtutor.angles import gp_gain
    from pegtutor.gp import GaussianProcess
    from pegtutor.moment_matching import moment_match

    rng = np.random.default_rng(4)
    X = rng.normal(size=(40, D))
    Y = np.column_stack([np.sin(X[:, 0]) + X[:, 1], np.cos(X[:, 2] * X[:, 3])])
    gp = GaussianProcess().fit(X, Y + 0.01 * rng.normal(size=Y.shape))
    m, s = 0.3 * M, 0.3 * S
    K, dK_dm, dK_dS = gp_gain(gp, m, s, grad=True)
    np.testing.assert_allclose(s @ K, moment_match(gp, m, s).cross_cov, atol=1e-12)
    # (a GP's weights are large, so a step of 1e-5 balances truncation and rounding)
    fdm, fdS = sym_fd(lambda a, b: gp_gain(gp, a, b)[0], m, s, h=1e-5)
    np.testing.assert_allclose(dK_dm, fdm, atol=1e-7)
    np.testing.assert_allclose(dK_dS, fdS, atol=1e-7)


# -- propagation with angles ----------------------------------------------------------------------
def pendulum_gp():
    """A GP model of a damped pendulum (state (theta, omega), theta = 0 upright, dt 0.1 s) that
    reads (omega, sin theta, cos theta, u)."""
    from pegtutor.pilco import DynamicsGP, policy_input

    rng = np.random.default_rng(5)
    x = np.column_stack([rng.uniform(-np.pi, np.pi, 150), rng.uniform(-4, 4, 150)])
    u = rng.uniform(-2, 2, (150, 1))
    dt = 0.1
    om = x[:, 1] + dt * (7.5 * np.sin(x[:, 0]) + 3 * u[:, 0] - 0.2 * x[:, 1])
    x1 = np.column_stack([x[:, 0] + dt * om, om])
    X = np.hstack([policy_input(x, (0,)), u])
    return DynamicsGP(seed=0).fit(X, x1 - x + 0.01 * rng.normal(size=x.shape))


@pytest.mark.slow
def test_rollout_with_an_angle_matches_monte_carlo_and_its_gradient_finite_differences():
    from pegtutor.pilco import rollout, simulate_gp
    from pegtutor.policies import RBFPolicy

    gp = pendulum_gp()
    policy = RBFPolicy.random(np.zeros(3), 1.0, 1, n_basis=5, u_max=2.0, weight_scale=1.0, seed=2)
    cost = TipCost([[0, 0, 1.0, 0], [0, 0, 0, 1.0]], [0.0, 1.0], width=0.7, angle_dims=(0,))
    m0, S0 = np.array([np.pi - 0.2, 0.0]), np.diag([0.05**2, 0.05**2])
    pred = rollout(gp, policy, cost, m0, S0, 8, grad=True, angle_dims=(0,))
    particles = simulate_gp(gp, policy, m0, S0, 8, n_particles=20000, seed=0, angle_dims=(0,))
    for t in (2, 5, 8):
        sd = np.sqrt(np.diag(pred.covs[t]))
        assert np.all(np.abs(particles[t].mean(0) - pred.means[t]) <= 0.2 * sd + 1e-3), t
        np.testing.assert_allclose(particles[t].std(0), sd, rtol=0.2)
    # five-point differences with a step of 1e-3: the predicted variances carry rounding of
    # ~1e-8 (a GP at its signal-to-noise limit), which smaller steps would amplify
    for start in (np.pi - 0.2, 0.5):  # hanging down, and near the top where the cost is steep
        m0 = np.array([start, 0.0])
        pred = rollout(gp, policy, cost, m0, S0, 8, grad=True, angle_dims=(0,))
        p0 = policy.params.copy()
        h, g = 1e-3, np.zeros(p0.size)
        for k in range(p0.size):
            e = np.zeros(p0.size)
            e[k] = h
            J = []
            for step in (2, 1, -1, -2):
                policy.params = p0 + step * e
                J.append(rollout(gp, policy, cost, m0, S0, 8, angle_dims=(0,)).J)
            g[k] = (-J[0] + 8 * J[1] - 8 * J[2] + J[3]) / (12 * h)
        policy.params = p0
        assert np.abs(pred.dJ - g).max() <= 1e-3 * np.abs(g).max(), start


def test_a_prediction_without_the_models_noise_matches_its_own_monte_carlo_and_gradient():
    """``noise=False`` (Deisenroth's code: the latent function only).  One step differs from
    the noisy one by exactly the GP's noise variance on the diagonal; over a horizon it
    matches Monte Carlo without the noise, and its gradient finite differences."""
    from pegtutor.pilco import propagate, rollout, simulate_gp
    from pegtutor.policies import RBFPolicy

    gp = pendulum_gp()
    policy = RBFPolicy.random(np.zeros(3), 1.0, 1, n_basis=5, u_max=2.0, weight_scale=1.0, seed=2)
    cost = TipCost([[0, 0, 1.0, 0], [0, 0, 0, 1.0]], [0.0, 1.0], width=0.7, angle_dims=(0,))
    m0, S0 = np.array([np.pi - 0.2, 0.0]), np.diag([0.05**2, 0.05**2])
    noisy = propagate(gp, policy, m0, S0, angle_dims=(0,))
    latent = propagate(gp, policy, m0, S0, angle_dims=(0,), noise=False)
    np.testing.assert_allclose(latent[0], noisy[0], rtol=0, atol=1e-14)
    np.testing.assert_allclose(noisy[1] - latent[1], np.diag(gp.noise_var), rtol=1e-9, atol=1e-15)
    pred = rollout(gp, policy, cost, m0, S0, 8, grad=True, angle_dims=(0,), noise=False)
    with_noise = rollout(gp, policy, cost, m0, S0, 8, angle_dims=(0,))
    assert np.all(np.diag(with_noise.covs[8]) > np.diag(pred.covs[8]))
    particles = simulate_gp(
        gp, policy, m0, S0, 8, n_particles=20000, seed=0, angle_dims=(0,), noise=False
    )
    for t in (2, 5, 8):
        sd = np.sqrt(np.diag(pred.covs[t]))
        assert np.all(np.abs(particles[t].mean(0) - pred.means[t]) <= 0.2 * sd + 1e-3), t
        np.testing.assert_allclose(particles[t].std(0), sd, rtol=0.2)
    p0 = policy.params.copy()
    h, g = 1e-3, np.zeros(p0.size)
    for k in range(p0.size):
        J = []
        for step in (2, 1, -1, -2):
            policy.params = p0 + step * h * np.eye(p0.size)[k]
            J.append(rollout(gp, policy, cost, m0, S0, 8, angle_dims=(0,), noise=False).J)
        g[k] = (-J[0] + 8 * J[1] - 8 * J[2] + J[3]) / (12 * h)
    policy.params = p0
    assert np.abs(pred.dJ - g).max() <= 1e-3 * np.abs(g).max()


def test_the_trig_moments_are_computed_once_a_step_for_cost_and_prediction(monkeypatch):
    """The tip cost of x_t and the step from x_t need the trig moments at the same Gaussian:
    they are computed once a step, in ``rollout`` and in a J chained from the public
    ``propagate`` and ``cost.expected`` alike (a learner's, exercise 11.pilco-loop), and both
    give the numbers that computing them afresh at every call gives, bit for bit.  The moments
    handed out twice are read-only."""
    import pegtutor.angles as angles
    import pegtutor.pilco as pilco
    from pegtutor.policies import RBFPolicy

    computed = {"n": 0}
    real = angles._trig_moments

    def counted(*args):
        computed["n"] += 1
        return real(*args)

    def J_chained(gp, policy, cost, m, S, T, angle_dims):
        P = policy.n_params
        dm, dS = np.zeros((2, P)), np.zeros((2, 2, P))
        J, dJ = cost.expected(m, S).mean, np.zeros(P)
        for _ in range(T):
            m, S, dm, dS, _ = pilco.propagate(gp, policy, m, S, dm, dS, angle_dims)
            e = cost.expected(m, S, grad=True)
            J, dJ = J + e.mean, dJ + e.dm @ dm + np.einsum("ij,ijp->p", e.dS, dS)
        return J, dJ

    remembered = angles.trig_moments_unchecked

    def afresh(*args, **kwargs):  # forget the last moments before every call
        monkeypatch.setattr(angles, "_LAST", (None, None))
        return remembered(*args, **kwargs)

    monkeypatch.setattr(angles, "_trig_moments", counted)
    gp = pendulum_gp()
    policy = RBFPolicy.random(np.zeros(3), 1.0, 1, n_basis=5, u_max=2.0, weight_scale=1.0, seed=2)
    cost = TipCost([[0, 0, 1.0, 0], [0, 0, 0, 1.0]], [0.0, 1.0], width=0.7, angle_dims=(0,))
    m0, S0 = np.array([np.pi - 0.2, 0.0]), np.diag([0.05**2, 0.05**2])
    T = 8
    runs, counts = {}, {}
    for fresh in (False, True):
        if fresh:
            monkeypatch.setattr(angles, "trig_moments_unchecked", afresh)
            monkeypatch.setattr(pilco.propagation, "trig_moments_unchecked", afresh)
        computed["n"] = 0
        runs[fresh] = pilco.rollout(
            gp, policy, cost, m0, S0, T, grad=True, var=True, angle_dims=(0,)
        )
        counts["rollout", fresh] = computed["n"]
        computed["n"] = 0
        runs["J", fresh] = J_chained(gp, policy, cost, m0, S0, T, (0,))
        counts["J", fresh] = computed["n"]
    # the chained J's first cost asks for no derivatives, the first step does: one more
    assert (counts["rollout", False], counts["J", False]) == (T + 1, T + 2)
    assert counts["rollout", True] == counts["J", True] == 2 * T + 1
    for field in ("means", "covs", "cost_means", "cost_vars", "dJ"):
        np.testing.assert_array_equal(getattr(runs[False], field), getattr(runs[True], field))
    assert runs[False].J == runs[True].J
    assert runs["J", False][0] == runs["J", True][0]
    np.testing.assert_array_equal(runs["J", False][1], runs["J", True][1])
    np.testing.assert_allclose(runs["J", False][1], runs[False].dJ, rtol=1e-12, atol=1e-15)
    tm = angles.trig_moments_unchecked(m0, S0, (0,), grad=True)
    with pytest.raises(ValueError, match="read-only"):
        tm.cov[0, 0] = 1.0
