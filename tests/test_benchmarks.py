"""The swing-up benchmarks: the environments against physics written out independently, the
costs against the environments' geometry, and the cart-pole's one-step model and policy moments
against Monte Carlo on the real system."""

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from pegtutor.benchmarks import (
    CartPoleSwingUpEnv,
    GymPendulumSwingUp,
    cartpole_swingup,
    pendulum_swingup,
    upright_error,
)


# The cart-pole's state (position, velocity, unwrapped angle, angular velocity) has no bounds:
# PILCO's cart-pole runs on an endless track and the angle is not wrapped, so (-inf, inf) is the
# honest observation space.  Gymnasium's checker flags every infinite bound as "probably too
# low/high"; that is a heuristic for learners that normalise by the bounds, which PILCO does not.
# Likewise the action is the force in newtons, +-10 N as in pilco-matlab, not a space normalised
# to [-1, 1], and the environment has no render modes for the checker to try.
@pytest.mark.filterwarnings(
    "ignore:.*A Box observation space (minimum|maximum) value is -?infinity:UserWarning"
)
@pytest.mark.filterwarnings("ignore:.*For Box action spaces, we recommend using a symmetric")
@pytest.mark.filterwarnings("ignore:.*Not able to test alternative render modes")
def test_cart_pole_environment_passes_gymnasiums_checker():
    check_env(CartPoleSwingUpEnv())


def test_cart_pole_without_friction_or_force_keeps_its_energy():
    # total mechanical energy of a uniform rod (length l, mass m, theta = 0 hanging) on a cart
    env = CartPoleSwingUpEnv(obs_noise=0.0, max_steps=50)
    env.b = 0.0
    env.reset(seed=0)
    env.state = np.array([0.0, 0.5, 3.0, 0.4])
    l, m, M, g = env.l, env.m, env.M, env.g

    def energy(z):
        _, v, w, th = z
        return (M + m) * v**2 / 2 + m * l**2 * w**2 / 6 + m * l * (v * w - g) * np.cos(th) / 2

    e0 = energy(env.state)
    for _ in range(30):
        env.step([0.0])
    assert energy(env.state) == pytest.approx(e0, rel=1e-6)


def test_pendulum_wrapper_runs_gymnasiums_dynamics_at_a_period_of_two_steps():
    env = GymPendulumSwingUp(repeat=2, spread=0.05)
    starts = np.array([env.reset(seed=s)[0] for s in range(200)])
    assert np.all(np.abs(starts[:, 0] - np.pi) < 0.3) and np.all(np.abs(starts[:, 1]) < 0.3)
    np.testing.assert_allclose(starts.std(0), 0.05, rtol=0.2)
    x, _ = env.reset(seed=1)
    th, w = x
    for _ in range(2):  # Pendulum-v1's step (g = 10, m = l = 1, dt = 0.05), written out here
        w = np.clip(w + (3 * 10 / 2 * np.sin(th) + 3.0 * 1.5) * 0.05, -8, 8)
        th = th + w * 0.05
    x1, *_ = env.step([1.5])
    np.testing.assert_allclose(x1, [th, w], rtol=1e-6)  # float32 torque inside Gymnasium


def test_the_tip_costs_are_zero_upright_and_agree_with_the_environment():
    cp = cartpole_swingup()
    env = cp.make_env(0)
    env.reset(seed=0)
    env.state = np.array([0.3, 0.0, 0.0, 2.0])
    tip = np.array(env._info()["tip"])
    d2 = np.sum((tip - [0.0, 0.5]) ** 2)
    assert cp.cost(env.state) == pytest.approx(1 - np.exp(-d2 / (2 * 0.25**2)))
    assert cp.cost(np.array([0.0, 1.0, -2.0, np.pi])) == pytest.approx(0.0, abs=1e-15)
    pe = pendulum_swingup()
    assert pe.cost(np.array([2 * np.pi, 0.3])) == pytest.approx(0.0, abs=1e-15)
    assert pe.cost(np.array([np.pi, 0.0])) == pytest.approx(1 - np.exp(-4 / 0.5))
    assert upright_error(np.array([2 * np.pi + 0.1, -0.2]), 0.0) == pytest.approx([0.1, 0.2])


