"""PILCO: propagation against exact and Monte Carlo answers, dJ/dpsi against finite differences,
saving and resuming, and learning the puck."""

import warnings
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.optimize import minimize

import pegtutor.gp_fit
import pegtutor.pilco as pilco
from pegtutor.costs import Bump, ConstrainedCost, SaturatingCost
from pegtutor.gp import JitterWarning
from pegtutor.pilco import PILCO, DynamicsGP, rollout, simulate_gp
from pegtutor.policies import LinearPolicy, RBFPolicy
from pegtutor.policy_moments import symmetrise
from pegtutor.puck import PuckEnv

D, F = 4, 2
M0 = np.array([0.2, 0.75, 0.0, 0.0])
S0 = 1e-3 * np.eye(D)


# -- a linear-Gaussian stand-in for the GP: Delta = M x~ + c + noise, moments exact ---------------
class LinearModel:
    def __init__(self, seed=0):
        rng = np.random.default_rng(seed)
        M = np.zeros((D, D + F))
        M[0, 2] = M[1, 3] = 0.1
        M[2, 2] = M[3, 3] = -0.1
        M[2, 4] = M[3, 5] = 0.2
        self.M = M + 0.01 * rng.normal(size=M.shape)
        self.c = 0.01 * rng.normal(size=D)
        self.N = 1e-5 * np.eye(D)


def linear_moment_match(model, m, S, grad, gain=False, noise=True):
    M = model.M
    E, Dt = M.shape
    N = model.N if noise else 0.0
    r = SimpleNamespace(mean=M @ m + model.c, cov=M @ S @ M.T + N, cross_cov=S @ M.T)
    if grad:
        r.dmean_dm = M
        r.dmean_dS = np.zeros((E, Dt, Dt))
        r.dcov_dm = np.zeros((E, E, Dt))
        r.dcov_dS = symmetrise(np.einsum("ai,bj->abij", M, M))
        r.dcross_dm = np.zeros((Dt, E, Dt))
        r.dcross_dS = symmetrise(np.einsum("ki,ej->keij", np.eye(Dt), M))
    return r


@pytest.fixture
def linear_model(monkeypatch):
    monkeypatch.setattr(pilco.propagation, "_moment_match", linear_moment_match)
    return LinearModel()


def policies():
    rng = np.random.default_rng(3)
    return {
        "linear": LinearPolicy(0.3 * rng.normal(size=(F, D)), 0.1 * rng.normal(size=F)),
        "rbf": RBFPolicy.random(M0, 0.2, F, n_basis=4, u_max=1.0, weight_scale=0.3, seed=1),
    }


COSTS = {
    "saturating": SaturatingCost([0.7, 0.2], width=0.3),
    "constrained": ConstrainedCost(
        [Bump((0.7, 0.2), 0.2)], [Bump((0.45, 0.5), (0.05, 0.1), weight=1.0)]
    ),
}


def fd_gradient(policy, J, h=1e-6):
    """Five-point central differences of J with respect to each parameter (error O(h^4))."""
    p0 = policy.params.copy()
    g = np.zeros(p0.size)
    for k in range(p0.size):
        e = np.zeros(p0.size)
        e[k] = h
        values = []
        for step in (2, 1, -1, -2):
            policy.params = p0 + step * e
            values.append(J())
        g[k] = (-values[0] + 8 * values[1] - 8 * values[2] + values[3]) / (12 * h)
    policy.params = p0
    return g


def test_linear_system_propagation_is_exact(linear_model):
    """With a linear model and a linear policy, x' = G x + h exactly: compare the recursion."""
    policy = policies()["linear"]
    pred = rollout(linear_model, policy, COSTS["saturating"], M0, S0, horizon=12)
    Mx, Mu = linear_model.M[:, :D], linear_model.M[:, D:]
    G = np.eye(D) + Mx + Mu @ policy.A
    h = Mu @ policy.b + linear_model.c
    m, S = M0, S0
    for _ in range(12):
        m, S = G @ m + h, G @ S @ G.T + linear_model.N
    np.testing.assert_allclose(pred.means[-1], m, atol=1e-12)
    np.testing.assert_allclose(pred.covs[-1], S, atol=1e-12)


