"""Expected costs (Eq 3-18, 3-20) against Monte Carlo and their derivatives against finite differences."""

import json

import numpy as np
import pytest

from pegtutor.costs import (
    Bump,
    ConstrainedCost,
    SaturatingCost,
    expected_bump,
    expected_bump_product,
)
from pegtutor.scene import obstacle_scene

D = 4


@pytest.fixture
def gaussian():
    rng = np.random.default_rng(0)
    m = np.array([0.3, 0.5, 0.1, -0.2])
    L = 0.1 * rng.normal(size=(D, D))
    return m, L @ L.T + 0.002 * np.eye(D)


def samples(m, S, n=400_000):
    return np.random.default_rng(1).multivariate_normal(m, S, size=n)


COSTS = {
    "saturating": SaturatingCost([0.35, 0.45], width=0.2),
    "saturating-3d": SaturatingCost([0.35, 0.45, 0.0], width=0.3, dims=[0, 1, 3]),
    "saturating-2-widths": SaturatingCost([0.35, 0.45], width=(0.05, 0.25)),
    "constrained": ConstrainedCost(
        [Bump((0.35, 0.45), 0.15)],
        [
            Bump((0.3, 0.55), (0.05, 0.1), weight=2.0),
            Bump((0.25, 0.5), [[0.01, 0.004], [0.004, 0.01]], weight=0.5),
        ],
    ),
}


def test_saturating_cost_is_the_source_form():
    c = SaturatingCost([0.0, 0.0], width=0.5)
    x = np.array([[0.3, 0.4, 9.0, 9.0]])  # d = 0.5, velocities ignored
    np.testing.assert_allclose(c(x), 1 - np.exp(-1.0))


def test_several_widths_average_their_saturating_costs():
    x = np.array([[0.03, 0.04, 1.0, 1.0], [0.3, 0.0, 0.0, 0.0]])  # d = 0.05 and 0.3
    d2 = np.array([0.05**2, 0.3**2])
    two = SaturatingCost([0.0, 0.0], width=(0.05, 0.25))
    expected = 1 - 0.5 * (np.exp(-d2 / 0.05**2) + np.exp(-d2 / 0.25**2))
    np.testing.assert_allclose(two(x), expected)
    one = [SaturatingCost([0.0, 0.0], width=w) for w in (0.05, 0.25)]
    m, S = np.array([0.1, 0.05, 0.0, 0.0]), np.diag([0.01, 0.02, 0.1, 0.1])
    mean = np.mean([c.expected(m, S).mean for c in one])
    np.testing.assert_allclose(two.expected(m, S).mean, mean)


def test_constrained_cost_is_eq_3_20():
    goal = Bump((0.0, 0.0), 0.2)
    pen = Bump((0.1, 0.0), 0.05, weight=3.0)
    c = ConstrainedCost([goal], [pen])
    x = np.array([0.08, 0.01, 0.0, 0.0])
    c_plus = -np.exp(-0.5 * (0.08**2 + 0.01**2) / 0.2**2)
    c_minus = -np.exp(-0.5 * (0.02**2 + 0.01**2) / 0.05**2)
    np.testing.assert_allclose(c(x), c_plus - 3.0 * c_minus)


@pytest.mark.parametrize("name", list(COSTS))
def test_expected_cost_and_variance_match_monte_carlo(name, gaussian):
    m, S = gaussian
    cost = COSTS[name]
    r = cost.expected(m, S, var=True)
    c = cost(samples(m, S))
    se = c.std() / np.sqrt(c.size)
    assert abs(r.mean - c.mean()) < 5 * se
    np.testing.assert_allclose(r.var, c.var(), rtol=0.02)


def test_bump_and_product_expectations_match_monte_carlo(gaussian):
    m, S = gaussian
    x = samples(m, S)
    z = np.array([[0.2, 0.5, 0.0, 0.0], [0.4, 0.4, 0.1, -0.1]])
    W = np.diag([30.0, 10.0, 0.0, 5.0])  # singular: one coordinate ignored
    b = np.exp(-0.5 * np.einsum("nkd,de,nke->nk", x[:, None] - z, W, x[:, None] - z))
    np.testing.assert_allclose(expected_bump(m, S, z, W)["value"], b.mean(0), rtol=5e-3)
    W2 = np.diag([5.0, 40.0, 1.0, 0.0])
    b2 = np.exp(-0.5 * np.einsum("nd,de,ne->n", x - z[1], W2, x - z[1]))
    got = expected_bump_product(m, S, z[0], W, z[1], W2)
    np.testing.assert_allclose(got, (b[:, 0] * b2).mean(), rtol=5e-3)


