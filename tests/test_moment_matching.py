"""Tests of pegtutor.moment_matching against Monte Carlo, quadrature and finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

import pegtutor.moment_matching as mm_module
from pegtutor import mm_kernels
from pegtutor.gp import GaussianProcess
from pegtutor.moment_matching import moment_match, plot_figure_3_2
from pegtutor.parallel import thread_limit


def make_gp(n=30, D=3, E=3, seed=0):
    """A GP with hand-set, deliberately different hyperparameters per output."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(-2, 2, size=(n, D))
    Y = np.sin(X @ rng.standard_normal((D, E))) + 0.05 * rng.standard_normal((n, E))
    gp = GaussianProcess().set_data(X, Y)
    gp.lengthscales = rng.uniform(0.6, 2.0, size=(E, D))
    gp.signal_var = rng.uniform(0.3, 1.5, size=E)
    gp.noise_var = rng.uniform(0.005, 0.05, size=E)
    return gp


def random_gaussian(D, scale=0.3, seed=1):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((D, D))
    return 0.3 * rng.standard_normal(D), scale * A @ A.T / D


# --------------------------------------------------------------------------- Monte Carlo
@pytest.mark.slow
def test_moments_equal_monte_carlo():
    """10^6 inputs x ~ N(m, S); y | x has mean m_f(x) and variance var_f(x) + noise."""
    gp = make_gp()
    m, S = random_gaussian(3)
    mm = moment_match(gp, m, S)
    N, E = 10**6, 3
    rng = np.random.default_rng(2)
    x = m + rng.standard_normal((N, 3)) @ np.linalg.cholesky(S).T
    mu, var = np.empty((N, E)), np.empty((N, E))
    for k in range(0, N, 200_000):
        mu[k : k + 200_000], var[k : k + 200_000] = gp.predict(x[k : k + 200_000])
    # mean: E[y] = E[m_f(x)]
    se = mu.std(0) / np.sqrt(N)
    assert np.all(np.abs(mm.mean - mu.mean(0)) < 5 * se)
    # covariance: Cov[m_f(x)] + diag E[var(x)] (law of total covariance)
    dmu = mu - mu.mean(0)
    for a in range(E):
        for b in range(E):
            terms = dmu[:, a] * dmu[:, b] + (var[:, a] if a == b else 0.0)
            assert abs(mm.cov[a, b] - terms.mean()) < 5 * terms.std() / np.sqrt(N), (a, b)
    # input-output covariance: Cov[x, m_f(x)]
    dx = x - x.mean(0)
    for d in range(3):
        for a in range(E):
            terms = dx[:, d] * dmu[:, a]
            assert abs(mm.cross_cov[d, a] - terms.mean()) < 5 * terms.std() / np.sqrt(N), (d, a)


# --------------------------------------------------------------------------- quadrature
def test_one_dimensional_moments_equal_quadrature():
    gp = make_gp(n=12, D=1, E=2, seed=3)
    m, s2 = 0.4, 0.5
    mm = moment_match(gp, [m], [[s2]])

    def integral(fn):
        dens = lambda x: np.exp(-0.5 * (x - m) ** 2 / s2) / np.sqrt(2 * np.pi * s2)  # noqa: E731
        sd = np.sqrt(s2)
        return quad(
            lambda x: fn(x) * dens(x),
            m - 12 * sd,
            m + 12 * sd,
            epsabs=1e-13,
            epsrel=1e-13,
            limit=200,
        )[0]

    def pred(x):
        mu, var = gp.predict(np.array([[x]]))
        return mu[0], var[0]

    mean = np.array([integral(lambda x, a=a: pred(x)[0][a]) for a in range(2)])
    np.testing.assert_allclose(mm.mean, mean, rtol=0, atol=1e-8)
    for a in range(2):
        for b in range(2):
            second = integral(
                lambda x, a=a, b=b: pred(x)[0][a] * pred(x)[0][b] + (pred(x)[1][a] if a == b else 0)
            )
            assert abs(mm.cov[a, b] - (second - mean[a] * mean[b])) < 1e-8
        cross = integral(lambda x, a=a: (x - m) * pred(x)[0][a])
        assert abs(mm.cross_cov[0, a] - cross) < 1e-8


# --------------------------------------------------------------------------- limits
def test_zero_input_variance_reduces_to_predict():
    gp = make_gp()
    m = np.array([0.3, -0.2, 0.1])
    for noise in (True, False):
        mean, var = gp.predict(m[None], noise=noise)
        for S in (np.zeros((3, 3)), 1e-12 * np.eye(3)):
            mm = moment_match(gp, m, S, noise=noise)
            np.testing.assert_allclose(mm.mean, mean[0], atol=1e-9)
            np.testing.assert_allclose(mm.cov, np.diag(var[0]), atol=1e-9)
            np.testing.assert_allclose(mm.cross_cov, 0.0, atol=1e-9)


