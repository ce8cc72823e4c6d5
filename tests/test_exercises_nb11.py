"""The checkers of notebook 11 accept the right answers and reject wrong ones."""

import numpy as np
import pytest

from pegtutor.angles import trig_moments
from pegtutor.benchmarks import cartpole_swingup
from pegtutor.exercises import _verdict, is_correct, nb11
from pegtutor.pilco import propagate


def test_sin_mean():
    right = trig_moments(np.array([np.pi / 2]), np.array([[0.25]]), (0,)).mean[1]
    assert is_correct("11.sin-mean", right)
    assert not is_correct("11.sin-mean", 1.0)
    assert not is_correct("11.sin-mean", "one")


def test_policy_inputs():
    assert is_correct("11.policy-inputs", cartpole_swingup().make_policy(0).state_dim)
    assert not is_correct("11.policy-inputs", 6)
    assert not is_correct("11.policy-inputs", 4)


# ---- 11.pilco-loop (assemble it): PILCO's outer loop and the learner's J ----


def _J(kind="right"):
    """J and dJ/dpsi written from the exercise's docstring, or with a learner's slip."""

    def my_J(gp, policy, cost, m0, S0, T, angle_dims):
        D, P = len(m0), policy.n_params
        m, S, dm, dS = m0, S0, np.zeros((D, P)), np.zeros((D, D, P))
        J = 0.0 if kind == "no-start" else cost.expected(m, S).mean
        dJ = np.zeros(P)
        for _ in range(T):
            if kind == "no-carry":  # derivatives restarted from zero at every step
                dm, dS = np.zeros((D, P)), np.zeros((D, D, P))
            m, S, dm, dS, _ = propagate(gp, policy, m, S, dm, dS, angle_dims)
            e = cost.expected(m, S, grad=True)
            J += e.mean
            dJ += e.dm @ dm
            if kind != "no-dS":
                dJ += np.einsum("ij,ijp->p", e.dS, dS)
        return J, dJ

    return my_J


def _loop(kind="right", J=nb11.J_reference):
    """PILCO's outer loop from its pieces, as the docstring says, or out of order."""

    def my_pilco(pieces):
        if kind != "no-random":
            pieces.random_trial()
        while pieces.trials_left > 0:
            if kind != "no-fit":
                pieces.fit_model()
            if kind != "no-improve":
                pieces.improve_policy(J)
            pieces.run_policy()
            if pieces.solved():
                break
        return pieces.agent.history

    return my_pilco


@pytest.fixture(scope="module")
def fitted_pieces():
    """Seed 3's pieces after the random trial and a model fit, with a one-iteration search."""
    pieces = nb11.pendulum_pieces(3, budget=1)
    pieces.agent.max_iter = 1  # the order tests below need a search, not a good one
    pieces.random_trial()
    pieces.fit_model()
    return pieces


def test_J_written_from_the_docstring_matches_rollout_and_finite_differences(fitted_pieces):
    args = nb11._J_args(fitted_pieces)
    ref = nb11.J_reference(*args)
    assert nb11.compare_J(_J()(*args), ref) is None
    # the reference gradient against central differences in a few directions
    policy = fitted_pieces.agent.policy
    p0 = policy.params.copy()
    rng = np.random.default_rng(0)
    for _ in range(2):
        v = rng.normal(size=p0.size)
        h = 1e-5
        policy.params = p0 + h * v
        up = nb11.J_reference(*args)[0]
        policy.params = p0 - h * v
        down = nb11.J_reference(*args)[0]
        policy.params = p0
        assert abs((up - down) / (2 * h) - ref[1] @ v) < 1e-4 * (1 + abs(ref[1] @ v))


@pytest.mark.parametrize(
    ("kind", "diagnosis"),
    [
        ("no-start", "where rollout predicts"),
        ("no-dS", "its gradient is not"),
        ("no-carry", "its gradient is not"),
    ],
)
def test_wrong_Js_are_named(fitted_pieces, kind, diagnosis):
    args = nb11._J_args(fitted_pieces)
    problem = nb11.compare_J(_J(kind)(*args), nb11.J_reference(*args))
    assert problem is not None and diagnosis in problem


@pytest.mark.parametrize(
    ("kind", "diagnosis"),
    [
        ("no-random", "start with the random trial"),
        ("no-fit", "before any model"),
        ("no-improve", "without improving"),
    ],
)
def test_loops_out_of_order_are_stopped_at_once(kind, diagnosis):
    pieces = nb11.pendulum_pieces(3, budget=1)
    with pytest.raises(nb11._Misordered, match=diagnosis):
        _loop(kind)(pieces)
    assert pieces.learned_trials == 0  # stopped before any learned trial ran


