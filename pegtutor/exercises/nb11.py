"""Checkers for the exercises of ``11_swing_up.ipynb``."""

from __future__ import annotations

import numpy as np

from pegtutor.exercises import exercise
from pegtutor.exercises.guard import Refused, guarded, unwatched


@exercise(
    "11.sin-mean",
    kind="compute",
    points=1,
    hint="E[sin theta] = exp(-sigma^2 / 2) sin(mu): the spread pulls the mean towards zero.",
)
def _sin_mean(answer: object) -> tuple[bool, str]:
    value = float(answer)
    right = float(np.exp(-0.5 * 0.5**2) * np.sin(np.pi / 2))
    if abs(value - right) <= 1e-3:
        return True, f"{right:.4f}: less than sin(pi/2) = 1, because samples fall on both sides."
    if abs(value - 1.0) <= 1e-3:
        return False, "1 is sin of the mean; the mean of the sine is smaller."
    return False, f"{value} is not E[sin theta] for theta ~ N(pi/2, 0.5^2)."


@exercise(
    "11.policy-inputs",
    kind="concept",
    points=1,
    hint="the cart-pole's state (x, x_dot, theta_dot, theta) has one angle: the policy reads "
    "the other coordinates and sin, cos of the angle.",
)
def _policy_inputs(answer: object) -> tuple[bool, str]:
    n = int(answer)
    if n == 5:
        return True, "x, x_dot, theta_dot, sin theta, cos theta: D + k = 4 + 1 inputs."
    if n == 6:
        return False, "6 would keep the raw angle too; the policy reads it only through sin, cos."
    return False, f"{n} is not the number of inputs of the cart-pole's policy."


# -- assemble it: PILCO's outer loop on the pendulum ---------------------------------------------
class _Misordered(BaseException):
    """Raised by :class:`PilcoPieces` when a loop calls a piece out of order (its message says
    which); the checker turns it into the diagnosis at once, without running the rest.

    A ``BaseException``, so that a learner's ``except Exception`` cannot swallow it.
    """


class _OutOfTrials(_Misordered):
    """Raised by :class:`PilcoPieces` when a loop asks for more trials than its budget."""


