"""The compiled moment matching (pegtutor.mm_kernels) against the NumPy path, its oracle.

The NumPy path of :func:`pegtutor.moment_matching.moment_match_unchecked` is the readable one the course
teaches (and is itself tested against Monte Carlo, quadrature and finite differences in
``test_moment_matching.py``); the compiled one must give the same numbers up to rounding, at
every size the course uses, derivatives included, and its derivatives must equal finite
differences on their own.
"""

from __future__ import annotations

import numpy as np
import pytest

import pegtutor.moment_matching as mm_module
from pegtutor import mm_kernels
from pegtutor.gp import GaussianProcess
from pegtutor.parallel import thread_limit
from pegtutor.sparse_gp import SparseGP

# one worker runs every test of the compiled kernels: each process compiles them once (numba
# takes seconds to tens of seconds), so they are compiled once in a CI run, not once a worker
pytestmark = pytest.mark.xdist_group("compiled-kernels")

FIELDS = tuple(mm_module.MomentMatch.__dataclass_fields__)


def course_gp(n: int, D: int, E: int, seed: int, snr: tuple = (10, 300)) -> GaussianProcess:
    """A GP with hand-set hyperparameters per output, of the course's sizes and signal-to-noise
    ratios (alpha / sigma drawn from ``snr``, by default 10 to 300)."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(-2, 2, size=(n, D))
    Y = np.sin(X @ rng.standard_normal((D, E))) + 0.01 * rng.standard_normal((n, E))
    gp = GaussianProcess().set_data(X, Y)
    gp.lengthscales = rng.uniform(0.5, 3.0, size=(E, D))
    gp.signal_var = rng.uniform(0.3, 1.5, size=E)
    gp.noise_var = gp.signal_var / rng.uniform(*snr, size=E) ** 2
    return gp


def input_gaussian(D: int, seed: int, scale: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((D, D))
    return 0.5 * rng.standard_normal(D), scale * A @ A.T / D


def both_paths(gp, X, m, S, **kw):
    kw = {"noise": True, "grad": True, **kw}
    args = (gp, X, m, S, kw.pop("noise"), kw.pop("grad"))
    return (
        mm_module.moment_match_unchecked(*args, compiled=False, **kw),
        mm_module.moment_match_unchecked(*args, compiled=True, **kw),
    )


def term_scale(gp, X, m) -> float:
    """The size of the terms the covariance is a sum of, sum_ij |W_ij| Q_ij <= alpha_a^2
    alpha_b^2 (|beta_a|_1 |beta_b|_1 + delta_ab |Kinv_a|_1) (Q_ij <= alpha_a^2 alpha_b^2): with
    a high signal-to-noise ratio they are large and cancel, and their rounding, not the
    covariance, sets how closely two correct implementations can agree."""
    sf, B = gp.signal_var, np.abs(gp.beta_).sum(1)
    K = np.abs(gp.Kinv_).sum((1, 2))
    return float(np.max(np.outer(sf, sf) * (np.outer(B, B) + np.diag(K))))


def check(gp, X, m, S, **kw):
    """The oracle and the compiled path agree on this case (:func:`assert_close`)."""
    assert_close(gp, X, m, *both_paths(gp, X, m, S, **kw), S=S)


def assert_close(gp, X, m, oracle, compiled, rtol=1e-12, S=None):
    """Every field the same within ``rtol`` of the field's largest entry; the covariance and
    its derivatives, which are differences of larger terms, within that or 1e-15 of the
    terms' size (:func:`term_scale`, times max |z| per derivative with respect to m, max |z|^2
    with respect to S, z = Lambda^-1 (x - m); 100 times the largest difference seen)."""
    T = term_scale(gp, X, m)
    z = np.abs((X - m)[None] / gp.lengthscales[:, None, :] ** 2).max()
    terms = {"cov": T, "dcov_dm": T * z, "dcov_dS": T * z * z}
    # the mean is a sum of terms of size alpha_a^2 |beta_ai| too (the compiled path adds them
    # in its own order); its relatives (the gain, the cross-covariance and their derivatives)
    # carry up to three more factors of z and one of S
    T1 = float(np.max(gp.signal_var * np.abs(gp.beta_).sum(1)))
    family = ("mean", "cross_cov", "gain", "dgain_dm", "dgain_dS", "dmean_dm", "dmean_dS")
    for field in (*family, "dcross_dm", "dcross_dS"):
        terms[field] = T1 * (1.0 + z) ** 3 * max(1.0, 0.0 if S is None else np.abs(S).max())
    for field in FIELDS:
        u, v = getattr(oracle, field), getattr(compiled, field)
        if u is None:
            assert v is None, field
            continue
        tol = max(rtol * np.abs(u).max(), 1e-15 * terms.get(field, 0.0))
        assert np.abs(u - v).max() <= tol, (field, np.abs(u - v).max(), tol)


def test_the_exponential_is_within_one_ulp_of_numpy():
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(-60, 5, 200_000), rng.uniform(-708, 709, 20_000)])
    x = np.concatenate([x, [0.0, 1.0, -1.0, 1e-300, -1e-17, -708.0, 709.0]])
    ours, ref = mm_kernels.exp(x), np.exp(x)
    assert np.all(np.abs(ours - ref) <= np.spacing(ref))  # within one ulp
    assert mm_kernels.exp(np.array([0.0]))[0] == 1.0
    np.testing.assert_array_equal(mm_kernels.exp(np.array([-708.5, -800.0, -1e308])), 0.0)


# the course's models: pendulum (D 3, E 2), cart-pole at 1 and 10 trials (D 6, E 4, n 40 and
# 400), the arm (D 6, E 4, n 300; its FITC model on 150 pseudo-inputs), one output, one input
SIZES = [(40, 6, 4), (200, 3, 2), (400, 6, 4), (300, 6, 4), (150, 6, 4), (25, 1, 1), (60, 4, 3)]


@pytest.mark.parametrize(("n", "D", "E"), SIZES)
def test_compiled_equals_the_numpy_oracle_at_the_course_sizes(n, D, E):
    gp = course_gp(n, D, E, seed=n + D)
    for seed in (1, 2):
        m, S = input_gaussian(D, seed, scale=0.1 * seed)
        for noise in (True, False):
            check(gp, gp.X_, m, S, noise=noise)
        check(gp, gp.X_, m, S, grad=False)
        check(gp, gp.X_, m, S, gain=True, cross=False)
    # an input far from the data: tiny weights, exponents near the exponential's floor
    m = np.full(D, 6.0)
    check(gp, gp.X_, m, 0.01 * np.eye(D))
    check(gp, gp.X_, gp.X_[0], np.zeros((D, D)))  # S = 0: gp.predict


def test_compiled_equals_the_oracle_on_a_sparse_gp():
    rng = np.random.default_rng(3)
    X = rng.uniform(-2, 2, size=(300, 6))
    Y = np.sin(X @ rng.standard_normal((6, 4))) + 0.01 * rng.standard_normal((300, 4))
    sgp = SparseGP(n_pseudo=40, seed=0, pseudo_max_iter=20, n_restarts=0).fit(X, Y)
    m, S = input_gaussian(6, 4)
    check(sgp, sgp.Xu_, m, S)


def finite_differences(fn, m, S, h=1e-6):
    D = m.size
    dm = np.stack([(fn(m + h * e, S) - fn(m - h * e, S)) / (2 * h) for e in np.eye(D)], -1)
    dS = np.empty((*dm.shape[:-1], D, D))
    for i in range(D):
        for j in range(D):
            Eij = np.zeros((D, D))
            Eij[i, j] += 0.5
            Eij[j, i] += 0.5
            dS[..., i, j] = (fn(m, S + h * Eij) - fn(m, S - h * Eij)) / (2 * h)
    return dm, dS


def test_compiled_derivatives_equal_finite_differences_at_the_cartpole_size():
    # a signal-to-noise ratio of 10: at 300 the differences' rounding alone is 1e-5 relative
    gp = course_gp(400, 6, 4, seed=7, snr=(10, 10))
    m, S = input_gaussian(6, 5, scale=0.2)
    core = mm_module.moment_match_unchecked

    def cov(m, S):
        return core(gp, gp.X_, m, S, True, False, compiled=True).cov

    mm = core(gp, gp.X_, m, S, True, True, compiled=True)
    dm, dS = finite_differences(cov, m, S, h=1e-4)  # central: O(h^2) = 1e-8 relative
    for analytic, numeric in ((mm.dcov_dm, dm), (mm.dcov_dS, dS)):
        assert np.abs(analytic - numeric).max() < 1e-6 * np.abs(numeric).max()


def test_compiled_numbers_repeat_bit_for_bit_on_any_number_of_threads():
    gp = course_gp(300, 6, 4, seed=11)
    m, S = input_gaussian(6, 6)
    runs = []
    for threads in (1, 2, 1):
        with thread_limit(threads):
            runs.append(
                mm_module.moment_match_unchecked(gp, gp.X_, m, S, True, True, compiled=True)
            )
    for other in runs[1:]:
        for field in FIELDS:
            u, v = getattr(runs[0], field), getattr(other, field)
            if u is not None:
                np.testing.assert_array_equal(u, v, err_msg=field)


def test_the_environment_variable_chooses_the_path(monkeypatch):
    monkeypatch.setenv("PEGTUTOR_KERNELS", "numpy")
    assert mm_module.compiled_default() is False
    monkeypatch.setenv("PEGTUTOR_KERNELS", "compiled")
    assert mm_module.compiled_default() is True
    monkeypatch.delenv("PEGTUTOR_KERNELS")
    assert mm_module.compiled_default() is False  # the NumPy path, the course's, by default
    monkeypatch.setenv("PEGTUTOR_KERNELS", "fortran")
    with pytest.raises(ValueError, match="PEGTUTOR_KERNELS"):
        mm_module.compiled_default()
