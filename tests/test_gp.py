"""Tests of pegtutor.gp against scikit-learn, finite differences and known answers."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, WhiteKernel
from sklearn.gaussian_process.kernels import ConstantKernel as C
from threadpoolctl import threadpool_limits

from pegtutor.gp import GaussianProcess
from pegtutor.gp_kernel import JitterWarning, log_evidence, sample_prior, se_ard_kernel


def toy_data(n=40, D=3, E=2, noise=0.1, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-2, 2, size=(n, D))
    W = rng.standard_normal((D, E))
    Y = np.sin(X @ W) + noise * rng.standard_normal((n, E))
    return X, Y


def sklearn_gp(X, y, ell, sf, sn, optimizer=None, restarts=0):
    kernel = C(sf, (1e-5, 1e5)) * RBF(ell, (1e-5, 1e5)) + WhiteKernel(sn, (1e-5, 1e5))
    with threadpool_limits(1, "blas"):  # small matrices: threads only slow a busy machine
        return _fit_sklearn(kernel, X, y, optimizer, restarts)


def _fit_sklearn(kernel, X, y, optimizer, restarts):
    return GaussianProcessRegressor(
        kernel,
        alpha=0.0,
        optimizer=optimizer,
        normalize_y=False,
        n_restarts_optimizer=restarts,
        random_state=0,
    ).fit(X, y)


def gp_with(X, Y, ell, sf, sn):
    gp = GaussianProcess().set_data(X, Y)
    gp.lengthscales, gp.signal_var, gp.noise_var = ell, sf, sn
    return gp


HYPERS = (np.array([[0.7, 1.3, 2.0], [1.1, 0.4, 0.9]]), np.array([1.5, 0.6]), np.array([0.02, 0.1]))


def test_kernel_matches_definition():
    rng = np.random.default_rng(1)
    A, B = rng.standard_normal((5, 3)), rng.standard_normal((4, 3))
    ell, sf = np.array([0.5, 1.0, 2.0]), 1.7
    d = (A[:, None, :] - B[None, :, :]) / ell
    expected = sf * np.exp(-0.5 * (d**2).sum(-1))
    np.testing.assert_allclose(se_ard_kernel(A, B, ell, sf), expected, rtol=1e-13)


def test_predict_and_evidence_equal_sklearn():
    X, Y = toy_data()
    Xs = np.random.default_rng(2).uniform(-2.5, 2.5, size=(25, 3))
    ell, sf, sn = HYPERS
    gp = gp_with(X, Y, ell, sf, sn)
    mean, var = gp.predict(Xs)  # noisy y
    mean_f, var_f = gp.predict(Xs, noise=False)
    lml = gp.log_marginal_likelihood(per_output=True)
    for a in range(2):
        sk = sklearn_gp(X, Y[:, a], ell[a], sf[a], sn[a])
        m_sk, s_sk = sk.predict(Xs, return_std=True)
        np.testing.assert_allclose(mean[:, a], m_sk, rtol=0, atol=1e-8)
        np.testing.assert_allclose(var[:, a], s_sk**2, rtol=0, atol=1e-8)
        np.testing.assert_allclose(var_f[:, a], s_sk**2 - sn[a], rtol=0, atol=1e-8)
        np.testing.assert_allclose(mean_f[:, a], m_sk, rtol=0, atol=1e-8)
        assert abs(lml[a] - sk.log_marginal_likelihood_value_) < 1e-8
        assert abs(log_evidence(X, Y[:, a], ell[a], sf[a], sn[a]) - lml[a]) < 1e-10
    assert abs(gp.log_marginal_likelihood() - lml.sum()) < 1e-12


def test_evidence_gradient_equals_finite_differences():
    X, Y = toy_data(n=30)
    y = Y[:, 0]
    theta = np.log(np.r_[0.7, 1.3, 2.0, 1.5, 0.05])

    def f(t):
        return log_evidence(X, y, np.exp(t[:3]), np.exp(t[3]), np.exp(t[4]), grad=True)

    _, g = f(theta)
    h = 1e-5
    num = np.array([(f(theta + h * e)[0] - f(theta - h * e)[0]) / (2 * h) for e in np.eye(5)])
    assert np.max(np.abs(g - num) / np.maximum(np.abs(num), 1.0)) < 1e-6


@pytest.mark.parametrize("seed", [3, 5, 7, 8])
def test_fit_reaches_at_least_sklearns_evidence(seed):
    """Wherever scikit-learn's optimum lies within our bounds, we reach its evidence."""
    X, Y = toy_data(n=50, seed=seed)
    gp = GaussianProcess(n_restarts=2, seed=0).fit(X, Y)
    ours = gp.log_marginal_likelihood(per_output=True)
    compared = 0
    for a in range(2):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sk = sklearn_gp(X, Y[:, a], X.std(0), 1.0, 0.1, optimizer="fmin_l_bfgs_b", restarts=2)
        params = sk.kernel_.get_params()
        ell = params["k1__k2__length_scale"]
        snr2 = params["k1__k1__constant_value"] / params["k2__noise_level"]
        if np.all(ell <= gp.max_lengthscale * X.std(0)) and snr2 <= gp.max_snr**2:
            compared += 1
            assert ours[a] >= sk.log_marginal_likelihood_value_ - 1e-6
    assert compared >= 1  # (else sklearn's optimum used its wider box: nothing to compare)