@pytest.mark.parametrize("cost", list(COSTS))
@pytest.mark.parametrize("name", ["linear", "rbf"])
def test_chain_rule_through_the_horizon(linear_model, name, cost):
    """dJ/dpsi (Eq 3-19) through policy, propagation and cost, on a linear model."""
    policy = policies()[name]
    c = COSTS[cost]
    pred = rollout(linear_model, policy, c, M0, S0, 15, grad=True)
    fd = fd_gradient(policy, lambda: rollout(linear_model, policy, c, M0, S0, 15).J)
    assert np.linalg.norm(pred.dJ - fd) <= 1e-5 * np.linalg.norm(fd)


# -- with the real GP and moment matching (issue 6) ------------------------------------------------
def puck_data(n_trials=3, steps=25, seed=0):
    """Transitions of the puck under smooth random forces."""
    env = PuckEnv(noise_std=0.002)
    rng = np.random.default_rng(seed)
    X, Y = [], []
    for k in range(n_trials):
        x, _ = env.reset(seed=seed + k)
        u = np.zeros(2)
        for _ in range(steps):
            u = np.clip(0.7 * u + 0.6 * rng.normal(size=2), -1, 1)
            x1, *_ = env.step(u)
            X.append(np.concatenate([x, u]))
            Y.append(x1 - x)
            x = x1
    return np.array(X), np.array(Y)


@pytest.fixture(scope="module")
def puck_gp():
    pytest.importorskip("pegtutor.moment_matching")
    X, Y = puck_data()
    return DynamicsGP(n_restarts=0, seed=0).fit(X, Y)


@pytest.mark.parametrize("cost", list(COSTS))
@pytest.mark.parametrize("name", ["linear", "rbf"])
def test_policy_gradient_matches_finite_differences(puck_gp, name, cost):
    """The acceptance test of Eq 3-19: relative error <= 1e-5, both policies, both costs.

    The moment-matching variance (Eq 3-17) is a difference of large terms, so J carries
    round-off of about 1e-10: steps of 1e-6 would measure that noise, not the slope.  We use
    h = 1e-3 with a five-point stencil (truncation error O(h^4)).
    """
    policy = policies()[name]
    c = COSTS[cost]
    pred = rollout(puck_gp, policy, c, M0, S0, 10, grad=True)
    fd = fd_gradient(policy, lambda: rollout(puck_gp, policy, c, M0, S0, 10).J, h=1e-3)
    assert np.linalg.norm(pred.dJ - fd) <= 1e-5 * np.linalg.norm(fd)


def test_rollout_matches_monte_carlo_through_the_gp(puck_gp):
    """Moment matching keeps the exact first two moments of each one-step prediction but
    replaces the true (non-Gaussian) state law by a Gaussian before the next step, so after
    a horizon the moments differ from Monte Carlo a little.  On this smooth system we ask
    for the mean within 0.25 predicted standard deviations (+ 2 mm) and each standard
    deviation within 25 %."""
    policy = LinearPolicy(np.array([[-1.0, 0, -0.5, 0], [0, -1.0, 0, -0.5]]), [0.7, 0.2])
    policy.params = policy.params  # fixed, smooth
    pred = rollout(puck_gp, policy, COSTS["saturating"], M0, S0, 10)
    particles = simulate_gp(puck_gp, policy, M0, S0, 10, n_particles=4000, seed=0)
    final = particles[-1]
    sd = np.sqrt(np.diag(pred.covs[-1]))
    assert np.all(np.abs(final.mean(0) - pred.means[-1]) <= 0.25 * sd + 2e-3)
    np.testing.assert_allclose(final.std(0), sd, rtol=0.25)


def test_save_and_load_give_identical_predictions(tmp_path):
    pytest.importorskip("pegtutor.moment_matching")
    env = PuckEnv()
    policy = LinearPolicy.zeros(D, F, u_max=1.0)
    agent = PILCO(
        env,
        policy,
        COSTS["saturating"],
        horizon=15,
        max_iter=10,
        n_restarts=0,
        gp_n_restarts=0,
        save_dir=tmp_path,
        progress=False,
    )
    agent.run(1)
    before = agent.predict()
    again = PILCO.load(tmp_path, env=PuckEnv(), progress=False)
    after = again.predict()
    np.testing.assert_array_equal(before.means, after.means)
    np.testing.assert_array_equal(before.covs, after.covs)
    assert [r.real_cost for r in again.history] == [r.real_cost for r in agent.history]
    np.testing.assert_array_equal(again.X, agent.X)
    # and it resumes: one more trial, numbered after the saved ones
    again.run(1)
    assert [r.trial for r in again.history] == [0, 1, 2]