@pytest.mark.slow
def test_cart_pole_one_step_model_and_policy_moments_match_the_real_system():
    """One random trial's worth of data near the start, the GP of PILCO (reading sin/cos of the
    angle), one step of moment matching from N(0, S0) under the benchmark's initial policy (the
    original's GP-mean policy through gSat): its mean and standard deviations must match Monte
    Carlo of the real cart-pole within a few percent.  This breaks if the environment, the
    angle handling, the policy moments or the GP fit break."""
    from pegtutor.pilco import PILCO, policy_input, propagate

    b = cartpole_swingup()
    env = b.make_env(0)
    env.obs_noise = 0.0
    agent = PILCO(env, b.make_policy(0), b.cost, 10, seed=0, progress=False, **{
        **b.pilco_kwargs, "n_random_trials": 12,
    })  # fmt: skip
    agent.run(0)
    # twelve random trials of 1 s keep the data near the start, where the check is made
    gp = agent.fit_model()
    m0, S0 = agent.start_distribution()
    m1, S1, *_ = propagate(gp, agent.policy, m0, S0, angle_dims=agent.angle_dims)
    rng = np.random.default_rng(1)
    x0 = rng.multivariate_normal(m0, S0, size=3000)
    x1 = []
    for x in x0:
        env.state = x.copy()
        u = agent.policy(policy_input(x, agent.angle_dims))
        env.step(u)
        x1.append(env.state.copy())
    x1 = np.array(x1)
    sd = np.sqrt(np.diag(S1))
    assert np.all(np.abs(x1.mean(0) - m1) <= 0.1 * sd + 0.01), (x1.mean(0), m1, sd)
    np.testing.assert_allclose(x1.std(0), sd, rtol=0.15)


# The benchmark end to end (seed 0 of pendulum_swingup() with its own settings: one random
# trial and one learned trial, which must hold the pendulum within 0.25 rad of upright for its
# last second, with its real and predicted costs as stored, to 0.1) is the checked output of
# notebook 11, which nbval runs on every test run.  It was also a test here: the same 65-90 s
# computation twice in CI.  The one-step test above checks the model and the policy's moments
# against the real system.


def test_cart_pole_with_the_originals_policy_starts_its_centres_at_the_start():
    """The default, ``policy="gp-mean"``: Deisenroth's GP-mean policy, its 10 centres drawn
    from the start N(0, 0.1^2 I) read through (x, x_dot, theta_dot, sin, cos), targets of size
    0.1, so its command at the start is small; ``policy="rbf"`` is the spread RBF network."""
    from pegtutor.policies import GPMeanPolicy

    pol = cartpole_swingup().make_policy(0)
    assert isinstance(pol, GPMeanPolicy) and pol.centres.shape == (10, 5)
    assert np.all(np.abs(pol.centres[:, :4]) < 0.5) and np.all(pol.centres[:, 4] > 0.95)
    np.testing.assert_allclose(pol.centres[:, 3] ** 2 + pol.centres[:, 4] ** 2, 1.0)
    assert np.all(np.abs(pol.targets) < 0.5)
    spread = cartpole_swingup(policy="rbf").make_policy(0)
    assert type(spread).__name__ == "RBFPolicy" and np.ptp(spread.centres[:, 4]) > 1.0
    with pytest.raises(ValueError, match="policy"):
        cartpole_swingup(policy="linear")


def test_cart_pole_centres_can_start_on_the_circle_of_sin_and_cos():
    """``centres="circle"``: the same draws of x, x_dot and theta_dot, and (sin, cos) of an
    angle uniform on the circle instead of two independent uniforms."""
    circle = cartpole_swingup(policy="rbf", centres="circle").make_policy(5).centres
    spread = cartpole_swingup(policy="rbf").make_policy(5).centres
    np.testing.assert_allclose(circle[:, 3] ** 2 + circle[:, 4] ** 2, 1.0)
    np.testing.assert_array_equal(circle[:, :3], spread[:, :3])
    assert np.ptp(np.arctan2(circle[:, 3], circle[:, 4])) > np.pi  # spread round the circle
    assert np.ptp(spread[:, 3] ** 2 + spread[:, 4] ** 2) > 0.3  # the default's are not on it
    with pytest.raises(ValueError, match="centres"):
        cartpole_swingup(centres="start")


def test_cart_pole_policies_can_saturate_as_the_originals_gsat():
    """``squash="sat"`` (the default): either policy is bounded by 10 (9 sin z + sin 3z) / 8,
    the original's gSat, with the same centres and weights as under the course's ``10 sin z``."""
    for kind in ("rbf", "gp-mean"):
        sat = cartpole_swingup(policy=kind).make_policy(3)
        sin = cartpole_swingup(policy=kind, squash="sin").make_policy(3)
        assert sat.squash == "sat" and sin.squash == "sin"
        np.testing.assert_array_equal(sat.params, sin.params)
        x = np.random.default_rng(0).normal(size=(7, 5))
        z = sin._raw(x)
        np.testing.assert_allclose(sat(x), 10 * (9 * np.sin(z) + np.sin(3 * z)) / 8)
    with pytest.raises(ValueError, match="squash"):
        cartpole_swingup(squash="tanh")