def test_fit_respects_the_signal_to_noise_and_length_scale_limits():
    rng = np.random.default_rng(9)
    X = rng.uniform(-1, 1, size=(60, 3))
    Y = X @ np.array([[1.0], [0.5], [0.0]])  # noise-free and linear: the fit wants to run off
    gp = GaussianProcess(seed=0).fit(X, Y)
    assert np.sqrt(gp.signal_var / gp.noise_var)[0] <= 500 * (1 + 1e-9)
    assert np.all(gp.lengthscales <= 1000 * X.std(0) * (1 + 1e-9))
    assert gp.lengthscales[0, 2] > 100 * gp.lengthscales[0, 0]  # x_3 is still switched off
    loose = GaussianProcess(seed=0, max_snr=1e4).fit(X, Y)
    assert np.sqrt(loose.signal_var / loose.noise_var)[0] > 500
    with pytest.raises(ValueError, match="exceed 1"):
        GaussianProcess(max_snr=0.5)


def test_fit_is_seeded_and_recovers_noise_level():
    X, Y = toy_data(n=120, noise=0.1, seed=4)
    a = GaussianProcess(seed=7).fit(X, Y)
    b = GaussianProcess(seed=7).fit(X, Y)
    np.testing.assert_array_equal(a.lengthscales, b.lengthscales)
    # the generating noise variance is 0.01
    assert np.all((a.noise_var > 0.004) & (a.noise_var < 0.025))


def test_ard_switches_off_an_irrelevant_input():
    rng = np.random.default_rng(5)
    X = rng.uniform(-2, 2, size=(80, 2))
    Y = np.sin(2 * X[:, :1]) + 0.05 * rng.standard_normal((80, 1))  # ignores X[:, 1]
    gp = GaussianProcess(seed=0).fit(X, Y)
    assert gp.lengthscales[0, 1] > 20 * gp.lengthscales[0, 0]


def test_setting_hyperparameters_refreshes_the_factors():
    X, Y = toy_data()
    ell, sf, sn = HYPERS
    gp = GaussianProcess().set_data(X, Y)
    before = gp.beta_.copy()
    gp.lengthscales, gp.signal_var, gp.noise_var = ell, sf, sn
    fresh = gp_with(X, Y, ell, sf, sn)
    assert not np.allclose(before, gp.beta_)
    np.testing.assert_allclose(gp.beta_, fresh.beta_, rtol=1e-12)
    for a in range(2):
        K = se_ard_kernel(X, X, ell[a], sf[a]) + sn[a] * np.eye(len(X))
        np.testing.assert_allclose(gp.L_[a] @ gp.L_[a].T, K, atol=1e-12)
        np.testing.assert_allclose(gp.Kinv_[a], np.linalg.inv(K), rtol=1e-8, atol=1e-8)
        np.testing.assert_allclose(gp.beta_[a], np.linalg.solve(K, Y[:, a]), rtol=1e-8, atol=1e-10)
    with pytest.raises(ValueError):
        gp.lengthscales[0, 0] = 3.0  # read-only: assign a new array instead
    gp.lengthscales = 2.0  # broadcasts to (E, D)
    assert gp.lengthscales.shape == (2, 3)