def test_the_model_fits_curbs_are_settings_that_bind_and_survive_a_checkpoint(tmp_path):
    """The puck is nearly linear, so evidence maximisation runs its length scales up to the
    curb: 30 input standard deviations by default, 1000 when asked (Deisenroth's code lets them
    reach about 100), never beyond; the ratio sigma_f / sigma_n stays within its own curb.  A
    resumed run fits with the curbs it was started with."""
    settings = dict(horizon=10, n_restarts=0, gp_n_restarts=0, progress=False)

    def ratios(agent):
        X, _ = agent.training_set()
        gp = agent.fit_model()
        snr = np.sqrt(gp.signal_var / gp.noise_var)
        return (gp.lengthscales / X.std(0)).max(), snr.max()

    for limit, snr_limit in ((None, None), (1000.0, 50.0)):
        kw = {} if limit is None else {"gp_max_lengthscale": limit, "gp_max_snr": snr_limit}
        agent = PILCO(
            PuckEnv(),
            LinearPolicy.zeros(D, F, u_max=1.0),
            COSTS["saturating"],
            save_dir=tmp_path / str(limit),
            **kw,
            **settings,
        )
        agent.run(0)
        ell, snr = ratios(agent)
        expected = 30.0 if limit is None else limit
        assert ell == pytest.approx(expected, rel=1e-6)
        assert snr <= (500.0 if snr_limit is None else snr_limit) * (1 + 1e-9)
        resumed = PILCO.load(tmp_path / str(limit), env=PuckEnv(), progress=False)
        assert ratios(resumed)[0] == pytest.approx(expected, rel=1e-6)


def test_a_warm_started_model_fit_goes_on_from_the_last_one_across_a_checkpoint(
    tmp_path, monkeypatch
):
    pytest.importorskip("pegtutor.moment_matching")
    settings = dict(horizon=10, max_iter=3, n_restarts=0, gp_n_restarts=0, progress=False)

    def policy():  # a new one each run: the search changes a policy in place
        return LinearPolicy.zeros(D, F, u_max=1.0)

    cost = COSTS["saturating"]
    straight = PILCO(PuckEnv(), policy(), cost, gp_warm_start=True, **settings)
    straight.run(2)
    gp = straight.gp
    assert gp.warm_start
    # the same run, saved after its first learned trial and resumed from disk
    saved = PILCO(
        PuckEnv(), policy(), cost, gp_warm_start=True, save_dir=tmp_path / "run", **settings
    )
    saved.run(1)
    resumed = PILCO.load(tmp_path / "run", env=PuckEnv(), progress=False)
    assert resumed.gp_warm_start
    resumed.run(1)
    assert straight.gp is gp  # refitted in place, as scikit-learn's warm_start does
    for name in ("lengthscales", "signal_var", "noise_var"):
        np.testing.assert_allclose(getattr(resumed.gp, name), getattr(gp, name), rtol=1e-9)
    # the next fit's first start is this optimum (log l, log alpha^2, log alpha^2/sigma^2)
    starts = []

    def spy(fun, x0, **kwargs):
        starts.append(np.array(x0))
        return minimize(fun, x0, **kwargs)

    monkeypatch.setattr(pegtutor.gp_fit, "minimize", spy)
    expected = np.c_[
        np.log(gp.lengthscales), np.log(gp.signal_var), np.log(gp.signal_var / gp.noise_var)
    ]
    assert straight.fit_model() is gp
    np.testing.assert_allclose(np.array(starts), expected, rtol=1e-12, atol=1e-12)
    cold = PILCO(PuckEnv(), policy(), cost, **settings)
    cold.run(0)
    first = cold.fit_model()
    assert cold.fit_model() is not first and not first.warm_start


