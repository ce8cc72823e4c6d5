"""The fused prediction step (pegtutor.pilco.fused_step) against the step of six compiled calls
(and so, through ``test_chain_kernels.py`` and the kernels' own tests, against the NumPy step),
its fall-back where a covariance is singular, and a fused rollout's gradient against finite
differences.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_chain_kernels import gp_of  # the same hand-set GPs as the chain rule's tests

import pegtutor.pilco.fused_step as fused_step
import pegtutor.pilco.propagation as propagation
from pegtutor.benchmarks import cartpole_swingup
from pegtutor.costs import SaturatingCost
from pegtutor.experiments.pilco_arm import arm_rbf_policy
from pegtutor.parallel import thread_limit
from pegtutor.pilco import rollout
from pegtutor.policies import RBFPolicy
from pegtutor.sparse_gp import SparseGP

# one worker runs every test of the compiled kernels: each process compiles them once
pytestmark = pytest.mark.xdist_group("compiled-kernels")
NAMES = ("m1", "S1", "dm1", "dS1", "mean_u", "cov_u")


def cartpole(seed: int, n: int = 60):
    """The cart-pole's step: state 4, the angle at 3, the GP-mean policy (``gSat``) on 5 inputs."""
    return gp_of(n, 6, 4, seed), cartpole_swingup().make_policy(seed), (3,)


def cartpole_fitc(seed: int):
    """The same on a FITC model (40 pseudo-inputs for 120 points)."""
    gp = gp_of(120, 6, 4, seed)
    sgp = SparseGP(n_pseudo=40, seed=0, pseudo_max_iter=10, n_restarts=0).fit(gp.X_, gp.Y_)
    return sgp, cartpole_swingup().make_policy(seed), (3,)


def pendulum(seed: int):
    """A pendulum's step: state 2, the angle at 0, an RBF policy with the sine squash."""
    rng = np.random.default_rng(seed)
    policy = RBFPolicy(rng.normal(0, 1, (15, 3)), 0.3 * rng.standard_normal((15, 1)),
                       [1.0, 0.8, 0.8], u_max=2.5, squash="sin")  # fmt: skip
    return gp_of(50, 4, 2, seed), policy, (0,)


def state(D: int, P: int, seed: int):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((D, D))
    m, S = 0.3 * rng.standard_normal(D), 0.05 * A @ A.T / D
    m[-1 if D == 4 else 0] = 0.7 * np.pi  # the angle
    dS = rng.standard_normal((D, D, P))
    return m, S, rng.standard_normal((D, P)), 0.5 * (dS + dS.transpose(1, 0, 2))


def six_call_step(gp, policy, m, S, dm, dS, angle_dims, noise, monkeypatch):
    with monkeypatch.context() as mp:
        mp.setattr(fused_step, "angles_step", lambda *args: None)
        mp.setattr(fused_step, "plain_step", lambda *args: None)
        return propagation.propagate_unchecked(gp, policy, m, S, dm, dS, angle_dims, noise)


def cartpole_shared(seed: int):
    """The cart-pole's step at 120 points: its pairs shared among the threads."""
    return cartpole(seed, 120)


@pytest.mark.parametrize("case", [cartpole, cartpole_shared, cartpole_fitc, pendulum])
@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("noise", [False, True])
def test_the_fused_step_equals_the_six_call_step(case, seed, noise, monkeypatch):
    monkeypatch.setenv("PEGTUTOR_KERNELS", "compiled")
    gp, policy, angle_dims = case(seed)
    m, S, dm, dS = state(gp.X_.shape[1] - policy.action_dim - len(angle_dims), policy.n_params,
                         seed + 10)  # fmt: skip
    with thread_limit(2):
        got = fused_step.angles_step(gp, policy, m, S, dm, dS, angle_dims, noise)
    assert got is not None  # the fused step applies here
    with thread_limit(1):  # the pairs on one thread: the same numbers, bit for bit
        one = fused_step.angles_step(gp, policy, m, S, dm, dS, angle_dims, noise)
    for u, v in zip([*got[:4], *got[4]], [*one[:4], *one[4]], strict=True):
        np.testing.assert_array_equal(u, v)
    ref = six_call_step(gp, policy, m, S, dm, dS, angle_dims, noise, monkeypatch)
    fields = [*got[:4], *got[4]], [*ref[:4], *ref[4]]
    for name, u, v in zip(NAMES, fields[1], fields[0], strict=True):
        assert v.shape == u.shape, name
        err = np.abs(u - v).max() / np.abs(u).max()
        assert err <= 1e-11, (name, err)
    assert not np.array_equal(got[3], dS)  # (a step, not its input handed back)


