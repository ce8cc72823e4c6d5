"""The FITC sparse GP: predictions against a dense computation of the FITC equations, the
limit Xu = X against the full GP, moment matching against Monte Carlo and its derivatives
against finite differences, and PILCO's use of it beyond max_data."""

import numpy as np
import pytest

from pegtutor.gp import GaussianProcess, se_ard_kernel
from pegtutor.moment_matching import (
    moment_match,
    monte_carlo_moments,
    sample_outputs,
    z_scores,
)
from pegtutor.sparse_gp import SparseGP, fitc_evidence, optimise_pseudo_inputs

D, E = 3, 2
ELL = np.array([[0.9, 1.3, 2.0], [1.5, 0.8, 1.1]])
SF = np.array([0.8, 0.5])
SN = np.array([0.01, 0.02])


def _truth(X):
    return np.column_stack([np.sin(X[:, 0]) + 0.3 * X[:, 1], np.cos(X[:, 1]) * X[:, 2]])


@pytest.fixture(scope="module")
def data():
    rng = np.random.default_rng(0)
    X = rng.uniform(-2, 2, (150, D))
    Y = _truth(X) + 0.05 * rng.standard_normal((150, E))
    Xu = rng.uniform(-2, 2, (25, D))
    return X, Y, Xu


@pytest.fixture(scope="module")
def sgp(data):
    X, Y, Xu = data
    return SparseGP(ridge=1e-8).condition(X, Y, Xu, ELL, SF, SN)


def _dense_fitc(X, y, Xu, Xs, ell, sf, sn, ridge):
    """FITC as a GP with the modified prior Q_ff + diag(K_ff - Q_ff) (Snelson & Ghahramani):
    n x n inverses, no Woodbury identity."""
    Kuu = se_ard_kernel(Xu, Xu, ell, sf) + ridge * sf * np.eye(len(Xu))
    Kuu_inv = np.linalg.inv(Kuu)
    Kfu = se_ard_kernel(X, Xu, ell, sf)
    Ksu = se_ard_kernel(Xs, Xu, ell, sf)
    Qff = Kfu @ Kuu_inv @ Kfu.T
    Qsf = Ksu @ Kuu_inv @ Kfu.T
    C = Qff + np.diag(sf - np.diag(Qff) + sn)
    mean = Qsf @ np.linalg.solve(C, y)
    var = sf - np.einsum("ij,ji->i", Qsf, np.linalg.solve(C, Qsf.T))
    return mean, var