def test_predict_noise_reaches_every_prediction_and_survives_a_checkpoint(tmp_path):
    pytest.importorskip("pegtutor.moment_matching")
    settings = dict(horizon=10, max_iter=3, n_restarts=0, gp_n_restarts=0, progress=False)
    policy = LinearPolicy.zeros(D, F, u_max=1.0)
    agent = PILCO(
        PuckEnv(), policy, COSTS["saturating"], predict_noise=False, save_dir=tmp_path, **settings
    )
    agent.run(1)
    args = (agent.gp, agent.policy, agent.cost, agent.m0, agent.start_cov, 10)
    latent = rollout(*args, noise=False)
    np.testing.assert_array_equal(agent.predict().covs, latent.covs)
    again = PILCO.load(tmp_path, env=PuckEnv(), progress=False)
    assert again.predict_noise is False
    np.testing.assert_array_equal(again.predict().covs, latent.covs)
    assert not np.allclose(rollout(*args).covs[-1], latent.covs[-1])


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_pilco_learns_the_puck_in_five_trials(seed):
    pytest.importorskip("pegtutor.moment_matching")
    env = PuckEnv()
    cost = SaturatingCost(env.target, width=0.25)
    agent = PILCO(
        env,
        LinearPolicy.zeros(D, F, u_max=1.0),
        cost,
        horizon=30,
        seed=seed,
        progress=False,
        n_restarts=0,
        max_iter=50,
        gp_n_restarts=0,
    )
    for _ in range(4):  # 1 random trial + at most 4 learned ones = 5 trials
        agent.run(1)
        if agent.history[-1].success:
            break
    assert agent.history[-1].success, [r.real_cost for r in agent.history]
    final = np.array(agent.history[-1].states[-1][:2])
    assert np.linalg.norm(final - env.target) <= env.success_radius


def test_the_bfgs_search_goes_on_to_the_minimum_where_l_bfgs_b_stops_short(linear_model):
    """``optimiser="BFGS"`` (Deisenroth's search) finds the minimum of J on the exact linear
    model, checked against a search run to machine precision, where L-BFGS-B's usual stopping
    rules end a little above it."""
    cost = COSTS["saturating"]

    def J(p):
        policy = policies()["linear"]
        policy.params = p
        pred = rollout(linear_model, policy, cost, M0, S0, 8, grad=True)
        return pred.J, pred.dJ

    p0 = policies()["linear"].params
    tight = {"maxiter": 5000, "ftol": 1e-15, "gtol": 1e-12}
    best = minimize(J, p0, jac=True, method="L-BFGS-B", options=tight).fun
    found = {}
    for method in pilco.OPTIMISERS:
        policy = policies()["linear"]
        found[method] = pilco.optimise_policy(
            linear_model, policy, cost, M0, S0, 8, max_iter=200, optimiser=method
        )["J"]
    assert J(p0)[0] > best + 0.1  # there is something to find
    assert found["BFGS"] == pytest.approx(best, abs=1e-8)
    assert found["L-BFGS-B"] > best + 1e-6  # stopped by its tolerances, not by max_iter
    with pytest.raises(ValueError, match="optimiser must be one of"):
        pilco.optimise_policy(linear_model, policies()["linear"], cost, M0, S0, 8, optimiser="CG")


def test_pilco_runs_bfgs_for_maxiter_without_a_gradient_tolerance_and_a_checkpoint_keeps_it(
    tmp_path, monkeypatch
):
    pytest.importorskip("pegtutor.moment_matching")
    calls = []
    real_minimize = pilco.search.minimize

    def spy(fun, x0, **kwargs):
        calls.append((kwargs["method"], kwargs["options"]))
        return real_minimize(fun, x0, **kwargs)

    monkeypatch.setattr(pilco.search, "minimize", spy)
    settings = dict(horizon=10, max_iter=4, n_restarts=0, gp_n_restarts=0, progress=False)
    agent = PILCO(
        PuckEnv(),
        LinearPolicy.zeros(D, F, u_max=1.0),
        COSTS["saturating"],
        optimiser="BFGS",
        save_dir=tmp_path,
        **settings,
    )
    agent.run(1)
    assert calls == [("BFGS", {"maxiter": 4, "gtol": 1e-12})]
    assert PILCO.load(tmp_path, env=PuckEnv(), progress=False).optimiser == "BFGS"