@pytest.mark.slow
def test_the_cart_pole_keeps_every_transition_past_300_in_a_sparse_gp_as_the_original():
    """Past 300 transitions the original's model is FITC on 300 pseudo-inputs (its
    ``dynmodel.induce``): the benchmark's model must then be a sparse GP fitted on all the
    data, not the newest 300 of a window, and long-term prediction must run on it."""
    from pegtutor.pilco import PILCO
    from pegtutor.sparse_gp import SparseGP

    b = cartpole_swingup()
    kw = {**b.pilco_kwargs, "n_random_trials": 8, "progress": False}
    agent = PILCO(b.make_env(0), b.make_policy(0), b.cost, b.horizon, seed=0, **kw)
    agent.run(0)
    X, _ = agent.training_set()
    assert len(agent.X) == len(X) == 320  # nothing forgotten
    gp = agent.fit_model()
    assert isinstance(gp, SparseGP) and gp.Xu_.shape == (300, 6)
    pred = agent.predict()
    assert np.all(np.isfinite(pred.means)) and 0 < pred.J <= b.horizon + 1


@pytest.mark.parametrize("policy", ["rbf", "gp-mean"])
def test_a_benchmark_run_checkpoints_and_resumes(tmp_path, policy):
    """The swing-ups' tip cost, angles, start distribution and (saturated) policies all go into
    a checkpoint: the reloaded run predicts exactly what the saved one did."""
    from pegtutor.angles import TipCost
    from pegtutor.pilco import PILCO

    b = cartpole_swingup(policy=policy, squash="sat")
    kw = {**b.pilco_kwargs, "progress": False}
    agent = PILCO(b.make_env(0), b.make_policy(0), b.cost, b.horizon, seed=0, **kw)
    agent.run(0)
    agent.fit_model()
    before = agent.predict()
    agent.save(tmp_path)
    again = PILCO.load(tmp_path, env=b.make_env(0), progress=False)
    assert isinstance(again.cost, TipCost) and again.policy.squash == "sat"
    assert type(again.policy) is type(agent.policy) and again.angle_dims == (3,)
    np.testing.assert_array_equal(again.policy.params, agent.policy.params)
    after = again.predict()
    np.testing.assert_array_equal(before.means, after.means)
    np.testing.assert_array_equal(before.covs, after.covs)


def _agent_with_last_trial(states):
    class Trial:
        pass

    class Agent:
        pass

    trial, agent = Trial(), Agent()
    trial.states, agent.history = np.asarray(states, dtype=float), [trial]
    return agent


def test_the_cart_poles_published_test_is_the_tip_within_8_cm_for_ten_consecutive_steps():
    b = cartpole_swingup()
    env = b.make_env(0)
    env.reset(seed=0)

    def tip_distance(z):  # through the environment's own geometry
        env.state = np.array(z, dtype=float)
        return float(np.hypot(*(np.array(env._info()["tip"]) - [0.0, 0.5])))

    # pole 0.1 rad off upright, the cart under the tip: the tip is on target though neither the
    # angle nor the cart is, so this test passes where solved() (0.25 rad and 0.2 m) may not
    leaning = [0.5 * np.sin(0.1), 0.0, 0.0, np.pi + 0.1]
    near = [0.079, 0.0, 0.0, np.pi]
    far = [0.081, 0.0, 0.0, np.pi]
    down = [0.0, 0.0, 0.0, 0.0]
    assert tip_distance(leaning) < 0.01 and tip_distance(near) < 0.08 < tip_distance(far)
    for run, ok in [([leaning] * 10, True), ([near] * 10, True), ([near] * 9, False)]:
        states = [down] * 5 + run + [far] * 3 + [down] * 5
        assert b.solved_as_published(_agent_with_last_trial(states)) is ok
    broken = [near] * 5 + [far] + [near] * 5  # ten steps near, but not consecutive
    assert b.solved_as_published(_agent_with_last_trial(broken)) is False
    assert pendulum_swingup().solved_as_published is None


