"""Bad input raises ValueError where it enters, and the message names the argument.

Each case is (public entry point, a call with one bad argument, the name the message must
contain).  The classes of bad input: NaN and inf, wrong shapes, indefinite or asymmetric
covariances, zero or negative widths / length scales / variances, non-integer or negative
counts and seeds, objects of the wrong kind.  ``pegtutor.exercises.check`` is left to its own
tests (it must never raise, whatever the answer).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pegtutor import validation
from pegtutor.angles import TipCost, check_angle_dims, trig_moments
from pegtutor.arm import (
    ArmSim,
    PegArmEnv,
    collect_transitions,
    random_command_excursion,
    run_episode,
)
from pegtutor.benchmarks import (
    CartPoleSwingUpEnv,
    GymPendulumSwingUp,
    cartpole_swingup,
    pendulum_swingup,
)
from pegtutor.costs import Bump, ConstrainedCost, SaturatingCost, expected_bump
from pegtutor.gp import GaussianProcess, cholesky_with_jitter, sample_prior, se_ard_kernel
from pegtutor.grid import PegGridEnv
from pegtutor.guidance import steps_to_return
from pegtutor.mdp import FiniteMDP, policy_evaluation, value_iteration, value_iteration_history
from pegtutor.moment_matching import (
    NegativeVarianceWarning,
    moment_match,
    moment_match_unchecked,
    sample_outputs,
    validate_gaussian,
)
from pegtutor.pilco import (
    PILCO,
    collision_probability,
    optimise_policy,
    propagate,
    rollout,
    simulate_gp,
)
from pegtutor.policies import GPMeanPolicy, LinearPolicy, RBFPolicy
from pegtutor.puck import PitEnv, PuckEnv
from pegtutor.qlearning import q_learning
from pegtutor.render import Camera
from pegtutor.reproduce import prepare_out, select
from pegtutor.scene import Scene, default_scene
from pegtutor.sparse_gp import SparseGP
from pegtutor.storage import write_npz
from pegtutor.systems import random_transitions, toy_regression
from pegtutor.video import fill_gaps, read_frames, smooth_track, write_video

NAN, INF = float("nan"), float("inf")
P2, R2 = np.full((2, 2, 2), 0.5), np.zeros((2, 2))
M2, C2 = np.zeros((2, 4)), np.tile(np.eye(4), (2, 1, 1))
I4 = np.eye(4)
M4 = np.zeros(4)
INDEFINITE = np.diag([1.0, -1.0, 1.0, 1.0])


def cost():
    return SaturatingCost([0.5, 0.5], 0.2)


def squashed():
    return LinearPolicy.zeros(4, 2, u_max=0.3)


def rbf(**kw):
    args = {"centres": np.zeros((3, 4)), "weights": np.zeros((3, 2)), "lengthscales": np.ones(4)}
    args.update(kw)
    return RBFPolicy(**args)


def gp():
    rng = np.random.default_rng(0)
    X = rng.standard_normal((20, 6))
    return GaussianProcess(seed=0).set_data(X, X[:, :4] * 0.1)


def pilco(**kw):
    return PILCO(PuckEnv(), squashed(), cost(), 10, progress=False, **kw)


def nan_start():
    """A policy whose matrix was set to NaN directly (not through ``params``)."""
    policy = squashed()
    policy.A = np.full_like(policy.A, NAN)
    return policy


def a_file():
    import tempfile

    fd, name = tempfile.mkstemp(suffix=".txt")
    os.close(fd)
    return name


def saved_with(env, policy):
    """A run of one random trial on ``env``, saved in a temporary folder (its path)."""
    import tempfile

    folder = tempfile.mkdtemp()
    agent = PILCO(env, policy, cost(), 5, progress=False, save_dir=folder)
    agent.run(0)
    agent.close()
    return folder


def frames():
    return np.zeros((4, 16, 16, 3), np.uint8)


def snr_1e7_gp():
    """A GP on 100 points of sin with a hand-set signal-to-noise ratio alpha / sigma of 1e7."""
    rng = np.random.default_rng(0)
    X = rng.standard_normal((100, 1))
    g = GaussianProcess(seed=0).set_data(X, np.sin(X) + 0.01 * rng.standard_normal((100, 1)))
    g.signal_var, g.noise_var, g.lengthscales = [1.0], [1e-14], [[1.0]]
    return g


def stepped(env, action):
    env.reset(seed=0)
    return env.step(action)


def with_params(policy, value):
    policy.params = np.full(policy.params.shape, value)


def no_trial():
    from types import SimpleNamespace

    return SimpleNamespace(history=[])  # an agent before its first trial


BIG_R = FiniteMDP(P2, np.full((2, 2), 1e308), 0.9)


CASES = [
    # costs and bumps
    ("SaturatingCost", lambda: SaturatingCost([0, NAN], 0.2), "target"),
    ("SaturatingCost", lambda: SaturatingCost([0, 0], NAN), "width"),
    ("SaturatingCost", lambda: SaturatingCost([0, 0], -0.1), "width"),
    ("SaturatingCost.expected", lambda: cost().expected(M4, INDEFINITE), "S"),
    ("SaturatingCost.__call__", lambda: cost()([NAN, NAN]), "x"),
    ("TipCost.__call__", lambda: TipCost(np.eye(2, 4), [0, 0], 1.0, [1])([NAN, 0.0]), "x"),
    ("SaturatingCost.expected", lambda: cost().expected(M4 + NAN, I4), "m"),
    ("SaturatingCost.expected", lambda: cost().expected(M4, np.eye(3)), "S"),
    ("SaturatingCost.expected", lambda: cost().expected(M4, I4 + 0.5 * np.eye(4, k=1)), "S"),
    (
        "ConstrainedCost.expected",
        lambda: ConstrainedCost([Bump((0.5, 0.5), 0.1)]).expected(M4, INDEFINITE),
        "S",
    ),
    ("ConstrainedCost", lambda: ConstrainedCost([]), "goal"),
    ("Bump", lambda: Bump((NAN, 0.5), 0.1), "centre"),
    ("Bump", lambda: Bump((0.5, 0.5), NAN), "width"),
    ("Bump", lambda: Bump((0.5, 0.5), [[1.0, 0.0], [0.0, -1.0]]), "width"),
    ("Bump", lambda: Bump((0.5, 0.5), 0.1, weight=NAN), "weight"),
    ("expected_bump", lambda: expected_bump(M4, I4, M4, INDEFINITE), "W"),
    ("expected_bump", lambda: expected_bump(M4, I4, [NAN] * 4, I4), "centres"),
    ("expected_bump", lambda: expected_bump(M4, -I4, M4, I4), "S"),
    # policies
    ("Policy.moments", lambda: squashed().moments(M4, -I4), "S"),
    ("Policy.moments", lambda: squashed().moments([NAN] * 4, I4), "m"),
    ("Policy.__call__", lambda: squashed()([NAN] * 4), "x"),
    ("LinearPolicy", lambda: LinearPolicy([[NAN] * 4] * 2, [0, 0]), "A"),
    ("LinearPolicy", lambda: LinearPolicy(np.zeros((2, 4)), [0, 0], u_max=-1), "u_max"),
    ("LinearPolicy.zeros", lambda: LinearPolicy.zeros(4.5, 2), "state_dim"),
    ("LinearPolicy", lambda: LinearPolicy(np.zeros((2, 4)), [0, 0], 1.0, "tanh"), "squash"),
    ("RBFPolicy", lambda: rbf(lengthscales=[1, 1, NAN, 1]), "lengthscales"),
    ("RBFPolicy", lambda: rbf(lengthscales=[1, 1, 0, 1]), "lengthscales"),
    ("RBFPolicy", lambda: rbf(centres=np.full((3, 4), NAN)), "centres"),
    (
        "GPMeanPolicy",
        lambda: GPMeanPolicy(np.zeros((3, 4)), np.full((3, 1), NAN), np.ones(4)),
        "targets",
    ),
    (
        "GPMeanPolicy",
        lambda: GPMeanPolicy(np.zeros((3, 4)), np.zeros((3, 1)), np.ones(4), noise=-1.0),
        "noise",
    ),
    ("RBFPolicy", lambda: rbf(weights=np.full((3, 2), INF)), "weights"),
    ("RBFPolicy.random", lambda: RBFPolicy.random(M4, -1.0, 2), "spread"),
    ("LinearPolicy.params", lambda: with_params(squashed(), NAN), "params"),
    ("RBFPolicy.params", lambda: with_params(rbf(), NAN), "params"),
    (
        "GPMeanPolicy.params",
        lambda: with_params(GPMeanPolicy(np.eye(3, 4), np.zeros((3, 1)), np.ones(4)), NAN),
        "params",
    ),
    ("RBFPolicy.random", lambda: RBFPolicy.random(M4, 1.0, 2, n_basis=0), "n_basis"),
    # kernels and GPs
    ("se_ard_kernel", lambda: se_ard_kernel(I4, I4, [1, 1, 0, 1], 1.0), "lengthscales"),
    ("se_ard_kernel", lambda: se_ard_kernel(I4, I4, -np.ones(4), 1.0), "lengthscales"),
    ("se_ard_kernel", lambda: se_ard_kernel(I4, I4, np.ones(4), 0.0), "signal_var"),
    ("se_ard_kernel", lambda: se_ard_kernel(I4, I4, np.ones(4), NAN), "signal_var"),
    ("se_ard_kernel", lambda: se_ard_kernel(I4, np.eye(3), np.ones(4), 1.0), "B"),
    ("cholesky_with_jitter", lambda: cholesky_with_jitter(np.full((3, 3), NAN)), "K"),
    ("cholesky_with_jitter", lambda: cholesky_with_jitter(np.ones((2, 3))), "K"),
    ("GaussianProcess", lambda: GaussianProcess(max_iter=0), "max_iter"),
    ("GaussianProcess", lambda: GaussianProcess(n_restarts=1.5), "n_restarts"),
    ("GaussianProcess", lambda: GaussianProcess(seed=-1), "seed"),
    ("GaussianProcess", lambda: GaussianProcess(max_snr=NAN), "max_snr"),
    ("GaussianProcess.fit", lambda: GaussianProcess().fit(I4 * 1e200, I4), "X"),
    ("GaussianProcess.fit", lambda: GaussianProcess().fit(I4, I4 * NAN), "Y"),
    ("GaussianProcess.predict", lambda: gp().predict(np.zeros((2, 5))), "Xs"),
    ("moment_match", lambda: moment_match(gp(), np.zeros(6), -np.eye(6)), "S"),
    ("moment_match", lambda: moment_match(snr_1e7_gp(), [0.0], [[0.01]]), "gp"),
    ("GaussianProcess.fit", lambda: GaussianProcess().fit(np.zeros((20, 0)), I4[:1].T), "X"),
    ("GaussianProcess.fit", lambda: GaussianProcess().fit(I4 + 1j, I4), "X"),
    ("cholesky_with_jitter", lambda: cholesky_with_jitter([[2.0, 5.0], [0.0, 2.0]]), "K"),
    ("sample_outputs", lambda: sample_outputs(gp(), np.zeros(6), np.eye(6), -1), "n_samples"),
    ("SparseGP", lambda: SparseGP(n_pseudo=True), "n_pseudo"),
    ("trig_moments", lambda: trig_moments(M4, INDEFINITE, [0]), "S"),
    ("trig_moments", lambda: trig_moments(M4 + NAN, I4, [0]), "m"),
    ("trig_moments", lambda: trig_moments(np.zeros((1, 4)), I4, [0]), "m"),
    ("check_angle_dims", lambda: check_angle_dims([1.7], 4), "angle_dims"),
    ("validate_gaussian", lambda: validate_gaussian(M4, INDEFINITE, 4), "S"),
    # PILCO, before any trial
    ("PILCO", lambda: pilco(start_cov=-1e-4), "start_cov"),
    ("PILCO", lambda: pilco(start_cov=NAN), "start_cov"),
    ("PILCO", lambda: pilco(start_cov=INDEFINITE), "start_cov"),
    ("PILCO", lambda: pilco(n_random_trials=0), "n_random_trials"),
    ("PILCO", lambda: pilco(n_restarts=-1), "n_restarts"),
    ("PILCO", lambda: pilco(max_iter=0), "max_iter"),
    ("PILCO", lambda: pilco(seed=-1), "seed"),
    ("PILCO", lambda: pilco(max_data=5), "max_data"),
    ("PILCO", lambda: pilco(gp_n_restarts=0.5), "gp_n_restarts"),
    ("PILCO", lambda: pilco(gp_warm_start="yes"), "gp_warm_start"),
    ("PILCO", lambda: pilco(gp_max_lengthscale=1.0), "gp_max_lengthscale"),
    ("PILCO", lambda: pilco(gp_max_snr=NAN), "gp_max_snr"),
    ("PILCO", lambda: pilco(predict_noise=0), "predict_noise"),
    ("PILCO", lambda: pilco(optimiser="Nelder-Mead"), "optimiser"),
    ("PILCO", lambda: PILCO(PuckEnv(), squashed(), lambda x: 0.0, 10), "cost"),
    ("PILCO", lambda: PILCO(PuckEnv(), squashed(), cost(), 2.5), "horizon"),
    ("PILCO", lambda: pilco(success=3), "success"),
    ("PILCO", lambda: PILCO(PuckEnv(), "linear", cost(), 10), "policy"),
    ("PILCO", lambda: PILCO(PuckEnv(u_max=0.2), squashed(), cost(), 10), "u_max"),
    ("PILCO", lambda: pilco(save_dir=a_file()), "save_dir"),
    (
        "PILCO.load",
        lambda: PILCO.load(saved_with(PuckEnv(), squashed()), PuckEnv(u_max=0.5), progress=False),
        "env",
    ),
    ("propagate", lambda: propagate(gp(), squashed(), M2, I4), "m"),
    ("propagate", lambda: propagate(gp(), squashed(), M4 + NAN, I4), "m"),
    ("propagate", lambda: propagate(gp(), squashed(), M4, INDEFINITE), "S"),
    ("propagate", lambda: propagate(gp(), squashed(), M4, I4, np.zeros((4, 3)), None), "dm"),
    ("propagate", lambda: propagate(gp(), squashed(), M4, I4, np.zeros((4, 10)), I4), "dS"),
    (
        "propagate",
        lambda: propagate(gp(), LinearPolicy.zeros(5, 2), M4, I4, angle_dims=(7,)),
        "angle_dims",
    ),
    ("optimise_policy", lambda: optimise_policy(gp(), nan_start(), cost(), M4, I4, 5), "policy"),
    ("rollout", lambda: rollout(gp(), squashed(), cost(), M4, INDEFINITE, 5), "S0"),
    ("rollout", lambda: rollout(gp(), squashed(), cost(), M4 + NAN, I4, 5), "m0"),
    ("rollout", lambda: rollout(gp(), squashed(), cost(), M4, I4, 0), "horizon"),
    ("simulate_gp", lambda: simulate_gp(gp(), squashed(), M4, -I4, 5), "S0"),
    ("simulate_gp", lambda: simulate_gp(gp(), squashed(), M4, I4, 5, n_particles=0), "n_particles"),
    (
        "optimise_policy",
        lambda: optimise_policy(gp(), squashed(), cost(), M4, I4, 5, max_iter=0),
        "max_iter",
    ),
    # environments
    ("PuckEnv", lambda: PuckEnv(noise_std=NAN), "noise_std"),
    ("PuckEnv", lambda: PuckEnv(max_steps=2.5), "max_steps"),
    ("PuckEnv", lambda: PuckEnv(success_radius=-0.1), "success_radius"),
    ("PitEnv", lambda: PitEnv(noise_std=NAN), "noise_std"),
    ("PitEnv", lambda: PitEnv(max_steps=2.5), "max_steps"),
    ("PitEnv", lambda: PitEnv(damping=-1), "damping"),
    ("PegArmEnv", lambda: PegArmEnv(obs_noise=NAN), "obs_noise"),
    ("PegArmEnv", lambda: PegArmEnv(horizon=2.5), "horizon"),
    ("PegArmEnv", lambda: PegArmEnv(u_max=5.0), "u_max"),
    ("PegArmEnv", lambda: PegArmEnv(rest_speed=NAN), "rest_speed"),
    ("ArmSim", lambda: ArmSim(start=(NAN, 0.5)), "start"),
    ("PegArmEnv.step", lambda: stepped(PegArmEnv(), np.array([0.1 + 1j, 0.0])), "action"),
    # the benchmarks' environments and settings
    ("CartPoleSwingUpEnv", lambda: CartPoleSwingUpEnv(dt=0), "dt"),
    ("CartPoleSwingUpEnv", lambda: CartPoleSwingUpEnv(dt=-0.1), "dt"),
    ("CartPoleSwingUpEnv", lambda: CartPoleSwingUpEnv(obs_noise=NAN), "obs_noise"),
    ("CartPoleSwingUpEnv", lambda: CartPoleSwingUpEnv(max_steps=2.7), "max_steps"),
    ("CartPoleSwingUpEnv", lambda: CartPoleSwingUpEnv(max_steps=0), "max_steps"),
    ("CartPoleSwingUpEnv", lambda: CartPoleSwingUpEnv(substeps=0), "substeps"),
    ("CartPoleSwingUpEnv.step", lambda: stepped(CartPoleSwingUpEnv(), [NAN]), "action"),
    ("CartPoleSwingUpEnv.step", lambda: stepped(CartPoleSwingUpEnv(), [1.0, 2, 3]), "action"),
    ("CartPoleSwingUpEnv.step", lambda: stepped(CartPoleSwingUpEnv(), [1j]), "action"),
    ("GymPendulumSwingUp", lambda: GymPendulumSwingUp(max_steps=2.7), "max_steps"),
    ("GymPendulumSwingUp", lambda: GymPendulumSwingUp(max_steps=0), "max_steps"),
    ("GymPendulumSwingUp", lambda: GymPendulumSwingUp(repeat=True), "repeat"),
    ("GymPendulumSwingUp.step", lambda: stepped(GymPendulumSwingUp(), [NAN]), "action"),
    ("GymPendulumSwingUp.step", lambda: stepped(GymPendulumSwingUp(), [1.0, 2, 3]), "action"),
    ("pendulum_swingup", lambda: pendulum_swingup(n_trials=-3), "n_trials"),
    ("pendulum_swingup", lambda: pendulum_swingup(horizon=0), "horizon"),
    ("pendulum_swingup", lambda: pendulum_swingup(n_centres=0), "n_centres"),
    ("pendulum_swingup", lambda: pendulum_swingup(n_restarts=-1), "n_restarts"),
    ("cartpole_swingup", lambda: cartpole_swingup(n_trials=-3), "n_trials"),
    ("cartpole_swingup", lambda: cartpole_swingup(n_centres=0), "n_centres"),
    ("cartpole_swingup", lambda: cartpole_swingup(n_restarts=1.5), "n_restarts"),
    ("Benchmark.solved", lambda: pendulum_swingup().solved(no_trial()), "agent"),
    ("Benchmark.solved", lambda: cartpole_swingup().solved(no_trial()), "agent"),
    (
        "Benchmark.solved_as_published",
        lambda: cartpole_swingup().solved_as_published(no_trial()),
        "agent",
    ),
    ("ArmSim", lambda: ArmSim(dt=NAN), "dt"),
    ("random_command_excursion", lambda: random_command_excursion(steps=0), "steps"),
    ("PegGridEnv", lambda: PegGridEnv(size=NAN), "size"),
    ("PegGridEnv", lambda: PegGridEnv(size=10, max_steps=2.5), "max_steps"),
    # video
    ("read_frames", lambda: read_frames("x.mp4", max_frames=0), "max_frames"),
    ("read_frames", lambda: read_frames("x.mp4", step=1.5), "step"),
    ("write_video", lambda: write_video("/tmp/never.mp4", frames(), fps=NAN), "fps"),
    # MDPs, Q-learning, guidance, scene, data helpers
    ("FiniteMDP", lambda: FiniteMDP(P2, R2, NAN), "gamma"),
    ("FiniteMDP", lambda: FiniteMDP(P2 * NAN, R2, 0.9), "P"),
    ("value_iteration", lambda: value_iteration(FiniteMDP(P2, R2, 0.9), tol=-1), "tol"),
    ("value_iteration", lambda: value_iteration(BIG_R), "R"),
    ("value_iteration", lambda: value_iteration(FiniteMDP(P2, R2, 0.9), V0=[NAN, 0]), "V0"),
    ("policy_evaluation", lambda: policy_evaluation(BIG_R, [0, 0]), "R"),
    ("value_iteration_history", lambda: value_iteration_history(BIG_R, 3), "R"),
    ("value_iteration", lambda: value_iteration(FiniteMDP(P2, R2, 0.9), max_iter=2.5), "max_iter"),
    (
        "policy_evaluation",
        lambda: policy_evaluation(FiniteMDP(P2, R2, 0.9), [[NAN] * 2] * 2),
        "policy",
    ),
    ("q_learning", lambda: q_learning(PegGridEnv(10), 5, alpha=NAN), "alpha"),
    ("q_learning", lambda: q_learning(PegGridEnv(10), 5, epsilon=1.5), "epsilon"),
    ("q_learning", lambda: q_learning(PegGridEnv(10), 2.5), "n_episodes"),
    ("q_learning", lambda: q_learning(PegGridEnv(10), 5, seed=-1), "seed"),
    ("steps_to_return", lambda: steps_to_return([1, 2], NAN), "gamma"),
    ("Scene", lambda: Scene(width=NAN), "width"),
    ("Scene", lambda: Scene(block_size=-1), "block_size"),
    ("Camera", lambda: Camera(np.full((3, 3), NAN), (10, 10)), "H"),
    ("toy_regression", lambda: toy_regression(2.5), "n"),
    ("toy_regression", lambda: toy_regression(10, noise_std=NAN), "noise_std"),
    ("random_transitions", lambda: random_transitions(PuckEnv(), 2.5, 10), "n_episodes"),
    ("collect_transitions", lambda: collect_transitions(PegArmEnv(), n_episodes=0), "n_episodes"),
    ("run_episode", lambda: run_episode(PegArmEnv(), max_steps=2.5), "max_steps"),
    ("fill_gaps", lambda: fill_gaps(np.zeros((5, 2)), max_gap=-1), "max_gap"),
    ("smooth_track", lambda: smooth_track(np.zeros((5, 2)), sigma=NAN), "sigma"),
    ("sample_prior", lambda: sample_prior(np.zeros((3, 1)), [0.0], 1.0), "lengthscales"),
    ("sample_prior", lambda: sample_prior(np.zeros((3, 1)), [1.0], 1.0, n_samples=0), "n_samples"),
    ("collision_probability", lambda: collision_probability(default_scene(), M2, C2 * NAN), "covs"),
    (
        "collision_probability",
        lambda: collision_probability(default_scene(), M2, C2, 0),
        "n_samples",
    ),
    ("storage.write_npz", lambda: write_npz("/tmp/never.npz", a=np.array([{}], dtype=object)), "a"),
    # the report
    ("reproduce.select", lambda: select(["nosuch"]), "nosuch"),
    # shared validators
    ("validation.integer", lambda: validation.integer("n", True), "n"),
    ("validation.probability", lambda: validation.probability("p", 1.5), "p"),
]


@pytest.mark.parametrize(
    "entry, call, name", CASES, ids=[f"{e}-{n}-{i}" for i, (e, _, n) in enumerate(CASES)]
)
def test_bad_input_raises_a_value_error_naming_the_argument(entry, call, name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(ValueError) as err:
            call()
    assert re.search(rf"\b{re.escape(name)}\b", str(err.value)), (entry, str(err.value))


def test_the_suite_covers_the_public_entry_points():
    entries = {e for e, _, _ in CASES}
    print(f"{len(CASES)} bad inputs over {len(entries)} public entry points")
    assert len(entries) >= 40


# -- a video that ends before its declared frame count -------------------------------------------
def test_a_truncated_video_warns_or_raises(tmp_path):
    from pegtutor.video import TruncatedVideoWarning, iter_frames, video_info

    clip = np.zeros((52, 32, 32, 3), np.uint8)
    for i in range(52):
        clip[i, 8:16, i % 20 : i % 20 + 8] = (255, 40, 40)
    whole = write_video(tmp_path / "whole.avi", clip, fps=12)
    cut = tmp_path / "cut.avi"
    cut.write_bytes(whole.read_bytes()[: whole.stat().st_size // 2])
    assert video_info(cut)["frames"] == 52  # the container still claims 52
    with pytest.warns(TruncatedVideoWarning, match=r"delivered \d+ of the 52 frames"):
        n = len(read_frames(cut))
    assert 0 < n < 52
    with pytest.raises(ValueError, match=r"cut\.avi.*truncated"):
        read_frames(cut, strict=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert len(read_frames(whole)) == 52  # a whole file does not warn
        assert len(list(iter_frames(whole))) == 52


# -- covariances through the shared check: Hypothesis ---------------------------------------------
@st.composite
def symmetric(draw, d=4):
    vals = draw(st.lists(st.floats(-2, 2), min_size=d * d, max_size=d * d))
    A = np.array(vals).reshape(d, d)
    return (A + A.T) / 2


@settings(max_examples=60, deadline=None)
@given(symmetric())
def test_expected_cost_is_a_probability_weight_or_an_error(S):
    """Every symmetric S either is a covariance (then 0 <= E[c] <= 1) or is refused."""
    low = np.linalg.eigvalsh(S)[0]
    c = cost()
    if low < -validation.SYMMETRY_TOL * np.abs(S).max():
        with pytest.raises(ValueError, match="S must be positive semi-definite"):
            c.expected(M4, S)
        with pytest.raises(ValueError, match="positive semi-definite"):
            squashed().moments(M4, S)
    else:
        e = c.expected(M4, S).mean
        assert -1e-12 <= e <= 1 + 1e-12
        u = squashed().moments(M4, S).mean
        assert np.all(np.abs(u) <= 0.3 + 1e-12)


@settings(max_examples=40, deadline=None)
@given(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-5, 5)))
def test_integer_settings_take_only_whole_numbers(value):
    ok = isinstance(value, int) or (np.isfinite(value) and float(value).is_integer())
    ok = ok and value >= 1
    if ok:
        assert validation.integer("max_iter", value, minimum=1) == value
    else:
        with pytest.raises(ValueError, match="max_iter"):
            validation.integer("max_iter", value, minimum=1)


# -- the command line: usage errors are messages, not tracebacks ----------------------------------
def run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "pegtutor", "reproduce", *args], capture_output=True, text=True
    )


def test_reproduce_list_needs_no_out():
    done = run_cli("--list")
    assert done.returncode == 0 and "scene" in done.stdout


@pytest.mark.parametrize("make_args", ["missing-out", "file", "under-a-file", "unknown-name"])
def test_reproduce_usage_errors_are_messages(tmp_path, make_args):
    afile = tmp_path / "afile"
    afile.write_text("")
    new = tmp_path / "new"
    args = {
        "missing-out": [],
        "file": ["--out", str(afile)],
        "under-a-file": ["--out", str(afile / "sub")],
        "unknown-name": ["--out", str(new), "--only", "nosuch"],
    }[make_args]
    done = run_cli(*args)
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr and "error:" in done.stderr
    assert not new.exists()  # nothing is created before the names are checked


def test_prepare_out_names_the_path(tmp_path):
    (tmp_path / "afile").write_text("")
    with pytest.raises(ValueError, match="is a file, not a folder"):
        prepare_out(tmp_path / "afile")


# -- silent wrong answers of issue 38: refused or repaired, and said so ---------------------------
def test_moment_matching_refuses_a_negative_variance_that_monte_carlo_contradicts():
    """A hand-set signal-to-noise ratio of 1e7: the formulas' variance is hugely negative, Monte
    Carlo's is small and positive; the public entry refuses, naming the ratio."""
    g = snr_1e7_gp()
    m, S = np.zeros(1), np.array([[0.01]])
    _, y = sample_outputs(g, m, S, 20_000, seed=0)
    mc_var = y.var()
    assert 0.005 < mc_var < 0.02  # sin'(0)^2 * 0.01 plus a little curvature
    raw = moment_match_unchecked(g, g.X_, m, S, noise=True, grad=False).cov[0, 0]
    assert raw < -1.0  # what moment_match returned, silently, before issue 38
    with pytest.raises(ValueError, match=r"signal-to-noise ratio alpha / sigma = 1e\+07"):
        moment_match(g, m, S)
    # the same GP at the fit's bound of 500 agrees with Monte Carlo and says nothing
    g.noise_var = [1.0 / 500**2]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mm = moment_match(g, m, S)
    _, y = sample_outputs(g, m, S, 20_000, seed=0)
    assert mm.cov[0, 0] == pytest.approx(y.var(), rel=0.05)