def test_bad_input_raises(linear_model):
    with pytest.raises(ValueError, match="horizon"):
        rollout(linear_model, policies()["linear"], COSTS["saturating"], M0, S0, 0)
    with pytest.raises(ValueError, match="policy maps"):
        PILCO(PuckEnv(), LinearPolicy.zeros(3, 2), COSTS["saturating"], 10)


def test_collision_probability_matches_the_normal_cdf():
    """A Gaussian block centre next to the wall: independent axes, so P is a product of CDFs."""
    from scipy.stats import norm

    from pegtutor.pilco import collision_probability
    from pegtutor.scene import obstacle_scene

    scene = obstacle_scene()
    wall = scene.walls[0]
    m = np.array([wall.center[0] - 0.04, wall.y1 + 0.01, 0.0, 0.0])
    sd = 0.03
    half = scene.block_size / 2
    px = norm.cdf((wall.x1 + half - m[0]) / sd) - norm.cdf((wall.x0 - half - m[0]) / sd)
    py = norm.cdf((wall.y1 + half - m[1]) / sd)
    got = collision_probability(scene, [m], [sd**2 * np.eye(4)], n_samples=100_000)[0]
    assert abs(got - px * py) < 0.01


def test_wall_contacts_count_only_walls_and_obstacles():
    from pegtutor.peg_task import wall_contacts
    from pegtutor.scene import obstacle_scene

    scene = obstacle_scene()
    count = wall_contacts(scene)
    name = scene.walls[0].name
    infos = [
        {"block_contacts": ["table left"], "hand_contacts": []},
        {"block_contacts": [name], "hand_contacts": []},
        {"block_contacts": [], "hand_contacts": [name]},
        {"block_contacts": ["hole floor"], "hand_contacts": []},
    ]
    assert count(infos) == 2


def test_the_arm_experiment_keeps_every_transition_in_fitc_once_it_outgrows_max_data(
    monkeypatch,
):
    """``run_pilco_on_arm`` hands its model settings to PILCO: past ``max_data`` the model is
    FITC on every transition, the random trial's included (a window would have dropped them),
    with ``n_pseudo`` pseudo-inputs; and ``arm_seed`` uses the experiment's own settings."""
    import pegtutor.experiments.pilco_arm as pa
    from pegtutor.costs import SaturatingCost
    from pegtutor.scene import default_scene
    from pegtutor.sparse_gp import SparseGP

    scene = default_scene()
    cost = SaturatingCost(scene.target, width=0.25)
    agent, _ = pa.run_pilco_on_arm(
        scene, cost, 0, 2, horizon=8, max_iter=2, max_data=12, n_pseudo=10
    )
    # the fit before the second learned trial saw both earlier trials: 16 > 12 transitions
    assert agent.history[-1].n_data == 16 and len(agent.X) == 24
    assert isinstance(agent.gp, SparseGP)
    assert agent.gp.Xu_.shape == (10, agent.X.shape[1])
    np.testing.assert_array_equal(agent.gp.X_, agent.X[:16])  # the oldest are still there

    seen = {}

    class Stop(Exception):
        pass

    def spy(*args, **kwargs):
        seen.update(kwargs)
        raise Stop

    monkeypatch.setattr(pa, "run_pilco_on_arm", spy)
    with pytest.raises(Stop):
        pa.arm_seed(0)
    assert (seen["max_data"], seen["n_pseudo"]) == (pa.MAX_DATA, pa.N_PSEUDO)


# -- the pit: a task that separates the linear and the RBF policy --------------------------------
def swing_then_brake(x: float, v: float) -> float:
    """A hand-written nonlinear policy for the pit: pump energy inside it, brake outside."""
    if x < 0.25:
        return np.sign(v) if abs(v) > 1e-3 else -1.0
    return float(np.clip(-3.0 * (x - 0.5) - 2.0 * v, -1.0, 1.0))