def test_a_seed_records_the_papers_test_beside_its_own_and_the_summary_counts_both():
    from pegtutor.experiments.swing_up import run_one, summarise

    row = run_one(0, "cartpole", n_trials=0)  # the random trial alone: a second
    assert row["solved"] == [False] and row["solved_as_published"] == [False]
    assert (row["seed_set"], row["diagnosis"]) == ("development", None)  # nothing learned
    assert run_one(0, "pendulum", n_trials=0)["solved_as_published"] is None
    rows = [
        {"first_success": 3, "experience_s": 12.0, "seconds": [0, 5, 7],
         "solved_as_published": [False, True, True], "first_success_as_published": 2},
        {"first_success": None, "experience_s": None, "seconds": [0, 6, 8, 9],
         "solved_as_published": [False, False, True, False], "first_success_as_published": 3},
        {"first_success": None, "experience_s": None, "seconds": [0, 6],
         "solved_as_published": [False, False], "first_success_as_published": None},
    ]  # fmt: skip
    s = summarise(rows, n_trials=3)
    assert (s["succeeded"], s["succeeded_as_published"], s["trials_as_published_median"]) == (
        1, 2, 2.5,
    )  # fmt: skip
    assert s["success_rate_after"] == pytest.approx([0.0, 1 / 3, 1 / 3])
    for r in rows:
        r["solved_as_published"] = None
    assert summarise(rows, 3)["succeeded_as_published"] is None


def test_a_seed_runs_on_until_it_has_passed_both_tests(monkeypatch):
    import pegtutor.benchmarks as benchmarks
    from pegtutor.experiments.swing_up import run_one

    real = benchmarks.pendulum_swingup

    def scripted(**kwargs):  # its own test passes from the 2nd trial on, the paper's at the 4th
        b = real(**kwargs)
        b.solved = lambda agent: len(agent.history) >= 2
        b.solved_as_published = lambda agent: len(agent.history) == 4
        return b

    monkeypatch.setattr(benchmarks, "pendulum_swingup", scripted)
    row = run_one(0, "pendulum", n_trials=6, max_iter=1)
    assert row["solved"] == [False, True, True, True]
    assert row["solved_as_published"] == [False, False, False, True]
    assert (row["first_success"], row["first_success_as_published"]) == (2, 4)
    row = run_one(0, "pendulum", n_trials=2, max_iter=1)  # the budget ends it first
    assert len(row["real_costs"]) == 3 and row["first_success_as_published"] is None


@pytest.mark.parametrize("name", ["pendulum", "cartpole"])
def test_the_goal_error_and_hold_of_a_benchmark_agree_with_its_solved(name):
    """On agents with hand-made last trials, ``solved(agent)`` is the diagnosis ``"solved"``
    from the benchmark's ``goal_error`` and ``hold_steps``; the final states are drawn at,
    just inside and just outside the tolerances of solved() (0.25 rad; the cart's 0.2 m)."""
    from pegtutor.pilco import TrialRecord, diagnose

    b = {"pendulum": pendulum_swingup, "cartpole": cartpole_swingup}[name]()
    assert b.hold_steps == 11  # the last second of 0.1 s steps, both ends in
    angle, upright = (0, 0.0) if name == "pendulum" else (3, np.pi)
    rng = np.random.default_rng(1)

    def near(tol, n):  # the tolerance, the floats either side of it, well inside or outside
        v = [
            tol,
            np.nextafter(tol, 0),
            np.nextafter(tol, 1),
            tol * (1 + 1e-9),
            0.5 * tol,
            1.2 * tol,
        ]
        pick = rng.choice(6, n, p=[0.1, 0.04, 0.04, 0.04, 0.76, 0.02])
        return rng.choice([-1, 1], n) * np.array(v)[pick]

    def trial(k, states, kind="policy"):
        return TrialRecord(k, kind, 1.0, 1.0, 0.0, False, 0, 0, 0.0, states.tolist(),
                           states.tolist() if kind == "policy" else [])  # fmt: skip

    outcomes = []
    for _ in range(200):
        s = rng.normal(0, 0.05, (b.horizon + 1, 2 if name == "pendulum" else 4))
        s[:, angle] = upright + 2 * np.pi * rng.integers(-1, 2) + near(0.25, len(s))
        if name == "cartpole":
            s[:, 0] = near(0.2, len(s))
        start = np.zeros_like(s)
        start[:, angle] = upright  # the model has seen the goal
        agent = type("Agent", (), {})()
        agent.history = [trial(0, start, "random"), trial(1, s)]
        ok = bool(b.solved(agent))
        outcomes.append(ok)
        cause = diagnose(agent.history, b.goal_error, b.hold_steps).cause
        assert ok == (cause == "solved"), (ok, cause)
    assert 20 < sum(outcomes) < 180  # both outcomes drawn often