def test_semidefinite_is_the_eigenvalue_test_of_lift_rounding():
    """``semidefinite`` says what ``_lift_rounding``'s smallest eigenvalue says (at least
    -SYMMETRY_TOL max|S|), away from the boundary: singular matrices pass, indefinite ones and
    NaN do not."""
    from pegtutor.validation import SYMMETRY_TOL

    rng = np.random.default_rng(0)
    for D in (2, 5, 7):
        for ratio in (-100.0, -3.0, -0.3, 0.0, 1e-3):  # lambda_min / (SYMMETRY_TOL lambda_max)
            Q = np.linalg.qr(rng.standard_normal((D, D)))[0]
            lam = np.sort(rng.uniform(0.2, 1.0, D))
            lam[-1] = 1.0
            lam[0] = ratio * SYMMETRY_TOL
            A = (Q * lam) @ Q.T
            A = (A + A.T) / 2
            lam_min = np.linalg.eigvalsh(A)[0]
            expected = lam_min >= -SYMMETRY_TOL * np.abs(A).max()
            assert fused_step.semidefinite(A) == expected, (D, ratio, lam_min)
    assert not fused_step.semidefinite(np.full((3, 3), np.nan))


def test_the_fused_step_takes_a_singular_covariance_and_gives_way_to_a_lift(monkeypatch):
    """A state the policy reads without spread (a zero row and column in S) makes the joint
    covariance singular: the fused step takes it, as the six-call step does.  A joint
    covariance that rounding left indefinite (an eigenvalue of -3e-7 max|S|) is one the six-call
    step lifts, with a warning: the fused step declines it, and the six-call step makes it."""
    monkeypatch.setenv("PEGTUTOR_KERNELS", "compiled")
    gp, policy, angle_dims = cartpole(0)
    m, S, dm, dS = state(4, policy.n_params, 3)
    S[0, :] = S[:, 0] = 0.0
    got = fused_step.angles_step(gp, policy, m, S, dm, dS, angle_dims, False)
    assert got is not None
    ref = six_call_step(gp, policy, m, S, dm, dS, angle_dims, False, monkeypatch)
    for u, v in zip(ref[:4], got[:4], strict=True):
        assert np.abs(u - v).max() <= 1e-11 * np.abs(u).max()
    S[0, 0] = -3e-7 * np.abs(S).max()
    assert fused_step.angles_step(gp, policy, m, S, dm, dS, angle_dims, False) is None
    with pytest.warns(propagation.RoundingJitterWarning):
        got = propagation.propagate_unchecked(gp, policy, m, S, dm, dS, angle_dims, False)
    with pytest.warns(propagation.RoundingJitterWarning):
        ref = six_call_step(gp, policy, m, S, dm, dS, angle_dims, False, monkeypatch)
    for u, v in zip(ref[:4], got[:4], strict=True):
        np.testing.assert_array_equal(u, v)


def check_fused_rollout(monkeypatch, step, gp, policy, cost, m0, S0, horizon, **kw):
    """A rollout takes the fused ``step`` at every step, agrees with the six-call rollout (J to
    1e-10, dJ to 1e-8), and its dJ equals central differences of J on five parameters."""
    calls = []
    real = getattr(fused_step, step)

    def counted(*args):
        out = real(*args)
        calls.append(out is not None)
        return out

    monkeypatch.setattr(fused_step, step, counted)
    monkeypatch.setattr(fused_step, "rollout_whole_for", lambda *args: None)  # (its own test)
    got = rollout(gp, policy, cost, m0, S0, horizon, grad=True, **kw)
    assert len(calls) == horizon and all(calls)  # every step fused
    with monkeypatch.context() as mp:
        mp.setattr(fused_step, step, lambda *args: None)
        ref = rollout(gp, policy, cost, m0, S0, horizon, grad=True, **kw)
    assert abs(got.J - ref.J) <= 1e-10 * abs(ref.J)
    assert np.abs(got.dJ - ref.dJ).max() <= 1e-8 * np.abs(ref.dJ).max()
    p0 = policy.params.copy()
    rng = np.random.default_rng(1)
    for k in rng.choice(p0.size, size=5, replace=False):
        h = 1e-5 * max(1.0, abs(p0[k]))
        Js = []
        for sign in (1, -1):
            policy.params = p0 + sign * h * np.eye(p0.size)[k]
            Js.append(rollout(gp, policy, cost, m0, S0, horizon, **kw).J)
        policy.params = p0
        fd = (Js[0] - Js[1]) / (2 * h)
        assert abs(got.dJ[k] - fd) <= 1e-5 * np.abs(got.dJ).max(), (k, got.dJ[k], fd)


