"""Policy moments against Monte Carlo, their derivatives against finite differences."""

import json

import numpy as np
import pytest

from pegtutor.policies import (
    GPMeanPolicy,
    LinearPolicy,
    Policy,
    PolicyMoments,
    RBFPolicy,
    saturate_moments,
    squash_moments,
)

D, F = 4, 2


@pytest.fixture
def gaussian():
    rng = np.random.default_rng(1)
    m = 0.3 * rng.normal(size=D)
    L = 0.3 * rng.normal(size=(D, D))
    return m, L @ L.T + 0.01 * np.eye(D)


def make(name):
    rng = np.random.default_rng(2)
    if name == "linear":
        return LinearPolicy(rng.normal(size=(F, D)), rng.normal(size=F))
    if name == "linear-squashed":
        return LinearPolicy(rng.normal(size=(F, D)), rng.normal(size=F), u_max=[1.0, 2.0])
    if name == "linear-sat":
        A, b = rng.normal(size=(F, D)), rng.normal(size=F)
        return LinearPolicy(A, b, u_max=[1.0, 2.0], squash="sat")
    if name == "rbf-sat":
        pol = RBFPolicy.random(np.zeros(D), 0.5, F, n_basis=5, u_max=2.0, weight_scale=1, seed=0)
        return RBFPolicy(pol.centres, pol.weights, pol.lengthscales, 2.0, squash="sat")
    if name == "gp-mean-sat":
        C = 0.3 * rng.normal(size=(5, D))
        t = 0.1 * rng.normal(size=(5, F))
        return GPMeanPolicy(C, t, [0.8, 1.0, 1.2, 0.9], 2.0, 0.1, squash="sat")
    if name == "rbf-raw":
        return RBFPolicy.random(np.zeros(D), 0.5, F, n_basis=5, u_max=None, weight_scale=1, seed=0)
    if name.startswith("gp-mean"):
        # centres close together, as Deisenroth's code starts them: K far from the identity
        C = 0.3 * rng.normal(size=(5, D))
        u_max = None if name == "gp-mean-raw" else 2.0
        return GPMeanPolicy(C, 0.1 * rng.normal(size=(5, F)), [0.8, 1.0, 1.2, 0.9], u_max, 0.1)
    return RBFPolicy.random(np.zeros(D), 0.5, F, n_basis=5, u_max=2.0, weight_scale=1, seed=0)


NAMES = ["linear", "linear-squashed", "rbf-raw", "rbf", "gp-mean-raw", "gp-mean"]
NAMES += ["linear-sat", "rbf-sat", "gp-mean-sat"]


def flat(r: PolicyMoments) -> np.ndarray:
    return np.concatenate([r.mean, r.cov.ravel(), r.cross_cov.ravel()])


def monte_carlo(policy, m, S, n=200_000, seed=0):
    x = np.random.default_rng(seed).multivariate_normal(m, S, size=n)
    u = policy(x)
    return u.mean(0), np.cov(u.T), (x - x.mean(0)).T @ (u - u.mean(0)) / n


@pytest.mark.parametrize(
    "name", ["linear", "linear-squashed", "linear-sat", "rbf-raw", "gp-mean-raw"]
)
def test_moments_match_monte_carlo(name, gaussian):
    """Exact moments: linear (Eq 3-11), linear+sine (Gaussian z) and the raw RBF network."""
    m, S = gaussian
    policy = make(name)
    mean, cov, cross = policy.moments(m, S)
    mc_mean, mc_cov, mc_cross = monte_carlo(policy, m, S)
    scale = np.sqrt(np.diag(cov))
    # Monte Carlo standard errors are about sd / sqrt(n) = 0.002 sd
    assert np.all(np.abs(mean - mc_mean) < 0.01 * scale + 1e-4)
    np.testing.assert_allclose(cov, mc_cov, atol=0.02 * scale.max() ** 2)
    np.testing.assert_allclose(cross, mc_cross, atol=0.02 * scale.max() * np.sqrt(S.max()))


def test_linear_moments_are_eq_3_11(gaussian):
    m, S = gaussian
    A, b = np.arange(8.0).reshape(2, 4) / 10, np.array([0.5, -1.0])
    mean, cov, cross = LinearPolicy(A, b).moments(m, S)
    np.testing.assert_allclose(mean, A @ m + b)
    np.testing.assert_allclose(cov, A @ S @ A.T)
    np.testing.assert_allclose(cross, S @ A.T)