def test_stale_model_and_budget_are_refused(fitted_pieces):
    pieces = fitted_pieces
    pieces.improve_policy(nb11.J_reference)
    pieces.run_policy()  # the one learned trial of the budget
    assert pieces.learned_trials == 1 and pieces.trials_left == 0
    with pytest.raises(nb11._Misordered, match="had not seen the last trial"):
        pieces.improve_policy(nb11.J_reference)  # the model has not seen the trial just run
    pieces.fit_model()
    pieces.improve_policy(nb11.J_reference)
    with pytest.raises(nb11._OutOfTrials):
        pieces.run_policy()  # a second learned trial is beyond the budget


def test_pieces_refuse_a_wrong_J_at_the_first_search_and_pegtutors_own(fitted_pieces):
    pieces = fitted_pieces
    pieces.J_checked = False  # as on a fresh agent's first search
    with pytest.raises(nb11._Misordered, match="its gradient is not"):
        pieces.improve_policy(_J("no-dS"))
    pieces.own_J = True  # as the checker sets it
    with pytest.raises(nb11._Misordered, match="your own J"):
        pieces.improve_policy(nb11.J_reference)
    pieces.own_J = False


def _rollout_J(gp, policy, cost, m0, S0, T, angle_dims):
    """A J that hands the work to pegtutor's rollout (not refused by its module's name)."""
    from pegtutor.pilco import rollout

    pred = rollout(gp, policy, cost, m0, S0, T, grad=True, angle_dims=angle_dims)
    return pred.J, pred.dJ


@pytest.mark.parametrize(
    ("J", "named"),
    [
        (lambda *args: nb11.J_reference(*args), "pegtutor.exercises.nb11.J_reference"),
        (_rollout_J, "pegtutor.pilco.rollout"),
    ],
    ids=["wrapped-reference", "rollout"],
)
def test_a_J_that_hands_the_work_back_scores_zero_even_if_the_loop_swallows_it(J, named):
    def swallowing(pieces):  # a correct loop, except that it hides every error
        pieces.random_trial()
        while pieces.trials_left > 0:
            pieces.fit_model()
            try:
                pieces.improve_policy(J)
            except Exception:
                return pieces.agent.history
            pieces.run_policy()

    for loop in (_loop(J=J), swallowing):
        ok, message = _verdict("11.pilco-loop", loop, np.random.default_rng(0))
        assert ok is False and f"your function calls {named}" in message, message


def test_a_loop_that_reaches_past_the_pieces_is_refused():
    def past_the_pieces(pieces):
        pieces.random_trial()
        pieces.agent.fit_model()  # PILCO's own step, not the piece's
        pieces.improve_policy(_J())  # misordered: the pieces saw no fit

    ok, message = _verdict("11.pilco-loop", past_the_pieces, np.random.default_rng(0))
    assert ok is False and "your function calls pegtutor.pilco.PILCO.fit_model" in message


def test_pilco_loop_refuses_answers_of_the_wrong_form_quickly():
    ok, message = _verdict("11.pilco-loop", (_loop(), _J()), np.random.default_rng(0))
    assert ok is False and "give your function my_pilco" in message


@pytest.mark.slow
def test_pilco_loop_accepts_an_independent_loop_and_J():
    # the graded seed 3: pegtutor's own loop holds the pendulum after one learned trial there,
    # over the check's 5 s horizon (notebook 11's own run, over 6 s, holds it after one too);
    # a loop and a J written from the docstrings, graded on the outcome, hold it too
    assert nb11.LOOP_SEEDS == (3,) and nb11.LOOP_HORIZON == 50
    pieces = nb11.pendulum_pieces(3)
    nb11.pilco_loop_reference(pieces)
    assert [r.kind for r in pieces.agent.history] == ["random", "policy"]
    assert nb11._held(pieces, pieces.agent.history[-1])
    ok, message = _verdict("11.pilco-loop", _loop(J=_J()), np.random.default_rng(0))
    assert ok is True and "held the pendulum upright" in message, message


# ---- 11.challenge: choose the settings that hold the pendulum within three learned trials ----


def _settings(**change):
    return {**nb11.CHALLENGE_REFERENCE, **change}