class PilcoPieces:
    """The pieces of PILCO's outer loop, for the learner to assemble (exercise 11.pilco-loop).

    Wraps a :class:`pegtutor.pilco.PILCO` agent.  Each method is one piece, done by the
    package and recorded in the agent's history exactly as :meth:`PILCO.run` records it; the
    loop that calls them in the right order, and the cost function ``J`` that policy search
    minimises, are the learner's.

    - :meth:`random_trial`: one trial of random commands (the first data);
    - :meth:`fit_model`: the start distribution from the starts seen, then the GP on all
      transitions so far;
    - :meth:`improve_policy`: L-BFGS-B on the learner's ``J`` (value and gradient), from the
      policy's current parameters, as :func:`pegtutor.pilco.optimise_policy` searches;
    - :meth:`run_policy`: the model's prediction of the policy, then a real trial with it.

    ``budget`` caps the learned trials (``_OutOfTrials`` beyond it), so a loop that never
    stops ends.  :attr:`log` lists the pieces called, in order, for the checker's diagnoses.

    Taught in ``11_swing_up.ipynb``.
    """

    def __init__(self, agent, solved, budget: int):
        self.agent, self._solved, self.budget = agent, solved, int(budget)
        self.log: list[str] = []
        self.fitted_on = -1  # number of trials the current model has seen
        self.improved_since_trial = False
        self.J_checked = False  # the learner's J is compared with rollout's once
        self.own_J = False  # set by the checker: a J from pegtutor is refused
        self.refused: str | None = None  # why the learner's J was refused, if it was

    @property
    def horizon(self) -> int:
        """T, the steps of a trial and of the prediction."""
        return self.agent.horizon

    @property
    def trials(self) -> int:
        """Trials run so far (random ones included)."""
        return len(self.agent.history)

    @property
    def learned_trials(self) -> int:
        """Trials run with a learned policy so far."""
        return sum(r.kind == "policy" for r in self.agent.history)

    @unwatched  # pegtutor's own piece: it may call what the learner's loop must not
    def random_trial(self) -> np.ndarray:
        """One trial with random commands; returns its states (T + 1, D)."""
        import time

        self.log.append("random")
        if self.trials >= self.agent.n_random_trials + self.budget:
            raise _OutOfTrials
        t0 = time.perf_counter()
        states, _, infos = self.agent.run_trial(random=True)
        self.agent.record_trial("random", states, infos, None, 0, time.perf_counter() - t0)
        self.improved_since_trial = False
        return states

    @unwatched
    def fit_model(self):
        """Estimate the start distribution and fit the GP on every transition so far."""
        self.log.append("fit")
        if not self.trials:
            raise _Misordered(
                "your loop must start with the random trial: there are no data before it."
            )
        self.agent.start_distribution()
        gp = self.agent.fit_model()
        self.fitted_on = self.trials
        return gp

    @unwatched
    def improve_policy(self, J) -> float:
        """Minimise ``J(gp, policy, cost, m0, S0, T, angle_dims) -> (J, dJ/dpsi)`` over the
        policy's parameters (L-BFGS-B, at most ``agent.max_iter`` iterations); returns the J
        reached.  ``J`` is evaluated at ``policy.params``, which the search sets."""
        import warnings

        from scipy.optimize import minimize

        from pegtutor.gp import single_threaded_blas

        self.log.append("improve")
        a = self.agent
        if a.gp is None or self.fitted_on < 0:
            raise _Misordered("your loop improves the policy before any model: fit_model() first.")
        if self.fitted_on != self.trials:
            raise _Misordered(
                "your loop improved the policy on a model that had not seen the last trial: "
                "refit the model (fit_model) after every trial, before improving."
            )
        if not callable(J):
            raise TypeError("improve_policy needs your J function")
        if self.own_J and getattr(J, "__module__", "").startswith("pegtutor"):
            raise _Misordered("improve the policy with your own J, not pegtutor's.")
        args = (a.gp, a.policy, a.cost, a.m0, a.start_cov, a.horizon, a.angle_dims)
        p0 = a.policy.params.copy()
        if not self.J_checked:  # your J beside rollout's, once, at the first search start
            # the call compared is watched: it must compute J itself (watching every call of
            # the search would cost a third of its time; the search's J is the one compared)
            first = _refusing(guarded(J, J_REFUSES, J_MAY_CALL), self) if self.own_J else J
            problem = compare_J(first(*args), J_reference(*args))
            a.policy.params = p0
            if problem:
                raise _Misordered(problem)
            self.J_checked = True

        def objective(p):
            a.policy.params = p
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    value, grad = J(*args)
                value, grad = float(value), np.asarray(grad, dtype=float).reshape(p.shape)
            except (np.linalg.LinAlgError, ValueError, FloatingPointError):
                return 1e10, np.zeros_like(p)
            if not (np.isfinite(value) and np.all(np.isfinite(grad))):
                return 1e10, np.zeros_like(p)
            return value, grad

        with single_threaded_blas():
            best = objective(p0)[0]
            res = minimize(
                objective, p0, jac=True, method="L-BFGS-B", options={"maxiter": a.max_iter}
            )
        a.policy.params = res.x if res.fun < best else p0
        self.improved_since_trial = True
        return float(min(res.fun, best))

    @unwatched
    def run_policy(self) -> np.ndarray:
        """Predict the current policy's trial, then run it for real; returns its states."""
        import time

        self.log.append("run")
        if self.learned_trials >= self.budget:
            raise _OutOfTrials
        if not self.improved_since_trial:
            raise _Misordered(
                "your loop ran a policy trial without improving the policy since the last "
                "trial: fit, improve, then run."
            )
        t0 = time.perf_counter()
        pred = self.agent.predict()
        self.agent.prediction = pred
        n_data = len(self.agent.training_set()[0])
        states, _, infos = self.agent.run_trial()
        self.agent.record_trial("policy", states, infos, pred, n_data, time.perf_counter() - t0)
        self.improved_since_trial = False
        return states

    @unwatched
    def solved(self) -> bool:
        """Whether the last trial held the pendulum upright for its last second."""
        return bool(self.agent.history) and bool(self._solved(self.agent))

    @property
    def trials_left(self) -> int:
        """Learned trials the budget still allows."""
        return self.budget - self.learned_trials