def test_a_rollout_takes_the_fused_step_and_its_gradient_equals_finite_differences(monkeypatch):
    monkeypatch.setenv("PEGTUTOR_KERNELS", "compiled")
    gp, policy, angle_dims = cartpole(3)
    m0, S0 = np.zeros(4), np.diag([0.1**2] * 4)
    check_fused_rollout(monkeypatch, "angles_step", gp, policy, cartpole_swingup().cost, m0, S0,
                        40, angle_dims=angle_dims, noise=False)  # fmt: skip


def check_whole_rollout(monkeypatch, gp, policy, cost, m0, S0, horizon, **kw):
    """The rollout as one compiled call gives the numbers of the rollout's loop over the same
    fused steps, bit for bit, whole and when it stops at step 7 (a step it declines) and the
    loop takes the rest."""
    real = fused_step.rollout_whole_for
    calls = []

    def counted(*args):
        out = real(*args)
        calls.append(out is not None)
        return out

    def stops_at_7(gp, policy, cost, m, S, dm, dS, horizon, angle_dims, noise):
        return real(gp, policy, cost, m, S, dm, dS, 7, angle_dims, noise)  # 7 steps, then stops

    def run(whole):
        with monkeypatch.context() as mp:
            mp.setattr(fused_step, "rollout_whole_for", whole)
            return rollout(gp, policy, cost, m0, S0, horizon, grad=True, **kw)

    ref = run(lambda *args: None)
    for got in (run(counted), run(stops_at_7)):
        for field in ("means", "covs", "cost_means", "cost_vars", "action_means", "action_covs"):
            np.testing.assert_array_equal(getattr(got, field), getattr(ref, field), field)
        assert got.J == ref.J
        np.testing.assert_array_equal(got.dJ, ref.dJ)
    assert calls == [True]


def test_a_cartpole_rollout_in_one_compiled_call_equals_the_loop(monkeypatch):
    monkeypatch.setenv("PEGTUTOR_KERNELS", "compiled")
    gp, policy, angle_dims = cartpole(5)
    check_whole_rollout(monkeypatch, gp, policy, cartpole_swingup().cost, np.zeros(4),
                        np.diag([0.1**2] * 4), 40, angle_dims=angle_dims, noise=False)  # fmt: skip


def test_the_fused_and_the_six_call_rollouts_compile_each_shared_kernel_once(monkeypatch):
    """The kernels both steps call are compiled for one set of argument types: a literal True
    passed from compiled code, or the angles' read-only moments passed from Python, would
    compile each of them a second time (a third of the compile time a learner waits through)."""
    from pegtutor import mm_kernels, policy_kernels, step_kernels
    from pegtutor.pilco import chain_kernels

    monkeypatch.setenv("PEGTUTOR_KERNELS", "compiled")
    gp, policy, angle_dims = cartpole(4)
    m0, S0, cost = np.zeros(4), np.diag([0.1**2] * 4), cartpole_swingup().cost
    for fused in (True, False):
        with monkeypatch.context() as mp:
            if not fused:
                mp.setattr(fused_step, "angles_step", lambda *args: None)
            for grad in (True, False):
                rollout(gp, policy, cost, m0, S0, 5, grad=grad, angle_dims=angle_dims)
    kernels = (mm_kernels.front, mm_kernels.back, mm_kernels.pairs, mm_kernels.one_pair,
               policy_kernels.policy_moments, step_kernels.trig_moments, chain_kernels.angles_chain)  # fmt: skip
    for kernel in kernels:
        assert len(kernel.signatures) == 1, (kernel.__name__, kernel.signatures)


# -- the step without angles (the arm's) ------------------------------------------------------


def arm(seed: int, n: int = 60):
    """The arm's step: state 4 (block position and velocity), its 20-centre RBF policy (two
    commands), a GP on the 6 inputs (x, u) with 4 outputs; ``n`` from 100 on shares its pairs
    among the threads."""
    return gp_of(n, 6, 4, seed), arm_rbf_policy(seed)


def arm_shared(seed: int):
    """The same at 120 points: its pairs shared among the threads."""
    return arm(seed, 120)


def arm_fitc(seed: int):
    gp = gp_of(160, 6, 4, seed)
    sgp = SparseGP(n_pseudo=120, seed=0, pseudo_max_iter=10, n_restarts=0).fit(gp.X_, gp.Y_)
    return sgp, arm_rbf_policy(seed)


def arm_state(P: int, seed: int):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((4, 4))
    m, S = np.array([0.45, 0.5, 0.0, 0.0]) + 0.1 * rng.standard_normal(4), 0.01 * A @ A.T
    dS = rng.standard_normal((4, 4, P))
    return m, S, rng.standard_normal((4, P)), 0.5 * (dS + dS.transpose(1, 0, 2))