def test_predictions_match_a_dense_computation_of_the_fitc_equations(data, sgp):
    X, Y, Xu = data
    Xs = np.random.default_rng(1).uniform(-2.5, 2.5, (40, D))
    mean, var = sgp.predict(Xs, noise=False)
    _, var_y = sgp.predict(Xs)
    for a in range(E):
        m_ref, v_ref = _dense_fitc(X, Y[:, a], Xu, Xs, ELL[a], SF[a], SN[a], 1e-8)
        np.testing.assert_allclose(mean[:, a], m_ref, rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(var[:, a], v_ref, rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(var_y[:, a], v_ref + SN[a], rtol=1e-6, atol=1e-8)


def test_with_the_training_inputs_as_pseudo_inputs_fitc_is_the_full_gp():
    rng = np.random.default_rng(2)
    X = rng.uniform(-2, 2, (40, D))
    Y = _truth(X) + 0.05 * rng.standard_normal((40, E))
    full = GaussianProcess().set_data(X, Y)
    full.lengthscales, full.signal_var, full.noise_var = ELL, SF, SN
    sparse = SparseGP(ridge=0.0).condition(X, Y, X, ELL, SF, SN)
    Xs = rng.uniform(-2.5, 2.5, (30, D))
    for a, b in zip(sparse.predict(Xs), full.predict(Xs), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-7, atol=1e-9)
    m, S = np.array([0.3, -0.4, 0.5]), np.diag([0.3, 0.2, 0.4]) + 0.05
    ms, mf = moment_match(sparse, m, S), moment_match(full, m, S)
    for key in ("mean", "cov", "cross_cov"):
        np.testing.assert_allclose(getattr(ms, key), getattr(mf, key), rtol=1e-6, atol=1e-9)
    # and fit() with n <= n_pseudo takes every training input as a pseudo-input
    fitted = SparseGP(n_pseudo=50, seed=0, n_restarts=0).fit(X, Y)
    np.testing.assert_array_equal(fitted.Xu_, X)


def test_moment_matching_of_the_sparse_gp_matches_monte_carlo(sgp):
    m = np.array([0.4, -0.3, 0.6])
    A = np.array([[0.5, 0.1, 0.0], [0.0, 0.4, 0.1], [0.2, 0.0, 0.3]])
    S = A @ A.T
    mm = moment_match(sgp, m, S)
    x, y = sample_outputs(sgp, m, S, 40000, seed=3)
    z = z_scores(mm, monte_carlo_moments(x, y))
    for key, values in z.items():
        assert np.all(np.abs(values) < 4.0), (key, values)


def test_moment_matching_derivatives_match_finite_differences(sgp):
    m = np.array([0.4, -0.3, 0.6])
    A = np.array([[0.5, 0.1, 0.0], [0.0, 0.4, 0.1], [0.2, 0.0, 0.3]])
    S = A @ A.T
    mm = moment_match(sgp, m, S, grad=True)
    h = 1e-6
    keys = {"mean": "mean", "cov": "cov", "cross_cov": "cross"}
    for d in range(D):
        e = np.zeros(D)
        e[d] = h
        up, dn = moment_match(sgp, m + e, S), moment_match(sgp, m - e, S)
        for key in keys:
            fd = (getattr(up, key) - getattr(dn, key)) / (2 * h)
            np.testing.assert_allclose(getattr(mm, f"d{keys[key]}_dm")[..., d], fd, atol=1e-6)
    for i in range(D):
        for j in range(i, D):
            dS = np.zeros((D, D))
            dS[i, j] = dS[j, i] = h
            up, dn = moment_match(sgp, m, S + dS), moment_match(sgp, m, S - dS)
            factor = 1.0 if i == j else 2.0  # the symmetric convention of moment_matching
            for key in keys:
                fd = (getattr(up, key) - getattr(dn, key)) / (2 * h)
                np.testing.assert_allclose(
                    factor * getattr(mm, f"d{keys[key]}_dS")[..., i, j], fd, atol=1e-6
                )


def test_the_gain_of_angles_reads_the_pseudo_inputs(sgp):
    """pegtutor.angles.gp_gain (Cov[x, f] = S K for angles) on a sparse GP: K is the
    transposed derivative of the mean, here by central finite differences."""
    from pegtutor.angles import gp_gain

    m, S = np.array([0.4, -0.3, 0.6]), np.diag([0.2, 0.3, 0.1])
    K, _, _ = gp_gain(sgp, m, S)
    h = 1e-6
    fd = np.array(
        [
            (moment_match(sgp, m + h * e, S).mean - moment_match(sgp, m - h * e, S).mean) / (2 * h)
            for e in np.eye(D)
        ]
    )
    np.testing.assert_allclose(K, fd, atol=1e-7)


def test_the_sparse_gp_remembers_a_region_that_a_window_forgets():
    """Data from two separate regions, the older first: a full GP on the newest M points
    (the sliding window) forgets the first region, FITC with M pseudo-inputs does not."""
    rng = np.random.default_rng(4)
    X1 = rng.uniform(-3, -1, (120, 1))
    X2 = rng.uniform(1, 3, (120, 1))
    X = np.vstack([X1, X2])
    Y = np.sin(2 * X) + 0.05 * rng.standard_normal(X.shape)
    M = 40
    window = GaussianProcess(seed=0, n_restarts=0).fit(X[-M:], Y[-M:])
    xs = np.linspace(-3, -1, 50)[:, None]
    err_window = np.sqrt(np.mean((window.predict(xs)[0] - np.sin(2 * xs)) ** 2))
    for choice in ("kmeans", "subset"):
        sparse = SparseGP(n_pseudo=M, seed=0, n_restarts=0, pseudo_inputs=choice).fit(X, Y)
        assert sparse.Xu_.shape == (M, 1) and np.any(sparse.Xu_ < 0)  # pseudo-inputs in both
        err_sparse = np.sqrt(np.mean((sparse.predict(xs)[0] - np.sin(2 * xs)) ** 2))
        assert err_sparse < 0.1 < err_window, (choice, err_sparse, err_window)


def test_save_and_load_give_identical_predictions(tmp_path, sgp):
    sgp.save(tmp_path / "sgp.npz")
    again = SparseGP.load(tmp_path / "sgp.npz")
    Xs = np.random.default_rng(5).uniform(-2, 2, (10, D))
    for a, b in zip(again.predict(Xs), sgp.predict(Xs), strict=True):
        np.testing.assert_array_equal(a, b)


def test_bad_input_raises(data):
    X, Y, Xu = data
    with pytest.raises(ValueError, match="n_pseudo"):
        SparseGP(n_pseudo=0)
    with pytest.raises(ValueError, match="pseudo_inputs"):
        SparseGP(pseudo_inputs="grid")
    with pytest.raises(ValueError, match="ridge"):
        SparseGP(ridge=-1.0)
    with pytest.raises(ValueError, match="Xu"):
        SparseGP().condition(X, Y, Xu[:, :2], ELL, SF, SN)
    with pytest.raises(ValueError, match="lengthscales"):
        SparseGP().condition(X, Y, Xu, -ELL, SF, SN)
    with pytest.raises(ValueError, match="no data"):
        SparseGP().predict(Xu)


# ---------------------------------------------------------------------------- the evidence
def test_fitc_evidence_matches_a_dense_gaussian_log_density(data):
    X, Y, Xu = data
    for a in range(E):
        value, _ = fitc_evidence(X, Y[:, a], Xu, ELL[a], SF[a], SN[a], ridge=1e-8, grad=False)
        Kuu = se_ard_kernel(Xu, Xu, ELL[a], SF[a]) + 1e-8 * SF[a] * np.eye(len(Xu))
        Kfu = se_ard_kernel(X, Xu, ELL[a], SF[a])
        Qff = Kfu @ np.linalg.solve(Kuu, Kfu.T)
        C = Qff + np.diag(SF[a] - np.diag(Qff) + SN[a])
        y = Y[:, a]
        dense = 0.5 * (
            np.linalg.slogdet(C)[1] + y @ np.linalg.solve(C, y) + len(y) * np.log(2 * np.pi)
        )
        assert value == pytest.approx(dense, rel=1e-9)


def test_fitc_evidence_gradient_matches_finite_differences(data):
    X, Y, Xu = data
    X, Xu = X[:60], Xu[:8]
    _, g = fitc_evidence(X, Y[:60, 0], Xu, ELL[0], SF[0], SN[0])
    fd = np.empty_like(Xu)
    h = 1e-6
    for j, d in np.ndindex(*Xu.shape):
        step = np.zeros_like(Xu)
        step[j, d] = h
        up = fitc_evidence(X, Y[:60, 0], Xu + step, ELL[0], SF[0], SN[0], grad=False)[0]
        down = fitc_evidence(X, Y[:60, 0], Xu - step, ELL[0], SF[0], SN[0], grad=False)[0]
        fd[j, d] = (up - down) / (2 * h)
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-6 * np.abs(g).max())


def test_moving_the_pseudo_inputs_raises_the_evidence_and_fits_better(data):
    X, Y, _ = data
    rng = np.random.default_rng(3)
    start = X[rng.choice(len(X), 10, replace=False)]

    def total(U):
        return sum(
            fitc_evidence(X, Y[:, a], U, ELL[a], SF[a], SN[a], grad=False)[0] for a in range(E)
        )

    moved = optimise_pseudo_inputs(X, Y, start, ELL, SF, SN, max_iter=200)
    assert total(moved) < total(start) - 5.0
    Xs = rng.uniform(-2, 2, (400, D))
    errors = [
        np.mean((SparseGP().condition(X, Y, U, ELL, SF, SN).predict(Xs)[0] - _truth(Xs)) ** 2)
        for U in (start, moved)
    ]
    assert errors[1] < 0.8 * errors[0]


def test_the_evidence_fit_uses_all_the_data_and_starts_from_the_last_model(data):
    X, Y, _ = data
    full = GaussianProcess(n_restarts=0, seed=0).fit(X, Y)
    sgp = SparseGP(n_pseudo=20, seed=0, pseudo_inputs="evidence", pseudo_max_iter=30, n_restarts=0)
    sgp.fit(X, Y)
    # hyperparameters of the full GP on all 150 points (the same optimum), not of a subset
    np.testing.assert_allclose(sgp.lengthscales, full.lengthscales, rtol=1e-3)
    subset = SparseGP(n_pseudo=20, seed=0, pseudo_inputs="subset", n_restarts=0).fit(X, Y)
    assert not np.allclose(subset.lengthscales, full.lengthscales, rtol=0.05)
    # a refit from the last model starts its pseudo-inputs where they were
    again = SparseGP(
        n_pseudo=20, seed=1, pseudo_inputs="evidence", pseudo_max_iter=1, n_restarts=0
    ).fit(X, Y, init=sgp)
    cold = SparseGP(n_pseudo=20, seed=1, pseudo_inputs="evidence", pseudo_max_iter=1, n_restarts=0)
    assert np.abs(cold.fit(X, Y).Xu_ - sgp.Xu_).max() > np.abs(again.Xu_ - sgp.Xu_).max()
    with pytest.raises(ValueError, match="init"):
        SparseGP(n_pseudo=20).fit(X, Y, init="last")
    with pytest.raises(ValueError, match="pseudo_max_iter"):
        SparseGP(pseudo_max_iter=0)
    with pytest.raises(ValueError, match="Xu"):
        optimise_pseudo_inputs(X, Y, X[:5, :2], ELL, SF, SN)
    with pytest.raises(ValueError, match="lengthscales"):
        optimise_pseudo_inputs(X, Y, X[:5], -ELL, SF, SN)
    with pytest.raises(ValueError, match="max_iter"):
        optimise_pseudo_inputs(X, Y, X[:5], ELL, SF, SN, max_iter=0)


# ---------------------------------------------------------------------------- PILCO
def test_pilco_validates_n_pseudo():
    from pegtutor.costs import SaturatingCost
    from pegtutor.pilco import PILCO
    from pegtutor.policies import LinearPolicy
    from pegtutor.puck import PuckEnv

    env = PuckEnv()
    pol = LinearPolicy.zeros(env.observation_space.shape[0], env.action_space.shape[0])
    cost = SaturatingCost(env.target, width=0.25)
    for bad in (5, 12.5, 400):
        with pytest.raises(ValueError, match="n_pseudo"):
            PILCO(env, pol, cost, 30, max_data=300, n_pseudo=bad)


def _puck_agent(**kwargs):
    from pegtutor.costs import SaturatingCost
    from pegtutor.pilco import PILCO
    from pegtutor.policies import LinearPolicy
    from pegtutor.puck import PuckEnv

    env = PuckEnv()
    D_, F_ = env.observation_space.shape[0], env.action_space.shape[0]
    settings = dict(seed=0, progress=False, n_restarts=0, max_iter=50, gp_n_restarts=0)
    return PILCO(
        env,
        LinearPolicy.zeros(D_, F_, u_max=1.0),
        SaturatingCost(env.target, width=0.25),
        horizon=30,
        **{**settings, **kwargs},
    )


def test_pilco_beyond_max_data_fits_a_sparse_model_on_all_data(tmp_path):
    from pegtutor.pilco import PILCO

    agent = _puck_agent(max_data=20, n_pseudo=20, n_random_trials=2)
    agent.run(0)  # the two random trials only
    agent.start_distribution()
    X, _ = agent.training_set()
    assert len(X) == 60  # nothing dropped
    gp = agent.fit_model()
    assert isinstance(gp, SparseGP) and gp.Xu_.shape == (20, X.shape[1])
    np.testing.assert_array_equal(gp.X_, agent.X)
    # the pseudo-inputs (k-means centres) sit among the data of both trials
    scaled = (agent.X[:, None, :] - gp.Xu_[None]) / agent.X.std(0).clip(1e-12)
    nearest = np.argmin((scaled**2).sum(-1), axis=0)
    assert set(agent.trial_of[nearest]) == {0, 1}
    window = _puck_agent(max_data=20)
    assert len(window.training_set()[0]) == 0
    agent.save(tmp_path / "run")
    again = PILCO.load(tmp_path / "run", env=agent.env, progress=False)
    assert isinstance(again.gp, SparseGP) and again.n_pseudo == 20
    np.testing.assert_array_equal(again.predict().means, agent.predict().means)


def test_pilco_can_fit_its_sparse_model_as_the_original_train_m():
    agent = _puck_agent(
        max_data=20, n_pseudo=20, n_random_trials=2, pseudo_inputs="evidence", gp_warm_start=True
    )
    agent.run(0)
    first = agent.fit_model()
    assert isinstance(first, SparseGP) and first.pseudo_inputs == "evidence"
    full = GaussianProcess(n_restarts=0, seed=0, max_lengthscale=30.0).fit(agent.X, agent.Y)
    np.testing.assert_allclose(first.lengthscales, full.lengthscales, rtol=1e-2)
    start = agent.X[np.sort(np.random.default_rng(agent.seed * 1000).choice(60, 20, False))]
    assert not np.allclose(first.Xu_, start)  # moved from the random subset
    second = agent.fit_model()  # refitted from the first: it starts where that one ended
    assert np.abs(second.Xu_ - first.Xu_).max() < np.abs(first.Xu_ - start).max()
    with pytest.raises(ValueError, match="pseudo_inputs"):
        _puck_agent(pseudo_inputs="grid")


@pytest.mark.slow
def test_pilco_with_a_sparse_model_beyond_max_data_learns_the_puck():
    agent = _puck_agent(max_data=25, n_pseudo=25)
    agent.run(1)  # the learned trial plans on a FITC model of the random trial's 30 steps
    assert isinstance(agent.gp, SparseGP) and agent.gp.X_.shape == (30, 6)
    assert agent.history[-1].success, [r.real_cost for r in agent.history]


def test_the_policy_gradient_through_a_sparse_model_with_angles_matches_finite_differences():
    """Pendulum-v1 (one angle) with n_pseudo: dJ/dpsi of the long-term prediction through the
    FITC model against a five-point stencil along three random directions of psi."""
    from pegtutor.benchmarks import pendulum_swingup
    from pegtutor.pilco import PILCO, rollout

    b = pendulum_swingup()
    kwargs = {**b.pilco_kwargs, "max_data": 10, "n_pseudo": 10, "n_random_trials": 2}
    agent = PILCO(b.make_env(0), b.make_policy(0), b.cost, 8, seed=0, progress=False, **kwargs)
    agent.run(0)
    agent.start_distribution()
    gp = agent.fit_model()
    assert isinstance(gp, SparseGP) and gp.X_.shape[0] == 16
    policy, p0 = agent.policy, agent.policy.params.copy()

    def J(p):
        policy.params = p
        return rollout(gp, policy, b.cost, agent.m0, agent.start_cov, 8, angle_dims=(0,)).J

    policy.params = p0
    dJ = rollout(gp, policy, b.cost, agent.m0, agent.start_cov, 8, grad=True, angle_dims=(0,)).dJ
    h = 1e-3
    for v in np.random.default_rng(6).standard_normal((3, p0.size)):
        v /= np.linalg.norm(v)
        fd = (-J(p0 + 2 * h * v) + 8 * J(p0 + h * v) - 8 * J(p0 - h * v) + J(p0 - 2 * h * v)) / (
            12 * h
        )
        assert abs(dJ @ v - fd) <= 1e-5 * max(abs(fd), np.linalg.norm(dJ)), (dJ @ v, fd)


def test_both_gps_answer_the_one_interface(tmp_path):
    """GaussianProcess and SparseGP are GPModels: the weights sit on X_ / Xu_, the shared
    save/load round-trips each to the same predictions and names a damaged file."""
    from pegtutor.gp_interface import GPModel
    from pegtutor.storage import DamagedFileError, write_npz

    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (30, 2))
    Y = np.sin(X[:, :1]) + 0.01 * rng.normal(size=(30, 1))
    full = GaussianProcess(n_restarts=0, seed=0).fit(X, Y)
    sparse = SparseGP(8, seed=0).fit(X, Y)
    assert full.weight_inputs_ is full.X_ and sparse.weight_inputs_ is sparse.Xu_
    for gp in (full, sparse):
        assert isinstance(gp, GPModel) and (gp.n_inputs, gp.n_outputs) == (2, 1)
        gp.save(tmp_path / "gp.npz")
        back = type(gp).load(tmp_path / "gp.npz")
        np.testing.assert_array_equal(back.predict(X[:5])[0], gp.predict(X[:5])[0])
    write_npz(tmp_path / "bad.npz", X=X)
    with pytest.raises(DamagedFileError, match=r"bad\.npz.*not a saved sparse GP"):
        SparseGP.load(tmp_path / "bad.npz")
    with pytest.raises(ValueError, match="sparse GP has no data yet"):
        _ = SparseGP(8).n_inputs