def _refusing(J, pieces: PilcoPieces):
    """``J`` that also notes a refusal on ``pieces`` (a loop that catches it still scores 0)."""

    def noted(*args):
        try:
            return J(*args)
        except Refused as err:
            pieces.refused = pieces.refused or str(err)
            raise

    return noted


#: What the learner's J of exercise 11.pilco-loop must not call: J is theirs, from propagate
#: and the cost's expectation.
J_REFUSES = (
    "pegtutor.exercises.nb11.J_reference",
    "pegtutor.pilco.rollout",
    "pegtutor.pilco.optimise_policy",
    "pegtutor.pilco.PILCO.predict",
    "pegtutor.pilco.PILCO.improve_policy",
)
J_MAY_CALL = ("pegtutor.pilco.propagate", "cost.expected")


def J_reference(gp, policy, cost, m0, S0, T, angle_dims) -> tuple[float, np.ndarray]:
    """``(J, dJ/dpsi)`` of the policy's current parameters by :func:`pegtutor.pilco.rollout`.

    The stand-in for the learner's J in ``11_swing_up.ipynb`` (Eq 3-7, 3-19).
    """
    from pegtutor.pilco import rollout

    pred = rollout(gp, policy, cost, m0, S0, T, grad=True, angle_dims=angle_dims)
    return pred.J, pred.dJ


def pilco_loop_reference(pieces: PilcoPieces, J=None) -> list:
    """PILCO's outer loop from its pieces (exercise 11.pilco-loop answered by pegtutor):
    the random trial, then fit, improve (with ``J``, default :func:`J_reference`), run until
    solved or out of budget; returns the history."""
    J = J_reference if J is None else J
    pieces.random_trial()
    while pieces.trials_left > 0:
        pieces.fit_model()
        pieces.improve_policy(J)
        pieces.run_policy()
        if pieces.solved():
            break
    return pieces.agent.history


#: Seeds of the graded swing-up: the package's loop holds the pendulum after one learned trial
#: on each (tests/test_exercises_nb11.py runs them); the grade allows two.
LOOP_SEEDS = (3,)
LOOP_BUDGET = 2
#: The graded swing-up plans and runs over 5 s (50 steps), not the benchmark's 6 s, so that
#: the check fits in the notebook's time: on seed 3 the package's loop then holds the pendulum
#: after one learned trial in about 20 s instead of 28 s (24 December 2026; also after one on
#: seed 5, after two on seed 6; over 4 s seed 3 is not held within two).
LOOP_HORIZON = 50


#: Extra starts of each policy search in notebook 11's runs and exercises: none, so that one
#: learned trial costs one search and the notebook keeps within its time budget (the
#: benchmark's own setting, ``pegtutor.benchmarks.PENDULUM_SEARCH_RESTARTS``, may search more).
NOTEBOOK_RESTARTS = 0


def pendulum_pieces(
    seed: int, budget: int = LOOP_BUDGET, horizon: int = LOOP_HORIZON
) -> PilcoPieces:
    """The pieces of exercise 11.pilco-loop on ``pendulum_swingup()``'s settings but its
    horizon (:data:`LOOP_HORIZON`) and with one search start (:data:`NOTEBOOK_RESTARTS`),
    seeded."""
    from pegtutor.benchmarks import pendulum_swingup
    from pegtutor.pilco import PILCO

    b = pendulum_swingup(horizon=horizon, n_restarts=NOTEBOOK_RESTARTS)
    agent = PILCO(
        b.make_env(seed),
        b.make_policy(seed),
        b.cost,
        b.horizon,
        seed=seed,
        progress=False,
        **b.pilco_kwargs,
    )
    return PilcoPieces(agent, b.solved, budget)