def test_the_pit_separates_linear_from_nonlinear_feedback_on_the_true_dynamics():
    """Ground truth without PILCO: steady pushing cannot climb out, a swing can, and no
    squashed linear policy on a grid of gains comes near the swing's cost."""
    from pegtutor.experiments.pilco_pit import COST_WIDTH, HORIZON, best_linear_cost
    from pegtutor.puck import PitEnv

    env = PitEnv(max_steps=HORIZON)
    # a position-only force field is conservative: this barrier blocks any such policy
    assert env.potential(0.2) - env.potential(0.0) > env.u_max * 0.2
    s = np.zeros(2)
    for _ in range(HORIZON):
        s = env.dynamics(s, [env.u_max])
    assert s[0] < 0.2  # full force to the right all the time: still in the pit

    def cost(x):
        return 1 - np.exp(-((x - env.target) ** 2) / COST_WIDTH**2)

    s, total = np.zeros(2), cost(0.0)
    for _ in range(HORIZON):
        s = env.dynamics(s, [swing_then_brake(*s)])
        total += cost(s[0])
    assert total < 18.0 and abs(s[0] - env.target) < 0.15
    best = best_linear_cost(env, gain=8.0, n=31)
    assert best["cost"] > 22.0 > total + 4.0


@pytest.mark.slow
def test_pilco_with_an_rbf_policy_gets_out_of_the_pit_and_a_linear_one_does_not():
    pytest.importorskip("pegtutor.moment_matching")
    from pegtutor.experiments.pilco_pit import run_pilco_on_pit

    _, lin = run_pilco_on_pit("linear", seed=1, n_trials=3)
    _, rbf = run_pilco_on_pit("rbf", seed=1, n_trials=3, n_basis=10, max_iter=20)
    assert not any(r["out_of_pit"] for r in lin[1:])
    assert rbf[-1]["out_of_pit"] and rbf[-1]["final_distance"] < 0.1
    assert rbf[-1]["real_cost"] < min(r["real_cost"] for r in lin) - 4.0


class _RoundedPolicy:
    """A linear policy whose command covariance is reported ``shrink`` x max|S_u| too small:
    the joint covariance of (x, u) -- exactly singular for u = A x + b -- then has a slightly
    negative eigenvalue, as rounding can leave it."""

    def __init__(self, shrink):
        self.inner = LinearPolicy(np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0]]), np.zeros(F))
        self.shrink = shrink

    def moments(self, m, S, grad=False):
        pm = self.inner.moments(m, S, grad=grad)
        pm.cov = pm.cov - self.shrink * np.abs(pm.cov).max() * np.eye(F)
        return pm


def test_rounding_in_the_joint_covariance_is_lifted_with_a_warning(linear_model):
    S = 1e-2 * np.diag([1.0, 1.0, 0.5, 0.5])
    with pytest.warns(pilco.RoundingJitterWarning, match="joint covariance"):
        _, S1, *_ = pilco.propagate(linear_model, _RoundedPolicy(1e-7), M0, S)
    assert np.linalg.eigvalsh(S1)[0] > 0
    # the lift is of the size of the rounding: the result is the exact one to 1e-6
    exact = pilco.propagate(linear_model, _RoundedPolicy(0.0), M0, S)[1]
    assert np.abs(S1 - exact).max() < 1e-6 * np.abs(exact).max()
    # far from PSD is not rounding: a clear error, not a silent repair
    with pytest.raises(pilco.IndefiniteCovarianceError, match="more than rounding"):
        pilco.propagate(linear_model, _RoundedPolicy(1e-3), M0, S)


def test_policy_search_rejects_overflowing_steps_and_reports_jitter(linear_model, monkeypatch):
    cost = COSTS["saturating"]
    policy = policies()["rbf"]
    # a start whose length scales overflow to infinity is rejected, not propagated
    p = policy.params.copy()
    p[-D:] = 800.0
    with np.errstate(over="ignore"):
        policy.params = p
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = pilco.optimise_policy(linear_model, policy, cost, M0, S0, 5, max_iter=3)
    assert out["rejected"] >= 1 and out["J"] == 1e10
    # jitter inside the search is counted and summarised in one warning
    real_rollout = pilco.search.rollout

    def rollout_with_jitter(*args, **kwargs):
        warnings.warn("added jitter 1e-12", pilco.RoundingJitterWarning, stacklevel=2)
        return real_rollout(*args, **kwargs)

    monkeypatch.setattr(pilco.search, "rollout", rollout_with_jitter)
    policy = policies()["rbf"]
    with pytest.warns(JitterWarning, match="evaluations needed jitter") as record:
        out = pilco.optimise_policy(linear_model, policy, cost, M0, S0, 5, max_iter=3)
    assert out["jitter"] == out["evaluations"] > 1
    assert len(record) == 1
    assert out["J"] < real_rollout(linear_model, policies()["rbf"], cost, M0, S0, 5).J