def test_noise_flag_adds_the_noise_variances_on_the_diagonal():
    gp = make_gp()
    m, S = random_gaussian(3)
    y, f = moment_match(gp, m, S), moment_match(gp, m, S, noise=False)
    np.testing.assert_allclose(y.cov - f.cov, np.diag(gp.noise_var), atol=1e-14)
    np.testing.assert_array_equal(y.mean, f.mean)
    np.testing.assert_array_equal(y.cross_cov, f.cross_cov)


# --------------------------------------------------------------------------- derivatives
def finite_differences(fn, m, S, h=1e-6, wrt_S=True):
    """Central differences of fn(m, S) in m and in S along symmetric E_ij + E_ji / 2."""
    D = m.size
    f0 = np.asarray(fn(m, S))
    dm = np.empty((*f0.shape, D))
    dS = np.empty((*f0.shape, D, D))
    for i in range(D):
        e = np.zeros(D)
        e[i] = h
        dm[..., i] = (fn(m + e, S) - fn(m - e, S)) / (2 * h)
        for j in range(D if wrt_S else 0):
            Eij = np.zeros((D, D))
            Eij[i, j] += 0.5
            Eij[j, i] += 0.5
            dS[..., i, j] = (fn(m, S + h * Eij) - fn(m, S - h * Eij)) / (2 * h)
    return dm, dS


@pytest.mark.parametrize("noise", [True, False])
def test_every_derivative_equals_finite_differences(noise):
    gp = make_gp(n=25, D=3, E=3)
    m, S = random_gaussian(3, scale=0.5)
    mm = moment_match(gp, m, S, noise=noise, grad=True)
    for name in ("mean", "cov", "cross"):
        attr = "cross_cov" if name == "cross" else name
        dm, dS = finite_differences(
            lambda m, S, a=attr: getattr(moment_match(gp, m, S, noise=noise), a), m, S
        )
        for analytic, numeric in (
            (getattr(mm, f"d{name}_dm"), dm),
            (getattr(mm, f"d{name}_dS"), dS),
        ):
            assert analytic.shape == numeric.shape
            rel = np.abs(analytic - numeric).max() / np.abs(numeric).max()
            assert rel < 1e-6, (name, rel)