def test_fit_without_optimising_keeps_data_scaled_defaults():
    X, Y = toy_data()
    gp = GaussianProcess().fit(X, Y, optimize=False)
    np.testing.assert_allclose(gp.lengthscales[1], X.std(0))
    np.testing.assert_allclose(gp.signal_var, (Y**2).mean(0))


def test_bad_input_raises_clear_errors():
    X, Y = toy_data()
    gp = GaussianProcess()
    with pytest.raises(ValueError, match="no data"):
        gp.predict(X)
    with pytest.raises(ValueError, match="same number of rows"):
        gp.fit(X, Y[:-1])
    with pytest.raises(ValueError, match="NaN"):
        gp.fit(np.where(X > 1.9, np.nan, X), Y)
    with pytest.raises(ValueError, match="2-D"):
        gp.fit(X[None], Y)
    with pytest.raises(ValueError, match="at least 2"):
        gp.fit(X[:1], Y[:1])
    gp.set_data(X, Y)
    with pytest.raises(ValueError, match="columns"):
        gp.predict(np.zeros((3, 4)))
    with pytest.raises(ValueError, match="positive"):
        gp.noise_var = [0.1, -1.0]
    with pytest.raises(ValueError, match="shape"):
        gp.lengthscales = np.ones((3, 3))
    with pytest.raises(ValueError, match="whole number"):
        GaussianProcess(n_restarts=-1)


def test_cholesky_failure_adds_jitter_with_warning():
    X = np.repeat(np.linspace(0, 1, 10)[:, None], 2, axis=0)  # every input twice
    Y = np.sin(X)
    gp = GaussianProcess().set_data(X, Y)
    gp.noise_var = 1e-300
    with pytest.warns(JitterWarning, match="jitter"):
        mean, _ = gp.predict(np.array([[0.5]]), noise=False)
    assert np.all(np.isfinite(mean)) and abs(mean[0, 0] - np.sin(0.5)) < 1e-2


def test_save_and_load_round_trip(tmp_path):
    X, Y = toy_data()
    gp = gp_with(X, Y, *HYPERS)
    path = tmp_path / "gp.npz"
    gp.save(path)
    with np.load(path, allow_pickle=False) as f:
        assert set(f.files) >= {"X", "Y", "lengthscales", "signal_var", "noise_var"}
    back = GaussianProcess.load(path)
    Xs = X[:5] + 0.1
    for u, v in zip(gp.predict(Xs), back.predict(Xs), strict=True):
        np.testing.assert_array_equal(u, v)


def test_a_warm_start_begins_where_the_last_fit_ended():
    X, Y = toy_data(n=30)
    first = GaussianProcess(n_restarts=0, warm_start=True).fit(X, Y)
    optimum = first.lengthscales.copy(), first.signal_var.copy(), first.noise_var.copy()
    # one L-BFGS-B step from the optimum stays there; one step from the default does not
    first.max_iter = 1
    first.fit(X, Y)
    cold = GaussianProcess(n_restarts=0, max_iter=1).fit(X, Y)
    for warm_value, cold_value, value in zip(
        (first.lengthscales, first.signal_var, first.noise_var),
        (cold.lengthscales, cold.signal_var, cold.noise_var),
        optimum,
        strict=True,
    ):
        np.testing.assert_allclose(warm_value, value, rtol=1e-3)
        assert not np.allclose(cold_value, value, rtol=1e-3)
    # new data with another input dimension: back to the data-scaled default, no error
    first.fit(X[:, :2], Y)
    assert first.lengthscales.shape == (2, 2)
    with pytest.raises(ValueError, match="warm_start"):
        GaussianProcess(warm_start=1)


