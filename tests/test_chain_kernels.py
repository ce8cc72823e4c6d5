"""The compiled chain rule of a prediction step (pegtutor.pilco.chain_kernels) against the
NumPy chain rule of :mod:`pegtutor.pilco.propagation`, its oracle, and a compiled rollout's
policy gradient against finite differences.

The oracle comparisons switch only the chain rule (the moments come from the NumPy code on
both sides), so they agree to rounding; the whole compiled rollout (every kernel switched) is
compared with the NumPy one to the accuracy the moments' own rounding leaves after 40 steps,
and its gradient with central differences of its own J.
"""

from __future__ import annotations

import numpy as np
import pytest

import pegtutor.pilco.fused_step as fused_step
import pegtutor.pilco.propagation as propagation
from pegtutor.benchmarks import cartpole_swingup
from pegtutor.gp import GaussianProcess
from pegtutor.pilco import rollout
from pegtutor.policies import GPMeanPolicy, RBFPolicy

# one worker runs every test of the compiled kernels: each process compiles them once (numba
# takes seconds to tens of seconds), so they are compiled once in a CI run, not once a worker
pytestmark = pytest.mark.xdist_group("compiled-kernels")


def gp_of(n: int, D_in: int, E: int, seed: int) -> GaussianProcess:
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1.5, 1.5, size=(n, D_in))
    Y = 0.3 * np.sin(X @ rng.standard_normal((D_in, E))) + 0.01 * rng.standard_normal((n, E))
    gp = GaussianProcess().set_data(X, Y)
    gp.lengthscales = rng.uniform(0.7, 3.0, size=(E, D_in))
    gp.signal_var = rng.uniform(0.05, 0.3, size=E)
    gp.noise_var = gp.signal_var / 100.0**2
    return gp


def gaussian(D: int, seed: int, scale: float = 0.05):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((D, D))
    return 0.3 * rng.standard_normal(D), scale * A @ A.T / D


def derivatives(D: int, P: int, seed: int):
    rng = np.random.default_rng(seed)
    dS = rng.standard_normal((D, D, P))
    return rng.standard_normal((D, P)), 0.5 * (dS + dS.transpose(1, 0, 2))


def cartpole_case(seed: int, n: int = 60):
    """The cart-pole's step: state 4 with the angle at 3, the GP-mean policy on 5 inputs."""
    b = cartpole_swingup()
    return gp_of(n, 6, 4, seed), b.make_policy(seed), (3,), 4


def arm_case(seed: int):
    """The arm's step: state 4, no angles, an RBF policy of 20 centres, two commands."""
    rng = np.random.default_rng(seed)
    policy = RBFPolicy(rng.normal(0, 0.5, (20, 4)), 0.1 * rng.standard_normal((20, 2)),
                       [0.5] * 4, u_max=[0.3, 0.3])  # fmt: skip
    return gp_of(80, 6, 4, seed), policy, (), 4


def one_step(gp, policy, m, S, dm, dS, angle_dims, compiled_chain: bool, monkeypatch):
    monkeypatch.setattr(propagation, "compiled_kernels", lambda: compiled_chain)
    monkeypatch.setattr(fused_step, "angles_step", lambda *args: None)  # (their own test)
    monkeypatch.setattr(fused_step, "plain_step", lambda *args: None)
    return propagation.propagate_unchecked(gp, policy, m, S, dm, dS, angle_dims, False)


@pytest.mark.parametrize("case", [cartpole_case, arm_case])
@pytest.mark.parametrize("seed", [0, 1])
def test_the_compiled_chain_rule_equals_the_numpy_one(case, seed, monkeypatch):
    monkeypatch.setenv("PEGTUTOR_KERNELS", "numpy")  # the moments from the NumPy code
    gp, policy, angle_dims, D = case(seed)
    m, S = gaussian(D, seed + 10)
    if angle_dims:
        m[3] = np.pi * 0.7
    dm, dS = derivatives(D, policy.n_params, seed + 20)
    ref = one_step(gp, policy, m, S, dm, dS, angle_dims, False, monkeypatch)
    got = one_step(gp, policy, m, S, dm, dS, angle_dims, True, monkeypatch)
    for k in range(2):  # m1 and S1: the same code on both sides
        np.testing.assert_array_equal(got[k], ref[k])
    for k in (2, 3):  # dm1, dS1
        u, v = ref[k], got[k]
        assert v.shape == u.shape
        assert np.abs(u - v).max() <= 1e-12 * np.abs(u).max(), np.abs(u - v).max()


def cartpole_rollout(compiled: bool, monkeypatch, policy=None, grad=True, n=60):
    monkeypatch.setenv("PEGTUTOR_KERNELS", "compiled" if compiled else "numpy")
    gp, p, angle_dims, _ = cartpole_case(3, n)
    policy = p if policy is None else policy
    m0, S0 = np.zeros(4), np.diag([0.1**2] * 4)
    return rollout(gp, policy, cartpole_swingup().cost, m0, S0, 40, grad=grad,
                   angle_dims=angle_dims, noise=False)  # fmt: skip


def test_a_compiled_rollout_agrees_with_the_numpy_one(monkeypatch):
    ref = cartpole_rollout(False, monkeypatch)
    got = cartpole_rollout(True, monkeypatch)
    assert abs(got.J - ref.J) <= 1e-10 * abs(ref.J)
    assert np.abs(got.dJ - ref.dJ).max() <= 1e-8 * np.abs(ref.dJ).max()
    assert np.abs(got.covs - ref.covs).max() <= 1e-10 * np.abs(ref.covs).max()


def test_a_compiled_rollouts_gradient_equals_finite_differences(monkeypatch):
    policy = cartpole_case(3)[1]
    got = cartpole_rollout(True, monkeypatch, policy)
    p0 = policy.params.copy()
    rng = np.random.default_rng(0)
    for k in rng.choice(p0.size, size=6, replace=False):  # six parameters at random
        h = 1e-5 * max(1.0, abs(p0[k]))
        Js = []
        for sign in (1, -1):
            p = p0.copy()
            p[k] += sign * h
            policy.params = p
            Js.append(cartpole_rollout(True, monkeypatch, policy, grad=False).J)
        policy.params = p0
        fd = (Js[0] - Js[1]) / (2 * h)
        assert abs(got.dJ[k] - fd) <= 1e-5 * np.abs(got.dJ).max(), (k, got.dJ[k], fd)


def test_gp_mean_policy_case_is_the_cartpoles():
    assert isinstance(cartpole_case(0)[1], GPMeanPolicy)


def test_a_compiled_rollout_repeats_bit_for_bit_on_any_number_of_threads(monkeypatch):
    from pegtutor.parallel import thread_limit

    runs = []
    for threads in (1, 2, 1):  # 150 points: moment matching shares its pairs among threads
        with thread_limit(threads):
            runs.append(cartpole_rollout(True, monkeypatch, n=150))
    for other in runs[1:]:
        assert other.J == runs[0].J
        np.testing.assert_array_equal(other.dJ, runs[0].dJ)
        np.testing.assert_array_equal(other.covs, runs[0].covs)
