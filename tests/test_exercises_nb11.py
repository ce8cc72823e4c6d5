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
    pieces.agent.maxiter = 1  # the order tests below need a search, not a good one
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


def test_pilco_loop_refuses_answers_of_the_wrong_form_quickly():
    ok, message = _verdict("11.pilco-loop", (_loop(), _J()), np.random.default_rng(0))
    assert ok is False and "give your function my_pilco" in message


@pytest.mark.slow
def test_pilco_loop_accepts_an_independent_loop_and_J_and_the_seeds_hold():
    # the graded seeds: pegtutor's own loop holds the pendulum after one learned trial ...
    from pegtutor.benchmarks import pendulum_swingup
    from pegtutor.pilco import PILCO

    b = pendulum_swingup()
    for seed in nb11.LOOP_SEEDS:
        agent = PILCO(
            b.make_env(seed),
            b.make_policy(seed),
            b.cost,
            b.horizon,
            seed=seed,
            progress=False,
            **b.pilco_kwargs,
        )
        agent.run(1)
        assert b.solved(agent)
    # ... and so does a loop with a J written from the docstrings, graded on the outcome
    ok, message = _verdict("11.pilco-loop", _loop(J=_J()), np.random.default_rng(0))
    assert ok is True and "held the pendulum upright" in message, message
