"""The compiled policy moments (pegtutor.policy_kernels) against the NumPy path, the oracle.

Every field of :class:`PolicyMoments`, at every size the course uses, for RBF and GP-mean
policies with each squash, on covariances of varied scale (one near-singular); then finite
differences of the compiled path's own values, and the choice of path by PEGTUTOR_KERNELS.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from pegtutor import policy_kernels
from pegtutor.policies import GPMeanPolicy, LinearPolicy, RBFPolicy

# one worker runs every test of the compiled kernels: each process compiles them once (numba
# takes seconds to tens of seconds), so they are compiled once in a CI run, not once a worker
pytestmark = pytest.mark.xdist_group("compiled-kernels")

FIELDS = (
    "mean",
    "cov",
    "cross_cov",
    "dmean_dm",
    "dmean_dS",
    "dmean_dp",
    "dcov_dm",
    "dcov_dS",
    "dcov_dp",
    "dcross_dm",
    "dcross_dS",
    "dcross_dp",
)
RTOL = 1e-12  # of the size of the field (its largest entry, or 1), times _kappa


def _policy(kind, n, D, F, squash, rng):
    C = rng.standard_normal((n, D))
    W = (0.3 if kind == "rbf" else 1.0) * rng.standard_normal((n, F))
    ell = np.exp(0.3 * rng.standard_normal(D)) * 1.2
    u_max = None if squash is None else rng.uniform(0.5, 3.0, F)
    if kind == "rbf":
        return RBFPolicy(C, W, ell, u_max, squash or "sin")
    return GPMeanPolicy(C, W, ell, u_max, noise=0.1, squash=squash or "sin")


def _covariances(D, rng):
    """Random PSD covariances: small, moderate, large, and one near-singular."""
    out = []
    for scale in (1e-3, 0.3, 4.0):
        A = rng.standard_normal((D, D))
        out.append(scale * (A @ A.T) / D)
    U = np.linalg.qr(rng.standard_normal((D, D)))[0]
    ev = np.geomspace(1.0, 1e-11, D)
    out.append((U * ev) @ U.T)
    return [(S + S.T) / 2 for S in out]


def _kappa(policy) -> float:
    """How much rounding the moments amplify: ``Cov[z] = W^T Q W - E[z] E[z]^T`` is a
    difference of terms of the size of the weights squared, so both paths' rounding errors
    (relative to the field) grow with it.  Large for a GP-mean policy whose centres are close
    (its weights ``beta`` are (K + s^2 I)^-1 t); the RBF cases here (weights ~0.3) use 1."""
    return max(1.0, np.abs(policy.weights).max()) ** 2


def _close(a, b, kappa=1.0):
    return np.abs(a - b).max() <= RTOL * kappa * max(1.0, np.abs(b).max())


def _compare(pol, m, S, kappa):
    """Every field of the compiled path against the NumPy path (the oracle)."""
    ref = pol.moments_unchecked(m, S, True, compiled=False)
    got = pol.moments_unchecked(m, S, True, compiled=True)
    for name in FIELDS:
        a, b = getattr(got, name), getattr(ref, name)
        assert a.shape == b.shape, name
        assert np.all(np.isfinite(a)), name
        assert _close(a, b, kappa), (name, np.abs(a - b).max(), np.abs(b).max(), kappa)
    for name in ("dmean_dS", "dcov_dS", "dcross_dS"):
        G = getattr(got, name)
        assert np.array_equal(G, np.swapaxes(G, -1, -2)), name
    # without derivatives: the same values, derivative fields None
    plain = pol.moments_unchecked(m, S, False, compiled=True)
    for name in FIELDS[:3]:
        assert _close(getattr(plain, name), getattr(ref, name), kappa), name
    assert all(getattr(plain, name) is None for name in FIELDS[3:])


@pytest.mark.parametrize("kind", ["rbf", "gp-mean"])
@pytest.mark.parametrize("squash", [None, "sin", "sat"])
@pytest.mark.parametrize("n, D, F", list(itertools.product((10, 20), (4, 5, 6), (1, 2))))
def test_compiled_equals_numpy(kind, squash, n, D, F):
    seed = [n, D, F, ("rbf", "gp-mean").index(kind), (None, "sin", "sat").index(squash)]
    rng = np.random.default_rng(seed)
    pol = _policy(kind, n, D, F, squash, rng)
    for S in _covariances(D, rng):
        m = pol.centres.mean(axis=0) + 0.5 * rng.standard_normal(D)
        _compare(pol, m, S, 1.0 if kind == "rbf" else _kappa(pol))  # RBF: 1e-12 of the field


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_cartpole_policy(seed):
    """The course's cart-pole policy: GP-mean, 10 centres from the narrow start distribution
    (so weights ~1e3 and a kappa ~1e6), D = 5, F = 1, gSat."""
    from pegtutor.benchmarks import cartpole_swingup

    pol = cartpole_swingup().make_policy(seed)
    assert isinstance(pol, GPMeanPolicy) and pol.squash == "sat"
    rng = np.random.default_rng(seed)
    for S in [*_covariances(5, rng), np.diag(np.full(5, 0.1**2))]:
        _compare(pol, pol.centres.mean(axis=0) + 0.3 * rng.standard_normal(5), S, _kappa(pol))


def test_compiled_finite_differences():
    """dmean_dp and dcov_dS of the compiled path against central differences of its values."""
    rng = np.random.default_rng(11)
    pol = _policy("gp-mean", 10, 5, 2, "sat", rng)
    D = 5
    A = rng.standard_normal((D, D))
    S = 0.2 * A @ A.T / D + 0.01 * np.eye(D)
    m = pol.centres.mean(axis=0) + 0.3 * rng.standard_normal(D)
    got = pol.moments_unchecked(m, S, True, compiled=True)
    h = 1e-5

    p0 = pol.params.copy()
    fd = np.empty_like(got.dmean_dp)
    for i in range(p0.size):
        step = np.zeros_like(p0)
        step[i] = h
        pol.params = p0 + step
        up = pol.moments_unchecked(m, S, False, compiled=True).mean
        pol.params = p0 - step
        down = pol.moments_unchecked(m, S, False, compiled=True).mean
        fd[:, i] = (up - down) / (2 * h)
    pol.params = p0
    assert np.abs(fd - got.dmean_dp).max() <= 1e-7 * np.abs(got.dmean_dp).max()

    for _ in range(3):  # directional derivatives along random symmetric directions
        V = rng.standard_normal((D, D))
        V = (V + V.T) / 2
        up = pol.moments_unchecked(m, S + h * V, False, compiled=True).cov
        down = pol.moments_unchecked(m, S - h * V, False, compiled=True).cov
        fd = (up - down) / (2 * h)
        an = np.einsum("fgij,ij->fg", got.dcov_dS, V)
        assert np.abs(fd - an).max() <= 1e-7 * max(np.abs(an).max(), 1e-3)


def test_environment_chooses_path(monkeypatch):
    calls = []
    original = policy_kernels.moments_from_args  # what the policies call (rbf_moments too)

    def spy(*args, **kwargs):
        calls.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(policy_kernels, "moments_from_args", spy)
    rng = np.random.default_rng(3)
    pol = _policy("gp-mean", 10, 5, 1, "sat", rng)
    m, S = np.zeros(5), 0.1 * np.eye(5)

    monkeypatch.delenv("PEGTUTOR_KERNELS", raising=False)
    ref = pol.moments_unchecked(m, S, True)
    assert calls == []
    monkeypatch.setenv("PEGTUTOR_KERNELS", "numpy")
    pol.moments_unchecked(m, S, True)
    assert calls == []
    monkeypatch.setenv("PEGTUTOR_KERNELS", "compiled")
    got = pol.moments_unchecked(m, S, True)
    assert calls == [1]
    assert _close(got.dcov_dp, ref.dcov_dp)
    pol.moments(m, S, grad=True)  # the checked entry point follows the variable too
    assert calls == [1, 1]
    pol.moments_unchecked(m, S, True, compiled=False)  # the keyword overrides it
    assert calls == [1, 1]

    # a linear policy has no kernel: NumPy either way
    lin = LinearPolicy(np.ones((1, 5)), np.zeros(1), 1.0)
    a, b = lin.moments_unchecked(m, S, True), lin.moments_unchecked(m, S, True, compiled=False)
    assert all(np.array_equal(getattr(a, name), getattr(b, name)) for name in FIELDS)
    assert calls == [1, 1]

    monkeypatch.setenv("PEGTUTOR_KERNELS", "fast")
    with pytest.raises(ValueError, match="PEGTUTOR_KERNELS"):
        pol.moments_unchecked(m, S, True)


def test_subclass_with_own_moments_keeps_numpy():
    """A subclass that computes its moments its own way is not replaced by the kernel."""

    class Scaled(RBFPolicy):
        def _raw_moments(self, m, S, grad):
            out = super()._raw_moments(m, S, grad)
            out.mean = 2.0 * out.mean
            return out

    rng = np.random.default_rng(5)
    pol = Scaled(rng.standard_normal((10, 4)), rng.standard_normal((10, 1)), np.ones(4), None)
    m, S = np.zeros(4), 0.1 * np.eye(4)
    got = pol.moments_unchecked(m, S, False, compiled=True)
    assert np.array_equal(got.mean, pol.moments_unchecked(m, S, False, compiled=False).mean)