def test_derivatives_with_respect_to_S_are_symmetric_and_grad_keeps_values():
    gp = make_gp(E=2)
    m, S = random_gaussian(3)
    mm = moment_match(gp, m, S, grad=True)
    plain = moment_match(gp, m, S)
    for F in (mm.dmean_dS, mm.dcov_dS, mm.dcross_dS):
        np.testing.assert_array_equal(F, np.swapaxes(F, -1, -2))
    for u, v in ((mm.mean, plain.mean), (mm.cov, plain.cov), (mm.cross_cov, plain.cross_cov)):
        np.testing.assert_allclose(u, v, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(mm.dcov_dm, np.swapaxes(mm.dcov_dm, 0, 1), atol=0)


@pytest.mark.parametrize("path", ["numpy", "compiled"])
def test_the_output_pairs_on_two_threads_give_the_one_thread_numbers_bit_for_bit(monkeypatch, path):
    """Above THREADS_FROM_N the pairs are shared among threads, below it they go in one batch;
    the numbers must not move (on either path of the pairs' sums)."""
    monkeypatch.setenv("PEGTUTOR_KERNELS", path)
    pairs_seen = []
    real = mm_module.thread_map

    def spy(fn, items):  # the batches of pairs handed to the threads
        items = list(items)
        pairs_seen.append([list(batch) for batch in items])
        return real(fn, items)

    monkeypatch.setattr(mm_module, "thread_map", spy)
    monkeypatch.setattr(mm_kernels, "thread_map", spy)  # the compiled path's own call
    real_from_n = mm_module.THREADS_FROM_N
    m, S = random_gaussian(3, scale=0.5)
    small = make_gp(n=20, D=3, E=4)
    before = moment_match(small, m, S, grad=True)  # on fresh (10, 20, 20) work arrays
    assert pairs_seen.pop() == [list(range(10))]  # 4 outputs: 10 pairs a <= b in one batch
    gp = make_gp(n=mm_module.THREADS_FROM_N + 200, D=3, E=4)
    results = {}
    for k in (1, 2):
        with thread_limit(k):
            for gain in (False, True):  # a second call reuses the thread's work arrays
                results[k, gain] = mm_module.moment_match_unchecked(
                    gp, gp.X_, m, S, True, True, gain
                )
    whole, halves = [list(range(10))], [[0, 2, 4, 6, 8], [1, 3, 5, 7, 9]]  # every other pair
    assert pairs_seen == [whole, whole, halves, halves]
    monkeypatch.setattr(mm_module, "THREADS_FROM_N", gp.X_.shape[0] + 1)  # not shared
    with thread_limit(2):
        results["batch"] = mm_module.moment_match_unchecked(gp, gp.X_, m, S, True, True, True)
    assert pairs_seen[-1] == whole
    monkeypatch.setattr(mm_module, "THREADS_FROM_N", real_from_n)
    after = moment_match(small, m, S, grad=True)  # the arrays replaced again for n = 20
    monkeypatch.setattr(mm_module, "KEEP_WORK_ARRAYS_UP_TO", 50**2)  # too large to keep
    with thread_limit(2):
        unkept = mm_module.moment_match_unchecked(gp, gp.X_, m, S, True, True, True)
    if path == "numpy":  # the compiled path keeps no n x n arrays
        assert mm_module._LOCAL.arrays is None  # let go, not held between calls
    np.testing.assert_array_equal(unkept.dcov_dS, results[1, True].dcov_dS)
    pairs = [(results[1, g], results[2, g]) for g in (False, True)] + [(before, after)]
    for one, two in [*pairs, (results[1, True], results["batch"])]:
        for field in one.__dataclass_fields__:
            u, v = getattr(one, field), getattr(two, field)
            if u is None:
                assert v is None
            else:
                np.testing.assert_array_equal(u, v, err_msg=field)


def test_derivatives_at_a_singular_input_covariance():
    gp = make_gp(n=20, D=3, E=2)
    m = np.array([0.1, 0.2, -0.3])
    v = np.array([1.0, -0.5, 0.3])
    S = 0.4 * np.outer(v, v)  # rank one: only symmetric perturbations that stay PSD matter
    mm = moment_match(gp, m, S, grad=True)
    dm, _ = finite_differences(lambda m, S: moment_match(gp, m, S).cov, m, S, wrt_S=False)
    assert np.abs(mm.dcov_dm - dm).max() / np.abs(dm).max() < 1e-6
    dS_num = (moment_match(gp, m, S + 1e-6 * np.eye(3)).cov - moment_match(gp, m, S).cov) / 1e-6
    dS_ana = np.einsum("abij,ij->ab", mm.dcov_dS, np.eye(3))
    assert np.abs(dS_num - dS_ana).max() < 1e-4 * np.abs(dS_ana).max()


# --------------------------------------------------------------------------- properties
@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(3, 15),
    D=st.integers(1, 3),
    E=st.integers(1, 3),
    seed=st.integers(0, 10**6),
    log_scale=st.floats(-6, 1.5),
)
def test_joint_covariance_of_input_and_output_is_symmetric_psd(n, D, E, seed, log_scale):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-2, 2, size=(n, D))
    Y = rng.standard_normal((n, E))
    gp = GaussianProcess().set_data(X, Y)
    gp.lengthscales = np.exp(rng.uniform(-1, 1, size=(E, D)))
    gp.signal_var = np.exp(rng.uniform(-1, 1, size=E))
    gp.noise_var = np.exp(rng.uniform(-6, -1, size=E))
    A = rng.standard_normal((D, D))
    S = np.exp(log_scale) * A @ A.T
    m = rng.uniform(-2, 2, size=D)
    for noise in (True, False):
        mm = moment_match(gp, m, S, noise=noise)
        np.testing.assert_array_equal(mm.cov, mm.cov.T)
        joint = np.block([[S, mm.cross_cov], [mm.cross_cov.T, mm.cov]])
        tol = 1e-9 * max(1.0, np.abs(joint).max())
        assert np.linalg.eigvalsh(joint)[0] > -tol
        # the law of total variance: Var[y_a] >= E[var] >= the noise variance
        assert np.all(np.diag(mm.cov) >= gp.noise_var * noise - tol)