def fd_jacobian(fun, x0, h=1e-6):
    return np.array([(fun(x0 + h * e) - fun(x0 - h * e)) / (2 * h) for e in np.eye(x0.size)])


@pytest.mark.parametrize("name", list(COSTS))
def test_expected_cost_derivatives_match_finite_differences(name, gaussian):
    m, S = gaussian
    cost = COSTS[name]
    r = cost.expected(m, S, grad=True)
    np.testing.assert_allclose(r.dm, fd_jacobian(lambda v: cost.expected(v, S).mean, m), atol=1e-8)

    def of_S(v):
        E = v.reshape(D, D) - S
        return cost.expected(m, S + (E + E.T) / 2).mean

    np.testing.assert_allclose(r.dS.ravel(), fd_jacobian(of_S, S.ravel()), atol=1e-8)
    np.testing.assert_allclose(r.dS, r.dS.T)


def test_bump_derivatives_match_finite_differences(gaussian):
    m, S = gaussian
    z = np.array([[0.2, 0.5, 0.0, 0.0], [0.4, 0.4, 0.1, -0.1]])
    W = np.diag([30.0, 10.0, 0.0, 5.0])
    e = expected_bump(m, S, z, W, grad=True)
    for k in range(2):
        fz = fd_jacobian(lambda v, k=k: expected_bump(m, S, v, W)["value"][0], z[k])
        np.testing.assert_allclose(e["dz"][k], fz, atol=1e-8)

        def of_W(v, k=k):
            E = v.reshape(D, D) - W
            return expected_bump(m, S, z[k], W + (E + E.T) / 2)["value"][0]

        np.testing.assert_allclose(e["dW"][k].ravel(), fd_jacobian(of_W, W.ravel()), atol=1e-8)

    # the policy's length scales need only the diagonal: the same numbers, and nothing of W
    # is computed for a cost (a fixed W)
    from pegtutor.costs import expected_bump_unchecked

    diag = expected_bump_unchecked(m, S, z, W, grad=True, dW="diag")
    np.testing.assert_allclose(diag["dW_diag"], np.einsum("kdd->kd", e["dW"]), rtol=1e-12)
    assert "dW" not in diag and "dW" not in expected_bump_unchecked(m, S, z, W, grad=True, dW=None)


def test_from_scene_penalises_the_wall():
    scene = obstacle_scene()
    cost = ConstrainedCost.from_scene(scene, goal_width=0.1)
    wall = scene.walls[0]
    assert len(cost.obstacles) >= 2  # a tall thin wall becomes a column of bumps
    on_wall = np.array([*wall.center, 0.0, 0.0])
    beside = np.array([wall.x0 - 0.25, wall.center[1], 0.0, 0.0])
    assert cost(on_wall) > 0.5 > cost(beside)
    np.testing.assert_allclose(cost(np.array([*scene.target, 0, 0])), -1.0, atol=1e-3)


def test_bad_input_raises():
    with pytest.raises(ValueError, match="width"):
        SaturatingCost([0, 0], width=0)
    with pytest.raises(ValueError, match="width"):
        SaturatingCost([0, 0], width=(0.1, -0.2))
    with pytest.raises(ValueError, match="iota"):
        Bump((0.0, 0.0), 0.1, weight=-1)
    with pytest.raises(ValueError, match="covariance S"):
        COSTS["saturating"].expected(np.zeros(4), np.eye(3))
    with pytest.raises(ValueError, match="coordinates"):
        SaturatingCost([0, 0, 0, 0, 0], 1.0).expected(np.zeros(4), np.eye(4))
    with pytest.raises(TypeError, match="Bump"):
        ConstrainedCost([(0.0, 0.0)])


def test_several_widths_survive_saving():
    from pegtutor.pilco import cost_from_dict

    cost = SaturatingCost([0.35, 0.45], width=(0.05, 0.25))
    again = cost_from_dict(json.loads(json.dumps(cost.to_dict())))
    x = samples(np.array([0.3, 0.5, 0.0, 0.0]), 0.01 * np.eye(D), n=50)
    np.testing.assert_array_equal(again(x), cost(x))
    assert again.widths == (0.05, 0.25)