def test_the_starts_of_a_search_share_the_threads_with_the_same_numbers(linear_model, monkeypatch):
    """Restarts run side by side on two threads give the one-thread search's numbers bit for
    bit, count each evaluation's jitter in its own thread, and leave the filters as they were."""
    import threading

    from pegtutor.parallel import thread_limit

    cost = COSTS["saturating"]
    real_rollout = pilco.search.rollout
    threads = set()

    def rollout_jittered_in_one_start(*args, **kwargs):  # jitter while the noisy starts run
        threads.add(threading.current_thread().name)
        if kwargs and args[1].params[0] != 0.0:
            warnings.warn("added jitter 1e-12", pilco.RoundingJitterWarning, stacklevel=2)
        return real_rollout(*args, **kwargs)

    monkeypatch.setattr(pilco.search, "rollout", rollout_jittered_in_one_start)
    filters = list(warnings.filters)
    out, params = {}, {}
    for n in (1, 2):
        policy = policies()["linear"]
        policy.params = np.zeros_like(policy.params)
        threads.clear()
        with thread_limit(n), pytest.warns(JitterWarning, match="evaluations needed jitter"):
            out[n] = pilco.optimise_policy(
                linear_model,
                policy,
                cost,
                M0,
                S0,
                6,
                n_restarts=3,
                max_iter=15,
                seed=4,
                parallel=True,
            )
        params[n] = policy.params.copy()
        assert len(threads) == n  # the starts ran on n threads
    assert out[1] == out[2] and len(out[2]["runs"]) == 4
    np.testing.assert_array_equal(params[1], params[2])
    policy = policies()["linear"]
    policy.params = np.zeros_like(policy.params)
    with thread_limit(2), pytest.warns(JitterWarning):  # in turn (NumPy's default): the same
        assert out[1] == pilco.optimise_policy(
            linear_model, policy, cost, M0, S0, 6, n_restarts=3, max_iter=15, seed=4
        )
    np.testing.assert_array_equal(params[1], policy.params)
    # the evaluation at the start of zeros never jitters; the noisy starts always do
    assert 0 < out[2]["jitter"] < out[2]["evaluations"]
    assert warnings.filters == filters


# -- start distributions ----------------------------------------------------------------------------
class NoisyStartPuck(PuckEnv):
    """The puck whose start position is drawn from N(start, diag(sd^2)) at every reset."""

    def __init__(self, sd=(0.01, 0.01), **kwargs):
        super().__init__(**kwargs)
        self.sd = np.asarray(sd, dtype=float)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed, options=options)
        self.state[:2] += self.sd * self.np_random.standard_normal(2)
        return self.state.copy(), self._info()


def test_planned_start_covariance_matches_the_spread_of_the_starts():
    sd = np.array([0.03, 0.015])
    agent = PILCO(
        NoisyStartPuck(sd),
        LinearPolicy.zeros(D, F, u_max=1.0),
        COSTS["saturating"],
        horizon=1,
        n_random_trials=400,
        progress=False,
    )
    agent.run(0)
    m0, S0 = agent.start_distribution()
    # against the true start distribution: N((start, 0, 0), diag(sd^2, floor, floor))
    truth = np.diag([sd[0] ** 2, sd[1] ** 2, 1e-4, 1e-4])
    # the sample variance of 400 draws is within ~3 x sqrt(2/400) = 21 % of the truth
    np.testing.assert_allclose(np.diag(S0), np.diag(truth), rtol=0.21)
    assert abs(S0[0, 1]) < 3 * sd[0] * sd[1] / np.sqrt(400)
    np.testing.assert_allclose(m0[:2], agent.env.start, atol=3 * sd.max() / np.sqrt(400))
    np.testing.assert_allclose(m0[2:], 0.0, atol=1e-12)