def test_squashed_rbf_is_close_to_monte_carlo(gaussian):
    """With a squashed RBF the z before the sine is not Gaussian: moments are approximate."""
    m, S = gaussian
    policy = make("rbf")
    mean, cov, _ = policy.moments(m, 0.1 * S)
    mc_mean, mc_cov, _ = monte_carlo(policy, m, 0.1 * S)
    np.testing.assert_allclose(mean, mc_mean, atol=0.02)
    np.testing.assert_allclose(cov, mc_cov, atol=0.05 * np.abs(mc_cov).max())


def test_sine_squash_of_a_gaussian_matches_monte_carlo():
    rng = np.random.default_rng(3)
    mu = np.array([0.4, -1.2])
    L = rng.normal(size=(2, 2))
    Sig = L @ L.T
    z = rng.multivariate_normal(mu, Sig, size=400_000)
    u = np.array([1.5, 0.5]) * np.sin(z)
    r = squash_moments(PolicyMoments(mu, Sig, np.zeros((1, 2))), [1.5, 0.5])
    np.testing.assert_allclose(r.mean, u.mean(0), atol=5e-3)
    np.testing.assert_allclose(r.cov, np.cov(u.T), atol=5e-3)


def test_saturation_of_a_gaussian_matches_monte_carlo():
    """gSat's moments, Cov[x, u] included, for a Gaussian z correlated with x: Monte Carlo."""
    rng = np.random.default_rng(4)
    L = rng.normal(size=(3, 3))
    Sxz = L @ L.T  # joint covariance of (x, z1, z2), x one-dimensional
    mean = np.array([0.2, 0.4, -1.2])
    xz = rng.multivariate_normal(mean, Sxz, size=400_000)
    x, z = xz[:, :1], xz[:, 1:]
    a = np.array([1.5, 0.5])
    u = a * (9 * np.sin(z) + np.sin(3 * z)) / 8
    r = saturate_moments(PolicyMoments(mean[1:], Sxz[1:, 1:], Sxz[:1, 1:]), a)
    np.testing.assert_allclose(r.mean, u.mean(0), atol=5e-3)
    np.testing.assert_allclose(r.cov, np.cov(u.T), atol=5e-3)
    cross = (x - x.mean(0)).T @ (u - u.mean(0)) / len(x)
    np.testing.assert_allclose(r.cross_cov, cross, atol=1e-2)


def test_saturation_is_bounded_flat_at_the_bound_and_steeper_at_zero():
    """The shape that sets gSat apart from the sine: same bound, a flatter top, slope 1.5."""
    pol = LinearPolicy([[1.0]], [0.0], u_max=2.0, squash="sat")
    z = np.linspace(-10, 10, 20001)[:, None]
    assert np.all(np.abs(pol(z)) <= 2.0 + 1e-12)
    np.testing.assert_allclose(pol(np.array([np.pi / 2])), [2.0])
    # 0.2 away from the top the sine has lost 2 (1 - cos 0.2) = 0.040; gSat, flat to fourth
    # order, loses 0.0012
    assert 2.0 - pol(np.array([np.pi / 2 - 0.2]))[0] < 0.002
    np.testing.assert_allclose((pol(np.array([1e-6])) - pol(np.array([-1e-6])))[0] / 2e-6, 3.0)


def test_saturation_survives_a_json_round_trip_and_rejects_unknown_squashes():

    for name in ("linear-sat", "rbf-sat", "gp-mean-sat"):
        pol = make(name)
        back = Policy.from_dict(json.loads(json.dumps(pol.to_dict())))
        assert back.squash == "sat"
        x = np.random.default_rng(0).normal(size=(5, D))
        np.testing.assert_allclose(back(x), pol(x))
    old = make("rbf").to_dict()
    del old["squash"]  # a file saved before the choice existed
    assert Policy.from_dict(old).squash == "sin"
    with pytest.raises(ValueError, match="squash"):
        RBFPolicy(np.zeros((2, D)), np.zeros((2, F)), np.ones(D), 1.0, squash="tanh")


def fd_jacobian(fun, x0, h=1e-6):
    return np.stack(
        [(fun(x0 + h * e) - fun(x0 - h * e)) / (2 * h) for e in np.eye(x0.size)], axis=-1
    )