def test_a_rounding_negative_variance_is_lifted_to_zero_with_a_warning(monkeypatch):
    """Within VARIANCE_TOL below zero the latent variance is rounding: lifted to zero, warned."""
    import pegtutor.moment_matching as mmod

    g = gp()
    m, S = np.zeros(6), 0.01 * np.eye(6)
    exact = moment_match(g, m, S, noise=False)
    tiny = 0.5 * mmod.VARIANCE_TOL * g.signal_var[1]
    cov = exact.cov.copy()
    cov[1, 1] = -tiny
    fake = mmod.MomentMatch(mean=exact.mean, cov=cov, cross_cov=exact.cross_cov)
    monkeypatch.setattr(mmod, "moment_match_unchecked", lambda *a, **k: fake)
    with pytest.warns(NegativeVarianceWarning, match=r"output\(s\) \[1\]"):
        lifted = moment_match(g, m, S, noise=False)
    assert lifted.cov[1, 1] == 0.0
    others = ~np.eye(4, dtype=bool) | (np.arange(4) != 1)
    np.testing.assert_array_equal(lifted.cov[others], cov[others])  # the rest untouched


def test_zero_rows_give_empty_results():
    g = gp()
    mean, var = g.predict(np.zeros((0, 6)))
    assert mean.shape == var.shape == (0, 4)
    x, y = sample_outputs(g, np.zeros(6), np.eye(6), 0, seed=0)
    assert x.shape == (0, 6) and y.shape == (0, 4)