def _diagnose_log(log: list[str]) -> str | None:
    """What is wrong with the order of the pieces, from the log (None if nothing)."""
    if not log or log[0] != "random":
        return "your loop must start with the random trial: there are no data before it."
    for i, piece in enumerate(log):
        if piece == "run":
            before = log[:i]
            last_run = max([k for k, p in enumerate(before) if p in ("run", "random")], default=-1)
            since = before[last_run + 1 :]
            if "improve" not in since:
                return (
                    "your loop ran a policy trial without improving the policy since the last "
                    "trial: fit, improve, then run."
                )
            if "fit" not in since:
                return (
                    "your loop improved the policy on a model that had not seen the last trial: "
                    "refit the model (fit_model) after every trial, before improving."
                )
    if "run" not in log:
        return "your loop never runs the improved policy (run_policy): no trial, no outcome."
    return None


@exercise(
    "11.pilco-loop",
    kind="assemble",
    points=5,
    hint="pieces.random_trial(); then while pieces.trials_left > 0: pieces.fit_model(); "
    "pieces.improve_policy(my_J); pieces.run_policy(); stop if pieces.solved(). my_J chains "
    "propagate(gp, policy, m, S, dm, dS, angle_dims) and cost.expected(m, S, grad=True).",
    may_call=("the pieces you are given", "pegtutor.pilco.propagate", "cost.expected"),
    refuses=(
        "pegtutor.exercises.nb11.pilco_loop_reference",
        "pegtutor.pilco.PILCO.run",
        "pegtutor.pilco.PILCO.fit_model: use the pieces you are given (pieces.fit_model)",
        "pegtutor.pilco.PILCO.improve_policy: use pieces.improve_policy with your own J",
        "pegtutor.pilco.PILCO.run_trial: use the pieces you are given (pieces.run_policy)",
        "pegtutor.pilco.PILCO.record_trial: use the pieces you are given",
        "pegtutor.pilco.optimise_policy: use pieces.improve_policy with your own J",
        "pegtutor.exercises.nb11.J_reference",
        "pegtutor.pilco.rollout",
        "pegtutor.pilco.PILCO.predict",
    ),
)
def _pilco_loop(loop: object, rng: np.random.Generator) -> tuple[bool, str]:
    if not callable(loop):
        raise TypeError("give your function my_pilco itself (no brackets)")
    seed = int(rng.choice(LOOP_SEEDS))
    pieces = pendulum_pieces(seed)
    pieces.own_J = True
    try:
        loop(pieces)
    except _OutOfTrials:
        return False, (
            f"your loop asked for more than the {pieces.budget} learned trials of the budget: "
            "stop when pieces.trials_left reaches 0 (or when pieces.solved())."
        )
    except _Misordered as err:
        return False, str(err)
    if pieces.refused:
        raise Refused(pieces.refused)
    problem = _diagnose_log(pieces.log)
    if problem:
        return False, problem
    history = pieces.agent.history
    learned = [r for r in history if r.kind == "policy"]
    solved_at = next((k for k, r in enumerate(learned, 1) if _held(pieces, r)), None)
    if solved_at is None:
        return False, (
            f"on seed {seed}, {len(learned)} learned trial(s) did not hold the pendulum upright "
            f"for the last second (pegtutor's loop holds it after 1 on this seed); real costs "
            f"{', '.join(f'{r.real_cost:.1f}' for r in history)}."
        )
    return True, (
        f"On seed {seed} your loop, with your J (equal to rollout's), held the pendulum upright "
        f"after {solved_at} learned trial(s) of the budget of {pieces.budget} (pegtutor's loop: after 1); real "
        f"costs {', '.join(f'{r.real_cost:.1f}' for r in history)}."
    )