@pytest.mark.parametrize("name", NAMES)
def test_derivatives_match_finite_differences(name, gaussian):
    m, S = gaussian
    policy = make(name)
    r = policy.moments(m, S, grad=True)

    def stack(wrt):
        parts = [getattr(r, f"d{k}_d{wrt}") for k in ("mean", "cov", "cross")]
        nx = {"m": D, "S": D * D, "p": policy.n_params}[wrt]
        return np.concatenate([p.reshape(-1, nx) for p in parts])

    Jm = fd_jacobian(lambda v: flat(policy.moments(v, S)), m)
    np.testing.assert_allclose(stack("m"), Jm, atol=1e-7 * max(1, np.abs(Jm).max()))

    def of_S(v):  # symmetric perturbation: S + (E + E^T)/2 for a unit E
        E = v.reshape(D, D) - S
        return flat(policy.moments(m, S + (E + E.T) / 2))

    JS = fd_jacobian(of_S, S.ravel())
    np.testing.assert_allclose(stack("S"), JS, atol=1e-7 * max(1, np.abs(JS).max()))

    p0 = policy.params.copy()

    def of_p(p):
        policy.params = p
        return flat(policy.moments(m, S))

    Jp = fd_jacobian(of_p, p0)
    policy.params = p0
    np.testing.assert_allclose(stack("p"), Jp, atol=1e-7 * max(1, np.abs(Jp).max()))


def test_squashed_commands_are_bounded():
    policy = make("rbf")
    x = np.random.default_rng(0).normal(scale=3, size=(1000, D))
    assert np.all(np.abs(policy(x)) <= 2.0)


def test_params_round_trip_and_bad_input():
    policy = make("rbf")
    p = policy.params
    policy.params = p
    np.testing.assert_allclose(policy.params, p)
    with pytest.raises(ValueError, match="parameters"):
        policy.params = p[:-1]
    with pytest.raises(ValueError, match="A must be"):
        LinearPolicy(np.zeros((2, 4)), np.zeros(3))
    with pytest.raises(ValueError, match="u_max"):
        LinearPolicy(np.zeros((2, 4)), np.zeros(2), u_max=-1)
    with pytest.raises(ValueError, match="shape"):
        LinearPolicy.zeros(4, 2)(np.zeros(3))


def test_gp_mean_policy_is_the_posterior_mean_through_its_pseudo_targets():
    """Independent check: at its centres the network returns the GP posterior mean
    K (K + s^2 I)^-1 t, computed here from scratch, which is near the targets for a small
    noise; a checkpoint's dict rebuilds the same function; bad noise is named."""

    rng = np.random.default_rng(3)
    C, t, ell = rng.normal(size=(6, 3)), rng.normal(size=(6, 1)), np.array([1.5, 1.0, 2.0])
    pol = GPMeanPolicy(C, t, ell, u_max=None, noise=0.01)
    d2 = (((C[:, None] - C[None]) / ell) ** 2).sum(-1)
    K = np.exp(-0.5 * d2)
    np.testing.assert_allclose(pol(C), K @ np.linalg.solve(K + 1e-4 * np.eye(6), t), atol=1e-10)
    np.testing.assert_allclose(pol(C), t, atol=1e-3)
    again = Policy.from_dict(pol.to_dict())
    x = rng.normal(size=(20, 3))
    np.testing.assert_allclose(again(x), pol(x))
    np.testing.assert_allclose(again.params, pol.params)
    with pytest.raises(ValueError, match="noise"):
        GPMeanPolicy(C, t, ell, noise=0.0)


def test_gp_mean_policy_keeps_its_weight_jacobian_only_while_its_parameters_stand(gaussian):
    """The Jacobian through beta is computed once per parameter vector: after new params, or
    centres changed in place, the derivatives are those of a policy built afresh there."""
    m, S = gaussian
    policy = make("gp-mean")
    first = policy.moments(m, S, grad=True).dmean_dp  # the Jacobian is kept from here on
    assert policy._weight_jacobian() is policy._weight_jacobian()
    with pytest.raises(ValueError, match="read-only"):
        policy._weight_jacobian()[0, 0] = 1.0

    def fresh(p):
        twin = make("gp-mean")
        twin.params = p
        return twin.moments(m, S, grad=True).dmean_dp

    p1 = policy.params + 0.05 * np.random.default_rng(7).standard_normal(policy.n_params)
    policy.params = p1
    np.testing.assert_array_equal(policy.moments(m, S, grad=True).dmean_dp, fresh(p1))
    policy.centres[0, 0] += 0.3  # in place, then the weights brought up to date
    policy._update_weights()
    moved = policy.moments(m, S, grad=True).dmean_dp
    np.testing.assert_array_equal(moved, fresh(policy.params))
    assert not np.allclose(moved, first)