def test_a_fixed_start_plans_from_the_floor_and_given_settings_win():
    agent = PILCO(
        PuckEnv(), LinearPolicy.zeros(D, F), COSTS["saturating"], 1, n_random_trials=3,
        progress=False, start_cov_floor=4e-4,
    )  # fmt: skip
    agent.run(0)
    m0, S0 = agent.start_distribution()
    np.testing.assert_array_equal(S0, 4e-4 * np.eye(D))
    np.testing.assert_allclose(m0, np.r_[agent.env.start, 0, 0])
    given = PILCO(
        PuckEnv(), LinearPolicy.zeros(D, F), COSTS["saturating"], 1, progress=False,
        start_mean=M0, start_cov=0.01,
    )  # fmt: skip
    m0, S0 = given.start_distribution()
    np.testing.assert_array_equal(m0, M0)
    np.testing.assert_array_equal(S0, 0.01 * np.eye(D))
    with pytest.raises(ValueError, match="start_cov"):
        PILCO(PuckEnv(), LinearPolicy.zeros(D, F), COSTS["saturating"], 1, start_cov=np.eye(3))
    with pytest.raises(ValueError, match="start_mean"):
        PILCO(PuckEnv(), LinearPolicy.zeros(D, F), COSTS["saturating"], 1, start_mean=[0, 1])
    with pytest.raises(ValueError, match="start_cov_floor"):
        PILCO(PuckEnv(), LinearPolicy.zeros(D, F), COSTS["saturating"], 1, start_cov_floor=0)


def test_a_start_far_outside_the_plan_warns_and_does_not_crash():
    pytest.importorskip("pegtutor.moment_matching")
    env = NoisyStartPuck((0.01, 0.01))
    agent = PILCO(
        env, LinearPolicy.zeros(D, F, u_max=1.0), COSTS["saturating"], horizon=5,
        start_cov=1e-6, max_iter=2, n_restarts=0, gp_n_restarts=0, progress=False,
    )  # fmt: skip
    agent.run(0)
    env.start = env.start + 0.2  # 200 planned standard deviations away
    with pytest.warns(pilco.StartOutsideWarning, match="Mahalanobis"):
        agent.run(1)
    assert len(agent.history) == 2


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_pilco_learns_the_puck_with_a_noisy_start(seed):
    pytest.importorskip("pegtutor.moment_matching")
    env = NoisyStartPuck((0.01, 0.01))
    cost = SaturatingCost(env.target, width=0.25)
    agent = PILCO(
        env, LinearPolicy.zeros(D, F, u_max=1.0), cost, horizon=30, seed=seed, progress=False,
        n_restarts=0, max_iter=50, gp_n_restarts=0,
    )  # fmt: skip
    for _ in range(4):  # 1 random trial + at most 4 learned ones, as with the fixed start
        agent.run(1)
        if agent.history[-1].success:
            break
    assert agent.history[-1].success, [r.real_cost for r in agent.history]
    starts = agent.observed_starts()
    assert np.ptp(starts[:, :2], axis=0).max() > 0.005  # the starts really differed


def test_random_commands_held_for_random_hold_steps_and_kept_in_a_checkpoint(tmp_path):
    """``random_hold=k``: the random trial's commands are uniform draws, each held for k steps
    (the last block shorter); k = 1 draws every step, as before; the setting survives a save."""
    kw = {"horizon": 12, "progress": False, "n_random_trials": 1}
    held = PILCO(PuckEnv(), LinearPolicy.zeros(D, F), COSTS["saturating"], random_hold=5, **kw)
    held.run(0)
    u = held.X[:, -F:]
    blocks = [u[0:5], u[5:10], u[10:12]]
    for b in blocks:
        np.testing.assert_array_equal(b, np.broadcast_to(b[0], b.shape))
    assert not np.allclose(u[4], u[5]) and not np.allclose(u[9], u[10])
    low, high = held.env.action_space.low, held.env.action_space.high
    assert np.all((u >= low) & (u <= high))
    every = PILCO(PuckEnv(), LinearPolicy.zeros(D, F), COSTS["saturating"], **kw)
    every.run(0)
    assert len(np.unique(every.X[:, -F:], axis=0)) == 12  # a new draw every step
    # the first draw is the same: only the switching differs
    np.testing.assert_array_equal(every.X[0, -F:], u[0])
    held.save(tmp_path)
    assert PILCO.load(tmp_path, env=PuckEnv(), progress=False).random_hold == 5
    with pytest.raises(ValueError, match="random_hold"):
        PILCO(PuckEnv(), LinearPolicy.zeros(D, F), COSTS["saturating"], 5, random_hold=0)