def compare_J(mine, ref) -> str | None:
    """What is wrong with the learner's ``(J, dJ)`` against rollout's ``ref`` (None if right)."""
    if not (isinstance(mine, (tuple, list)) and len(mine) == 2):
        return "your J must return the pair (J, dJ/dpsi)."
    value, grad = float(mine[0]), np.asarray(mine[1], dtype=float)
    if not np.isclose(value, ref[0], rtol=1e-6, atol=1e-9):
        return (
            f"your J gives {value:.6g} where rollout predicts {ref[0]:.6g} for the same policy: "
            "sum E[c(x_t)] over t = 0..T, each x_t from the last by propagate."
        )
    if grad.shape != ref[1].shape or not np.allclose(grad, ref[1], rtol=1e-5, atol=1e-8):
        return (
            "your J is right but its gradient is not: dJ/dpsi sums, at every t, "
            "dE/dm dm/dpsi + sum_ij dE/dS_ij dS_ij/dpsi (Eq 3-19), with dm, dS carried "
            "through propagate from zeros at t = 0."
        )
    return None


def _J_args(pieces: PilcoPieces) -> tuple:
    a = pieces.agent
    return (a.gp, a.policy, a.cost, a.m0, a.start_cov, a.horizon, a.angle_dims)


def _held(pieces: PilcoPieces, record) -> bool:
    """Whether a trial's record held the pendulum within 0.25 rad of upright for its last second."""
    from pegtutor.benchmarks import upright_error

    states = np.asarray(record.states, dtype=float)[-11:]
    return bool(np.all(upright_error(states[:, 0], 0.0) <= 0.25))


# -- the challenge: choose the settings that hold Pendulum-v1 upright ----------------------------
#: pegtutor's settings for the pendulum (those of :func:`pegtutor.benchmarks.pendulum_swingup`):
#: a 6 s horizon, the tip cost's width 0.5 sqrt(2) (Deisenroth's 0.5 in exp(-d^2 / 0.5)), 20 RBF
#: centres and at most 100 L-BFGS-B iterations per search.
CHALLENGE_REFERENCE = {"horizon": 60, "width": 0.5 * np.sqrt(2), "n_centres": 20, "max_iter": 100}
#: What the learner may choose: (lowest, highest) of each setting.  The upper ends are the
#: reference's size (or a little above it for the centres), so no answer makes the check cost
#: much more than three learned trials of the benchmark; the lower ends still leave a trial
#: of one second, one centre, one iteration.
CHALLENGE_RANGES = {
    "horizon": (10, 60),
    "width": (0.05, 5.0),
    "n_centres": (1, 30),
    "max_iter": (1, 100),
}
#: Learned trials the challenge allows, after the one random trial.
CHALLENGE_BUDGET = 3
#: The hidden seeds of the challenge: those of 0-9 on which the reference settings hold the
#: pendulum after one learned trial (tests/test_exercises_nb11.py runs them; docs/teaching.md
#: gives all ten), so the reference answer passes with two trials to spare and the notebook's
#: own run of it costs one random and one learned trial, as the section on Pendulum-v1 does.
CHALLENGE_SEEDS = (3, 5, 6)