# --------------------------------------------------------------------------- validation
def test_bad_inputs_raise_clear_errors():
    gp = make_gp()
    m, S = random_gaussian(3)
    with pytest.raises(ValueError, match="shape"):
        moment_match(gp, m[:2], S)
    with pytest.raises(ValueError, match="shape"):
        moment_match(gp, m, S[:2, :2])
    with pytest.raises(ValueError, match="symmetric"):
        moment_match(gp, m, S + np.triu(np.ones((3, 3)), 1) * 1e-3)
    with pytest.raises(ValueError, match="positive semi-definite"):
        moment_match(gp, m, -S)
    with pytest.raises(ValueError, match="finite"):
        moment_match(gp, np.array([np.nan, 0, 0]), S)
    with pytest.raises(ValueError, match="no data"):
        moment_match(GaussianProcess(), m, S)
    with pytest.raises(TypeError):
        moment_match("not a gp", m, S)
    # tiny asymmetry from floating-point arithmetic is accepted and symmetrised
    mm = moment_match(gp, m, S + np.triu(np.ones((3, 3)), 1) * 1e-14)
    np.testing.assert_allclose(mm.mean, moment_match(gp, m, S).mean, atol=1e-12)


def test_z_scores_of_exact_moments_look_standard_normal():
    """y = A x + b with x ~ N(m, S): exact moments known; their z-scores against Monte Carlo
    must behave like standard normal draws, and a wrong moment must stand out."""
    from types import SimpleNamespace

    from pegtutor.mm_monte_carlo import monte_carlo_moments, z_scores

    rng = np.random.default_rng(0)
    m, S = np.array([0.5, -1.0]), np.array([[1.0, 0.3], [0.3, 0.5]])
    A, b = np.array([[1.0, 2.0], [-0.5, 0.3], [0.2, 0.0]]), np.array([0.1, 0.2, 0.3])
    x = rng.multivariate_normal(m, S, size=20_000)
    exact = SimpleNamespace(mean=A @ m + b, cov=A @ S @ A.T, cross_cov=S @ A.T)
    z = z_scores(exact, monte_carlo_moments(x, x @ A.T + b))
    assert {k: v.shape for k, v in z.items()} == {"mean": (3,), "cov": (3, 3), "cross_cov": (2, 3)}
    every = np.concatenate([v.ravel() for v in z.values()])
    assert np.abs(every).max() < 4.5
    wrong = SimpleNamespace(mean=exact.mean + 0.1, cov=exact.cov, cross_cov=exact.cross_cov)
    assert np.abs(z_scores(wrong, monte_carlo_moments(x, x @ A.T + b))["mean"]).min() > 5
    with pytest.raises(ValueError, match="shape"):
        z_scores(
            SimpleNamespace(mean=exact.mean[:2], cov=exact.cov, cross_cov=exact.cross_cov),
            monte_carlo_moments(x, x @ A.T + b),
        )


def test_time_moment_match_times_warm_calls_and_checks_repeats(monkeypatch):
    """The speed figure of notebook 07 and the report: one uncounted warm-up, then the median."""
    import pegtutor.moment_matching as mmod

    calls = []
    monkeypatch.setattr(mmod, "moment_match", lambda *a, **k: calls.append(k))
    assert mmod.time_moment_match(None, None, None, repeats=5, grad=True) >= 0.0
    assert calls == [{"grad": True}] * 6  # 1 warm-up + 5 timed
    with pytest.raises(ValueError, match="repeats"):
        mmod.time_moment_match(None, None, None, repeats=0)


def test_fig_3_2_draws_the_moments_it_is_given():
    """The Gaussian over Fig 3-2's histogram is moment_match's, or the moments passed in
    (a learner's Eq 3-16, 3-17): its peak is 1 / sqrt(2 pi var) at the given mean."""
    import matplotlib

    matplotlib.use("Agg")
    rng = np.random.default_rng(0)
    X = rng.uniform(-2, 2, (15, 1))
    gp = GaussianProcess(seed=0).fit(X, np.sin(2 * X) + 0.05 * rng.standard_normal((15, 1)))
    mm = moment_match(gp, [0.3], [[0.2]])

    def drawn(fig):
        ax_out = fig.axes[0]
        line = next(li for li in ax_out.get_lines() if li.get_label() == "moment matched")
        dens, ys = line.get_data()
        return ys[np.argmax(dens)], dens.max()

    peak_y, peak = drawn(plot_figure_3_2(gp, 0.3, 0.2, n_samples=2000))
    var = float(mm.cov[0, 0])
    assert peak == pytest.approx(1 / np.sqrt(2 * np.pi * var), rel=1e-4)  # on a 400-point grid
    peak_y, peak = drawn(plot_figure_3_2(gp, 0.3, 0.2, n_samples=2000, moments=(0.1, 4 * var)))
    assert peak == pytest.approx(1 / np.sqrt(2 * np.pi * 4 * var), rel=1e-4)
    assert abs(peak_y - 0.1) < 0.05
    with pytest.raises(ValueError, match="moments"):
        plot_figure_3_2(gp, 0.3, 0.2, moments=(0.1, -1.0))