def test_cholesky_takes_rounding_asymmetry_but_not_a_triangle():
    rng = np.random.default_rng(0)
    A = rng.standard_normal((5, 5))
    K = A @ A.T + 5 * np.eye(5)
    K_round = K + 1e-13 * np.triu(np.ones((5, 5)), 1)  # rounding-level asymmetry
    np.testing.assert_allclose(cholesky_with_jitter(K_round), np.linalg.cholesky(K), rtol=1e-10)
    with pytest.raises(ValueError, match="K must be symmetric"):
        cholesky_with_jitter(np.tril(K))


def test_value_iteration_takes_large_rewards_that_fit_in_float64():
    """Rewards of 1e306 with gamma 0.5: V* = R / (1 - gamma) = 2e306 (closed form), no overflow."""
    mdp = FiniteMDP(P2, np.full((2, 2), 1e306), 0.5)
    V, _ = value_iteration(mdp)
    np.testing.assert_allclose(V, 2e306, rtol=1e-9)
    np.testing.assert_allclose(policy_evaluation(mdp, [0, 1]), 2e306, rtol=1e-9)


def test_the_cart_pole_needs_a_reset_before_its_first_step():
    env = CartPoleSwingUpEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step([0.0])
    env.reset(seed=0)
    env.step([0.0])  # then it steps