def test_a_saved_gp_keeps_its_warm_start(tmp_path):
    X, Y = toy_data(n=20)
    for warm in (False, True):
        GaussianProcess(warm_start=warm).set_data(X, Y).save(tmp_path / "gp.npz")
        assert GaussianProcess.load(tmp_path / "gp.npz").warm_start is warm
    old = GaussianProcess().set_data(X, Y).to_arrays()
    old["settings"] = old["settings"][:3]  # a file from before warm_start
    assert GaussianProcess.from_arrays(old).warm_start is False


def test_samples_have_the_predicted_moments():
    X, Y = toy_data(n=15, D=1, E=1)
    gp = gp_with(X, Y, 0.8, 1.0, 0.01)
    Xs = np.linspace(-2, 2, 7)[:, None]
    draws = gp.sample_posterior(Xs, n_samples=20000, seed=0)
    mean, var = gp.predict(Xs, noise=False)
    se = np.sqrt(var[:, 0] / 20000)
    assert np.all(np.abs(draws.mean(0) - mean[:, 0]) < 5 * se + 1e-9)
    np.testing.assert_allclose(draws.var(0), var[:, 0], rtol=0.05, atol=1e-6)
    prior = sample_prior(Xs, [0.8], 2.0, n_samples=20000, seed=1)
    np.testing.assert_allclose(np.cov(prior.T), se_ard_kernel(Xs, Xs, [0.8], 2.0), atol=0.1)


def test_plot_relevance_shows_length_scales_in_units_of_the_input_spread():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pegtutor.gp import plot_relevance

    X = np.c_[np.linspace(-1, 1, 11), np.linspace(0, 10, 11)]  # spreads differ by 5x
    gp = GaussianProcess().set_data(X, np.zeros((11, 2)))
    gp.lengthscales = np.array([[X[:, 0].std(), 100 * X[:, 1].std()], [5.0, 5.0]])
    ax = plot_relevance(gp, ["a", "b"], ["f", "g"])
    image = ax.images[0].get_array()
    expected = np.log10([[1.0, 100.0], [5.0 / X[:, 0].std(), 5.0 / X[:, 1].std()]])
    np.testing.assert_allclose(image, expected)
    assert sorted(t.get_text() for t in ax.texts) == sorted(["1", "100", "8", "2"])
    with pytest.raises(ValueError, match="names"):
        plot_relevance(gp, ["a"], ["f", "g"])
    plt.close("all")


def test_evidence_landscape_peaks_at_the_fitted_length_scale():
    """The fit maximises the evidence jointly, so along the length scale alone (the other two
    hyperparameters at their fitted values) the curve must peak at the fitted length scale."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pegtutor.gp import plot_evidence_landscape
    from pegtutor.systems import toy_regression

    X, Y = toy_regression(20, noise_std=0.1, seed=0)
    gp = GaussianProcess(seed=0).fit(X, Y)
    ells = np.logspace(-1.3, 1, 400)
    fig = plot_evidence_landscape(gp, ells, examples=(0.15, None))
    top = fig.axes[0]
    curve = top.lines[0].get_ydata()
    best = ells[np.argmax(curve)]
    assert abs(np.log(best / gp.lengthscales[0, 0])) < 2 * np.log(ells[1] / ells[0])
    titles = [ax.get_title() for ax in fig.axes[1:]]
    assert titles[1].startswith(f"ℓ = {gp.lengthscales[0, 0]:.2f}: log evidence")
    assert titles[1].endswith(f"{gp.log_marginal_likelihood():.1f}")
    with pytest.raises(ValueError, match="one input"):
        plot_evidence_landscape(GaussianProcess().set_data(np.c_[X, X], Y), ells)
    plt.close("all")