def challenge_settings(settings: object) -> tuple[dict | None, str]:
    """The learner's challenge settings checked against :data:`CHALLENGE_RANGES`.

    Returns ``(settings, "")`` with the integers as ``int`` and the width as ``float``, or
    ``(None, message)`` saying what is wrong (never raises): a dict with exactly the keys
    ``horizon`` (steps of 0.1 s), ``width`` (the tip cost's width, the sigma_c of
    c = 1 - exp(-d^2 / sigma_c^2)), ``n_centres`` (the RBF policy's centres) and ``max_iter``
    (L-BFGS-B iterations per policy search), each within its range.
    """
    keys = tuple(CHALLENGE_RANGES)
    if not isinstance(settings, dict):
        return None, (
            f"give a dict of your settings with the keys {', '.join(keys)}, "
            f"e.g. {_describe_settings(CHALLENGE_REFERENCE)}; got {type(settings).__name__}."
        )
    missing = [k for k in keys if k not in settings]
    unknown = [repr(k) for k in settings if k not in CHALLENGE_RANGES]
    if missing or unknown:
        parts = [f"missing {', '.join(missing)}"] if missing else []
        parts += [f"unknown {', '.join(unknown)}"] if unknown else []
        return None, f"your settings need exactly the keys {', '.join(keys)} ({'; '.join(parts)})."
    out: dict = {}
    for key, (low, high) in CHALLENGE_RANGES.items():
        value = settings[key]
        integer = key != "width"
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            return None, f"{key} must be a number, got {value!r}."
        value = float(value)
        if not np.isfinite(value):
            return None, f"{key} must be a finite number, got {value}."
        if integer and value != round(value):
            return None, f"{key} must be a whole number, got {value}."
        if not low <= value <= high:
            return (
                None,
                f"{key} must lie in [{low}, {high}] (the challenge's range), got {value:g}.",
            )
        out[key] = round(value) if integer else value
    return out, ""


def _describe_settings(s: dict) -> str:
    return (
        f"{{'horizon': {s['horizon']}, 'width': {s['width']:.3g}, "
        f"'n_centres': {s['n_centres']}, 'max_iter': {s['max_iter']}}}"
    )


def challenge_agent(settings: dict, seed: int):
    """A :class:`pegtutor.pilco.PILCO` agent on ``pendulum_swingup()`` with the challenge's
    ``settings`` (checked by :func:`challenge_settings`; ``ValueError`` if they are wrong), seeded.

    Only the four settings differ from the benchmark: the horizon (the trial's and the
    prediction's), the tip cost's width, the policy's number of RBF centres and the search's
    iteration budget; the random trial, the start distribution and the GP are the benchmark's.
    """
    from pegtutor.angles import TipCost
    from pegtutor.benchmarks import pendulum_swingup
    from pegtutor.pilco import PILCO

    s, problem = challenge_settings(settings)
    if s is None:
        raise ValueError(f"settings: {problem}")
    b = pendulum_swingup(
        horizon=s["horizon"], n_centres=s["n_centres"], n_restarts=NOTEBOOK_RESTARTS
    )
    cost = TipCost(b.cost.G, b.cost.target, width=s["width"], angle_dims=b.cost.angle_dims)
    kwargs = {**b.pilco_kwargs, "max_iter": s["max_iter"]}
    return PILCO(
        b.make_env(seed), b.make_policy(seed), cost, b.horizon, seed=seed, progress=False, **kwargs
    )


def challenge_run(settings: dict, seed: int, budget: int = CHALLENGE_BUDGET) -> dict:
    """Run the challenge: one random trial, then up to ``budget`` learned trials, stopping at
    the first that holds the pendulum within 0.25 rad of upright for its last second.

    Returns a dict: ``seed``, ``held_after`` (learned trials used, ``None`` if not within
    ``budget``), ``real_costs`` (of every trial, random one first, under the settings' cost),
    ``final_error`` (rad from upright at the last trial's end) and ``seconds`` (wall time).
    Used by the checker of exercise 11.challenge and by ``tools/challenge_spread.py`` (the
    teacher's guide's table).  ``ValueError`` if ``settings`` are wrong.
    """
    import time

    from pegtutor.benchmarks import upright_error

    t0 = time.perf_counter()
    agent = challenge_agent(settings, seed)
    pieces = PilcoPieces(agent, None, budget)  # for _held's signature only
    agent.run(0)  # the random trial
    held_after = None
    for k in range(1, int(budget) + 1):
        agent.run(1)
        if _held(pieces, agent.history[-1]):
            held_after = k
            break
    last = np.asarray(agent.history[-1].states, dtype=float)
    return {
        "seed": int(seed),
        "held_after": held_after,
        "real_costs": [float(r.real_cost) for r in agent.history],
        "final_error": float(upright_error(last[-1, 0], 0.0)),
        "seconds": time.perf_counter() - t0,
    }