@pytest.mark.parametrize("case", [arm, arm_shared, arm_fitc])
@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("noise", [False, True])
def test_the_plain_step_equals_the_six_call_step(case, seed, noise, monkeypatch):
    monkeypatch.setenv("PEGTUTOR_KERNELS", "compiled")
    gp, policy = case(seed)
    m, S, dm, dS = arm_state(policy.n_params, seed + 10)
    with thread_limit(2):
        got = fused_step.plain_step(gp, policy, m, S, dm, dS, noise)
    assert got is not None
    ref = six_call_step(gp, policy, m, S, dm, dS, (), noise, monkeypatch)
    fields = [*got[:4], *got[4]], [*ref[:4], *ref[4]]
    for name, u, v in zip(NAMES, fields[1], fields[0], strict=True):
        assert v.shape == u.shape, name
        err = np.abs(u - v).max() / np.abs(u).max()
        assert err <= 1e-11, (name, err)
    with thread_limit(1):  # the pairs on one thread: the same numbers, bit for bit
        one = fused_step.plain_step(gp, policy, m, S, dm, dS, noise)
    for u, v in zip([*got[:4], *got[4]], [*one[:4], *one[4]], strict=True):
        np.testing.assert_array_equal(u, v)


def test_the_plain_step_gives_way_to_a_lift(monkeypatch):
    """A joint covariance that rounding left indefinite is declined; the six-call step lifts it
    with its warning, as without the plain step."""
    monkeypatch.setenv("PEGTUTOR_KERNELS", "compiled")
    gp, policy = arm(0)
    m, S, dm, dS = arm_state(policy.n_params, 3)
    S[0, :] = S[:, 0] = 0.0
    S[0, 0] = -3e-7 * np.abs(S).max()
    assert fused_step.plain_step(gp, policy, m, S, dm, dS, False) is None
    with pytest.warns(propagation.RoundingJitterWarning):
        got = propagation.propagate_unchecked(gp, policy, m, S, dm, dS, (), False)
    with pytest.warns(propagation.RoundingJitterWarning):
        ref = six_call_step(gp, policy, m, S, dm, dS, (), False, monkeypatch)
    for u, v in zip(ref[:4], got[:4], strict=True):
        np.testing.assert_array_equal(u, v)


def test_an_arm_rollout_takes_the_plain_step_and_its_gradient_equals_finite_differences(
    monkeypatch,
):
    monkeypatch.setenv("PEGTUTOR_KERNELS", "compiled")
    gp, policy = arm(2, 120)
    cost = SaturatingCost(np.array([0.6, 0.3]), width=(0.05, 0.25))
    m0, S0 = np.array([0.3, 0.7, 0.0, 0.0]), np.diag([0.02**2] * 4)
    check_fused_rollout(monkeypatch, "plain_step", gp, policy, cost, m0, S0, 30)


def test_an_arm_rollout_in_one_compiled_call_equals_the_loop(monkeypatch):
    monkeypatch.setenv("PEGTUTOR_KERNELS", "compiled")
    gp, policy = arm(3)
    cost = SaturatingCost(np.array([0.6, 0.3]), width=(0.05, 0.25))
    m0, S0 = np.array([0.3, 0.7, 0.0, 0.0]), np.diag([0.02**2] * 4)
    check_whole_rollout(monkeypatch, gp, policy, cost, m0, S0, 30, noise=True)


def test_the_whole_rollout_leaves_a_cost_without_a_kernel_and_shared_pairs_to_the_loop(monkeypatch):
    """A cost that is not a tip cost or a sum of bumps, and pair sums shared among two threads,
    are the rollout's loop's (and the numbers are those of the loop, bit for bit)."""
    monkeypatch.setenv("PEGTUTOR_KERNELS", "compiled")
    gp, policy = arm(3)
    cost = SaturatingCost(np.array([0.6, 0.3]), width=(0.05, 0.25))
    m0, S0 = np.array([0.3, 0.7, 0.0, 0.0]), np.diag([0.02**2] * 4)
    dm, dS = np.zeros((4, policy.n_params)), np.zeros((4, 4, policy.n_params))

    class OwnCost:  # a cost of the user's own (with the saturating cost's numbers)
        def expected(self, m, S, grad=False, var=False):
            return cost.expected(m, S, grad, var)

    assert fused_step.rollout_whole_for(gp, policy, OwnCost(), m0, S0, dm, dS, 5, (), 1) is None
    shared, _ = arm_shared(0)
    with thread_limit(2):
        assert fused_step.rollout_whole_for(shared, policy, cost, m0, S0, dm, dS, 5, (), 1) is None
    with thread_limit(1):
        assert fused_step.rollout_whole_for(shared, policy, cost, m0, S0, dm, dS, 5, (), 1)