@pytest.mark.parametrize("make", [lambda: PuckEnv(damping=0.01), lambda: PitEnv(depth=0.05)])
def test_the_pucks_observations_stay_in_their_declared_box(make):
    """Gymnasium's contract: every observation lies in ``observation_space`` (the puck has no
    walls and its velocity noise is Gaussian, so the honest box is unbounded)."""
    env = make()
    obs, _ = env.reset(seed=0)
    high = env.action_space.high
    for _ in range(200):
        assert env.observation_space.contains(obs), obs
        obs, *_ = env.step(high)
    assert np.abs(obs).max() > 10  # beyond the old box of +-10


# -- a sparse GP's file keeps its settings --------------------------------------------------------
def test_a_sparse_gp_file_keeps_the_pseudo_input_choice_and_the_gp_settings(tmp_path):
    """The pseudo-input choice and the wrapped GP's settings survive save/load: same
    predictions, same settings, and a refit of the loaded model on new data is the refit of the
    original (the settings are in effect, not just stored).  A file without them (written
    before they were saved) still loads, with the defaults."""
    rng = np.random.default_rng(3)
    X = rng.uniform(-2, 2, (40, 2))
    Y = np.column_stack([np.sin(X[:, 0]), np.cos(X[:, 1])]) + 0.05 * rng.standard_normal((40, 2))
    kw = dict(n_restarts=0, max_iter=20, max_snr=50.0, max_lengthscale=20.0)
    sgp = SparseGP(n_pseudo=12, seed=1, pseudo_inputs="evidence", pseudo_max_iter=4, **kw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sgp.fit(X, Y)
    sgp.save(tmp_path / "sgp.npz")
    again = SparseGP.load(tmp_path / "sgp.npz")
    settings = ("n_pseudo", "seed", "ridge", "pseudo_inputs", "pseudo_max_iter", "gp_kwargs")
    assert {k: getattr(again, k) for k in settings} == {k: getattr(sgp, k) for k in settings}
    assert again.gp_kwargs == kw
    Xs = rng.uniform(-2, 2, (9, 2))
    for a, b in zip(again.predict(Xs), sgp.predict(Xs), strict=True):
        np.testing.assert_array_equal(a, b)
    X2 = rng.uniform(-2, 2, (30, 2))
    Y2 = np.column_stack([np.sin(2 * X2[:, 0]), X2[:, 1]]) + 0.05 * rng.standard_normal((30, 2))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for model in (sgp, again):
            model.fit(X2, Y2, init=model)
    np.testing.assert_array_equal(again.Xu_, sgp.Xu_)
    np.testing.assert_array_equal(again.lengthscales, sgp.lengthscales)
    old = {
        k: v
        for k, v in sgp.to_arrays().items()
        if k not in ("pseudo_inputs", "pseudo_max_iter", "gp_kwargs")
    }
    write_npz(tmp_path / "old.npz", **old)
    older = SparseGP.load(tmp_path / "old.npz")
    assert (older.pseudo_inputs, older.pseudo_max_iter, older.gp_kwargs) == ("kmeans", 500, {})
    np.testing.assert_array_equal(older.predict(Xs)[0], sgp.predict(Xs)[0])


def test_propagate_checks_its_inputs_as_rollout_does():
    """propagate's own messages, not numpy's from deep inside (a 2-D mean used to fail in a
    matmul whose message happens to contain "m")."""
    with pytest.raises(ValueError, match=r"^m must have shape \(4,\)"):
        propagate(gp(), squashed(), M2, I4)
    with pytest.raises(ValueError, match=r"^m must be finite|^m .*NaN"):
        propagate(gp(), squashed(), M4 + NAN, I4)
    with pytest.raises(ValueError, match=r"^S must be positive semi-definite"):
        propagate(gp(), squashed(), M4, INDEFINITE)
    with pytest.raises(ValueError, match=r"^dm and dS must be given together"):
        propagate(gp(), squashed(), M4, I4, np.zeros((4, 10)), None)
    with pytest.raises(ValueError, match=r"^dS must have shape \(4, 4, 10\)"):
        propagate(gp(), squashed(), M4, I4, np.zeros((4, 10)), I4)


def test_a_misspelt_pilco_setting_is_refused_not_ignored():
    """``agent.maxiter = 1`` used to make a new attribute that nothing read (the search still
    ran 100 iterations); now it raises, naming the setting meant.  Real settings still set."""
    from pegtutor.benchmarks import pendulum_swingup
    from pegtutor.pilco import PILCO

    b = pendulum_swingup()
    agent = PILCO(b.make_env(0), b.make_policy(0), b.cost, b.horizon, seed=0, **b.pilco_kwargs)
    with pytest.raises(AttributeError, match="'maxiter'; did you mean 'max_iter'"):
        agent.maxiter = 1
    with pytest.raises(AttributeError, match="no attribute 'n_trials'"):
        agent.n_trials = 3
    agent.max_iter = 1
    assert agent.max_iter == 1 and not hasattr(agent, "maxiter")