@exercise(
    "11.challenge",
    kind="assemble",
    points=5,
    time_limit=600.0,
    hint="the pendulum needs 2-3 s to pump energy and must then be held: a horizon that leaves "
    "time for the hold, a cost wide enough that a trial far from upright still feels its slope, "
    "enough centres to shape a swing and a search long enough to use them.",
)
def _challenge(answer: object, rng: np.random.Generator) -> tuple[bool, str]:
    """Exercise 11.challenge: the learner's settings hold Pendulum-v1 upright in three trials.

    Why it is built this way:

    - **The answer is four numbers, not code.**  What is open in PILCO once the loop is
      written (11.pilco-loop) is the set-up: how long to plan (the horizon), how far the cost
      can see (its width), how rich a policy (the RBF centres) and how hard to search (the
      iterations).  A dict of them is what a learner tunes in the notebook, and what the
      checker can validate completely before it spends a second of computing.
    - **Graded on the outcome only**, the way the benchmark judges a run
      (:func:`challenge_run`: held within 0.25 rad of upright for the last second), on a
      hidden seed from ``rng``, so a learner cannot tune to the seed they were shown.  The
      budget, three learned trials after one random one, is the issue's; pegtutor's settings
      hold 7 of 10 seeds within it (docs/teaching.md gives the table), so it is a challenge,
      not a formality.
    - **The hidden seeds** are those where the reference holds after one learned trial
      (:data:`CHALLENGE_SEEDS`): the reference answer passes with two trials to spare, and the
      notebook's own run of it costs what the section on Pendulum-v1 costs, which keeps
      notebook 11 inside its time budget.
    - **Bounded ranges** (:data:`CHALLENGE_RANGES`) cap the work at about the benchmark's
      size, so no answer can make the check run for long (three learned trials of the
      reference, ~1 minute each on a loaded machine; ``time_limit`` 600 s leaves room for a
      slow one), and a trial always has a last second to judge.  Anything else (not a dict,
      missing or unknown keys, NaN, a string, a bool, a fraction of a centre) is refused with
      a message, never raised.
    - **Kind ``assemble``**: it is graded, like the other assemble-it exercises, by running
      an algorithm on hidden seeds and judging what it achieves; a new kind would change
      nothing the classroom tools do.  Five points, as the other assemble-it exercises.

    The message gives the trials used and the real costs (under the learner's width), beside
    what pegtutor's settings do on the graded seeds; the spread over ten seeds is in the
    teacher's guide, not recomputed here (it would double the check's time).
    """
    settings, problem = challenge_settings(answer)
    if settings is None:
        return False, problem
    seed = int(rng.choice(CHALLENGE_SEEDS))
    result = challenge_run(settings, seed)
    costs = ", ".join(f"{c:.1f}" for c in result["real_costs"])
    reference = (
        f"pegtutor's settings {_describe_settings(CHALLENGE_REFERENCE)} hold every graded seed "
        "after one learned trial (the teacher's guide gives them over ten seeds)"
    )
    if result["held_after"] is None:
        return False, (
            f"on seed {seed}, {_describe_settings(settings)} did not hold the pendulum upright "
            f"for the last second within {CHALLENGE_BUDGET} learned trials (it ended "
            f"{result['final_error']:.2f} rad from upright); real costs {costs}. For comparison, "
            f"{reference}."
        )
    return True, (
        f"On seed {seed}, {_describe_settings(settings)} held the pendulum upright after "
        f"{result['held_after']} learned trial(s) of {CHALLENGE_BUDGET}; real costs {costs} "
        f"(under your width). For comparison, {reference}."
    )