@pytest.mark.parametrize(
    "answer, says",
    [
        (None, "give a dict of your settings"),
        ("horizon=60", "give a dict of your settings"),
        ([60, 0.7, 20, 100], "give a dict of your settings"),
        ({"horizon": 60}, "missing width, n_centres, max_iter"),
        (_settings(speed=3), "unknown 'speed'"),
        (_settings(width=float("nan")), "width must be a finite number"),
        (_settings(horizon=float("inf")), "horizon must be a finite number"),
        (_settings(horizon="60"), "horizon must be a number"),
        (_settings(n_centres=True), "n_centres must be a number"),
        (_settings(n_centres=20.5), "n_centres must be a whole number"),
        (_settings(horizon=120), "horizon must lie in [10, 60]"),
        (_settings(horizon=5), "horizon must lie in [10, 60]"),
        (_settings(width=0.0), "width must lie in [0.05, 5.0]"),
        (_settings(width=-1.0), "width must lie in [0.05, 5.0]"),
        (_settings(n_centres=0), "n_centres must lie in [1, 30]"),
        (_settings(max_iter=1000), "max_iter must lie in [1, 100]"),
    ],
)
def test_challenge_refuses_junk_and_out_of_range_settings_with_a_message(answer, says):
    # refused before any trial is run: the checker itself returns the message, never raises
    ok, message = nb11._challenge(answer, np.random.default_rng(0))
    assert ok is False and says in message, message
    ok, message = _verdict("11.challenge", answer, np.random.default_rng(0))
    if answer is None:  # check() says it is not answered yet
        assert ok is None and "Not answered yet" in message, message
    else:
        assert ok is False and says in message, message


def test_challenge_settings_accept_whole_floats_and_numpy_numbers():
    s, problem = nb11.challenge_settings(
        _settings(horizon=60.0, n_centres=np.int64(20), width=np.float32(0.7))
    )
    assert problem == "" and s["horizon"] == 60 and isinstance(s["horizon"], int)
    assert isinstance(s["n_centres"], int) and abs(s["width"] - 0.7) < 1e-6


def test_challenge_agent_has_the_settings_and_the_reference_is_the_benchmark():
    from pegtutor.benchmarks import pendulum_swingup

    agent = nb11.challenge_agent(_settings(horizon=30, width=1.5, n_centres=7, max_iter=9), 0)
    assert agent.horizon == 30 and agent.max_iter == 9
    assert (
        agent.cost.width == 1.5
        and agent.policy.n_params == pendulum_swingup(n_centres=7).make_policy(0).n_params
    )
    # the reference settings are the benchmark's own: the same cost at any state
    b, ref = pendulum_swingup(n_restarts=0), nb11.challenge_agent(_settings(), 0)
    x = np.random.default_rng(1).normal(size=(50, 2)) * [3.0, 4.0]
    assert np.allclose(ref.cost(x), b.cost(x)) and ref.horizon == b.horizon
    assert ref.max_iter == b.pilco_kwargs["max_iter"]
    assert ref.n_restarts == nb11.pendulum_pieces(0).agent.n_restarts == nb11.NOTEBOOK_RESTARTS
    with pytest.raises(ValueError, match="settings"):
        nb11.challenge_agent({"horizon": 60}, 0)


def test_challenge_fails_a_horizon_too_short_to_swing_up():
    # 1 s from hanging: the torque (at most 2 N m against gravity's 5) needs 2-3 s of pumping
    # to bring the pendulum up, so no policy can hold it; three small learned trials
    answer = _settings(horizon=10, n_centres=5, max_iter=10)
    ok, message = _verdict("11.challenge", answer, np.random.default_rng(0))
    assert ok is False, message
    assert "did not hold the pendulum upright" in message and "within 3 learned trials" in message
    assert "real costs" in message and "pegtutor's settings" in message
    assert len(message.split("real costs ")[1].split(". For")[0].split(", ")) == 1 + 3


@pytest.mark.parametrize(
    ("change", "why"),
    [
        # one iteration a search: the policy barely leaves its random start
        ({"max_iter": 1}, "a search too short"),
        # sigma_c = 0.05: the cost is flat (1) everywhere but within a few cm of upright, so a
        # trial that hangs feels no slope towards the goal
        ({"width": 0.05, "max_iter": 5, "n_centres": 5}, "a cost far too narrow"),
    ],
    ids=["one-iteration", "narrow-cost"],
)
def test_challenge_fails_settings_that_cannot_learn_in_three_trials(change, why):
    ok, message = _verdict("11.challenge", _settings(**change), np.random.default_rng(0))
    assert ok is False, (why, message)
    assert "did not hold the pendulum upright" in message, (why, message)


@pytest.mark.slow
@pytest.mark.parametrize("seed", nb11.CHALLENGE_SEEDS)
def test_challenge_accepts_the_reference_settings_after_one_learned_trial(seed, monkeypatch):
    # the graded seeds are those where the benchmark's own settings hold after one learned
    # trial (on seed 3 the benchmark's own PILCO.run(1) holds it: see the 11.pilco-loop test)
    monkeypatch.setattr(nb11, "CHALLENGE_SEEDS", (seed,))
    ok, message = _verdict("11.challenge", _settings(), np.random.default_rng(0))
    assert ok is True, message
    assert f"On seed {seed}," in message
    assert "held the pendulum upright after 1 learned trial(s) of 3" in message
    assert len(message.split("real costs ")[1].split(" (under")[0].split(", ")) == 2