def _fake_pilco(real_states, plan_states):
    """A stand-in for PILCO whose trials are drawn by hand: the random trial hangs down, each
    learned trial runs ``real_states`` and records ``plan_states`` as its prediction."""
    from pegtutor.pilco import TrialRecord

    class FakePILCO:
        def __init__(self, env, policy, cost, horizon, seed=0, **kwargs):
            self.horizon, self.history = horizon, []

        def run(self, n):
            if not self.history:
                down = np.tile([np.pi, 0.0], (self.horizon + 1, 1)).tolist()
                self.history.append(TrialRecord(0, "random", 60.0, None, None, False, 0, 0,
                                                0.5, down))  # fmt: skip
            for _ in range(n):
                k = len(self.history)
                self.history.append(TrialRecord(k, "policy", 30.0, 20.0, 1.0, False, 0, 60 * k,
                                                1.5, real_states, plan_states))  # fmt: skip
            return self.history

    return FakePILCO


def test_a_seed_that_failed_carries_its_diagnosis_and_every_row_its_set(monkeypatch):
    import json

    import pegtutor.pilco as pilco
    from pegtutor.experiments.swing_up import run_one, seed_set

    # the pole never leaves the bottom, nor did it in the random trial: the model has never
    # seen the goal; drawn on a pendulum of 61 states, the plan going up as wished
    down = np.tile([np.pi, 0.0], (61, 1)).tolist()
    up = np.tile([0.0, 0.0], (61, 1)).tolist()
    monkeypatch.setattr(pilco, "PILCO", _fake_pilco(down, up))
    row = run_one(1003, "pendulum", n_trials=2)
    assert row["first_success"] is None and row["seed_set"] == "evaluation"
    assert row["diagnosis"]["cause"] == "model has not seen the goal"
    assert row["diagnosis"]["trial"] == 2 and row["diagnosis"]["first_at_goal_real"] is None
    json.dumps(row)  # JSON-ready
    # held upright all along: solved at the first learned trial, no diagnosis
    monkeypatch.setattr(pilco, "PILCO", _fake_pilco(up, up))
    row = run_one(4, "pendulum", n_trials=2)
    assert (row["first_success"], row["diagnosis"], row["seed_set"]) == (2, None, "development")
    assert [seed_set(s) for s in (0, 9, 10, 999, 1000, 1019, 1020)] == [
        "development", "development", None, None, "evaluation", "evaluation", None,
    ]  # fmt: skip


def test_the_report_headlines_the_evaluation_seeds_and_labels_the_development_ones(
    monkeypatch, tmp_path
):
    import pegtutor.experiments.swing_up as swing_up

    def row(seed, first):
        failed = {"cause": "policy search stuck", "reason": f"seed {seed} was stuck."}
        return {
            "seed": seed, "seed_set": swing_up.seed_set(seed), "first_success": first,
            "experience_s": None if first is None else 6.0 * first, "seconds": [0.0, 2.0],
            "solved_as_published": None, "first_success_as_published": None,
            "real_costs": [50.0, 20.0], "wall_s": 3.0, "diagnosis": None if first else failed,
        }  # fmt: skip

    firsts = {1000: 2, 1001: None, 1002: 4, 0: 2, 1: 2}  # evaluation 2 of 3, development 2 of 2

    def fake_map(fn, seeds, desc=None, on_result=None, **settings):
        assert fn is swing_up.run_one and settings == {"benchmark": "pendulum"}
        rows = [row(s, firsts[s]) for s in seeds]
        for r in rows:
            on_result(r["seed"], r)
        return rows

    monkeypatch.setattr(swing_up, "map_seeds", fake_map)
    sec = swing_up._section("pendulum", tmp_path, evaluation=(1000, 1001, 1002), development=(0, 1))
    text = sec.markdown
    assert "evaluation seeds (1000-1002, never used to choose a setting): **2 of 3 succeeded**" in (
        text
    )
    assert "development seeds (settings were chosen on these), seeds 0-1: 2 of 2 succeeded" in text
    assert text.count("**") == 2  # the only bold figure is the evaluation seeds'
    assert sec.results["evaluation"]["succeeded"] == 2 and sec.results["development"]["seeds"] == 2
    assert sec.results["evaluation"]["trials_median"] == 3.0  # of 2 and 4
    assert "| evaluation | 1001 | none | - | - | 20.0 | policy search stuck | 3 |" in text
    assert "| development | 0 | 2 | 12.0 | - | 20.0 | - | 3 |" in text
    assert "- evaluation seed 1001: seed 1001 was stuck." in text
    assert sorted(p.name for p in (tmp_path / "pendulum_swingup_seeds").iterdir()) == [
        f"seed_{s}.json" for s in (0, 1, 1000, 1001, 1002)
    ]
