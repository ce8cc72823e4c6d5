"""Why a PILCO run did not succeed: its last learned trial, read against what the model saw,
what the model predicted and what the real system did.

:func:`diagnose` takes a :attr:`pegtutor.pilco.PILCO.history`, a task's distance to its goal
(``goal_error``, at most 1 at the goal) and the number of final states that must all be at the
goal (``hold_steps``), and names one cause, the first row of this table that applies to the
last learned trial (its states ``x_0 .. x_T``, the predicted means ``m_0 .. m_T`` of the
policy that ran, on the model it was learned on):

=================================  ==========================================================
cause                              the row applies when
=================================  ==========================================================
``"solved"``                       the last ``hold_steps`` real states are all at the goal
``"model has not seen the goal"``  no state of any earlier trial (the data the model was
                                   fitted on) came within the goal: ``closest_seen > 1`` (or
                                   no trial came before it)
``"policy search stuck"``          the predicted means never reach the goal: the search found
                                   no policy the model believes gets there (a local optimum)
``"horizon too short"``            the predicted means reach the goal only after step
                                   ``T + 1 - hold_steps``, too late for the hold to fit in
                                   the trial: even a perfect model would fail this plan
``"model wrong"``                  the plan reaches the goal in time, the real states never
                                   reach it: the model is wrong where the plan goes
``"late hold"``                    the real states reach the goal but do not stay there to the
                                   end (they arrive later than planned, or fall off)
=================================  ==========================================================

The rows follow the order in which PILCO's loop depends on its parts: the data (has the model
seen the goal?), the search on the model (does the plan get there? in time?), the model
against the real system (does the real trial get there? and stay?).  The first part that fails
is the one to fix first: a plan that arrives too late fails however good the model is, so
``"horizon too short"`` is judged before the real trajectory.  Each :class:`Diagnosis` carries
the figures the rows were judged on and a sentence that says what the cause suggests trying.

The predicted means are judged as a trajectory of states (the plan's centre); a wide predicted
spread around a mean at the goal is a model that is unsure, which the real trial then tests.
A step is a state index ``t`` in ``0 .. T``.

Used by the swing-up experiments (:mod:`pegtutor.experiments.swing_up`, each failing seed's
row) with the benchmarks' :attr:`pegtutor.benchmarks.Benchmark.goal_error`; it knows nothing
of any task.  Meant for ``11_swing_up.ipynb`` and the teacher's guide (neither uses it yet).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from pegtutor import validation as check

# documented once, where learners import them: pegtutor.pilco.diagnose, .Diagnosis, .CAUSES
# (as pegtutor.pilco.TrialRecord is: two pages of one class make its bare name ambiguous)
__all__: list[str] = []

#: The causes :func:`diagnose` names, in the order its rows are tried.
CAUSES = (
    "solved",
    "model has not seen the goal",
    "policy search stuck",
    "horizon too short",
    "model wrong",
    "late hold",
)


@dataclass(frozen=True)
class Diagnosis:
    """The cause of a run's outcome, judged on its last learned trial (see the module text).

    Attributes
    ----------
    cause
        One of :data:`CAUSES`.
    reason
        A sentence with the figures: what the cause means and what to try.
    trial
        The index in the history (``TrialRecord.trial``) of the trial judged.
    steps
        The number of its real states, ``T + 1``.
    hold_steps
        The number of final states that must all be at the goal.
    first_at_goal_real, first_at_goal_predicted
        The first step at which the real states, and the predicted means, are at the goal
        (None if never).
    held_at_end, held_at_end_predicted
        The number of consecutive final states (real; predicted means) at the goal.
    closest_seen
        The smallest ``goal_error`` over every state of every trial before the one judged:
        how near the goal the data the model was fitted on came (``<= 1``: at it; None if no
        trial came before it).  A window of ``max_data`` transitions may have dropped the
        oldest of them from the model.
    predicted_cost, real_cost
        The trial's predicted ``J`` (None if not recorded) and its real cost.
    """

    cause: str
    reason: str
    trial: int
    steps: int
    hold_steps: int
    first_at_goal_real: int | None
    first_at_goal_predicted: int | None
    held_at_end: int
    held_at_end_predicted: int
    closest_seen: float | None
    predicted_cost: float | None
    real_cost: float

    def as_dict(self) -> dict:
        """The diagnosis as a JSON-ready dict (its fields, as Python numbers and strings)."""
        return asdict(self)


def _errors(goal_error: Callable, states: np.ndarray, what: str) -> np.ndarray:
    """``goal_error(states)`` checked: a finite (n,) array for states (n, D)."""
    try:
        e = goal_error(states)
    except Exception as err:  # a goal_error that cannot read the states is the argument's fault
        raise ValueError(f"goal_error failed on the states of {what}: {err}") from err
    return check.array(f"goal_error of the states of {what}", e, shape=(len(states),))


def _held_at_end(at: np.ndarray) -> int:
    """The number of consecutive true values at the end of ``at``."""
    misses = np.flatnonzero(~at)
    return len(at) if len(misses) == 0 else int(len(at) - 1 - misses[-1])


def _first(at: np.ndarray) -> int | None:
    hits = np.flatnonzero(at)
    return None if len(hits) == 0 else int(hits[0])


def _states(name: str, value) -> np.ndarray:
    return check.array(name, value, ndim=2)


def diagnose(history: Sequence, goal_error: Callable, hold_steps: int) -> Diagnosis:
    """Why the last learned trial of ``history`` did (not) succeed: the first row of the module's
    table that applies.

    Parameters
    ----------
    history
        :attr:`pegtutor.pilco.PILCO.history`: :class:`pegtutor.pilco.TrialRecord` rows (each
        with ``kind``, ``states`` (T+1, D), ``predicted_means`` (T+1, D) or empty,
        ``predicted_cost``, ``real_cost``), at least one of them learned (``kind`` not
        ``"random"``), the last learned one with its predicted means.
    goal_error
        ``states (n, D) -> (n,)``: a normalised distance of each state to the goal, ``<= 1``
        at the goal (e.g. the angle from upright over its tolerance).
    hold_steps
        The number of final states that must all be at the goal for success (>= 1, at most the
        trial's number of states).

    Returns
    -------
    Diagnosis
        The cause, a sentence that explains it, and the figures it was judged on.

    Raises
    ------
    ValueError
        Naming ``history`` (no learned trial, states that are not a finite (n, D) array, no
        predicted means), ``goal_error`` (not callable, failing, a value of the wrong shape or
        not finite) or ``hold_steps`` (not a whole number in ``1 .. T + 1``).
    """
    hold_steps = check.integer("hold_steps", hold_steps, minimum=1)
    if not callable(goal_error):
        raise ValueError(
            f"goal_error must be a function of the states; got {check.show(goal_error)}"
        )
    try:
        rows = list(history)
        kinds = [r.kind for r in rows]
    except (TypeError, AttributeError):
        raise ValueError(
            f"history must be a list of TrialRecord (PILCO.history); got {check.show(history)}"
        ) from None
    learned = [i for i, k in enumerate(kinds) if k != "random"]
    if not learned:
        raise ValueError(
            f"history has no learned trial ({len(rows)} random one(s)): run the agent's policy "
            "at least once before diagnosing it"
        )
    i = learned[-1]
    last = rows[i]
    what = f"trial {last.trial}"
    S = _states(f"history[{i}].states", last.states)
    if len(getattr(last, "predicted_means", [])) == 0:
        raise ValueError(
            f"history[{i}] ({what}) has no predicted_means: the diagnosis compares the model's "
            "prediction with the real trial"
        )
    M = _states(f"history[{i}].predicted_means", last.predicted_means)
    if hold_steps > len(S):
        raise ValueError(
            f"hold_steps must be at most the {len(S)} states of {what}; got {hold_steps}"
        )
    e_real = _errors(goal_error, S, what)
    at = e_real <= 1.0
    at_pred = _errors(goal_error, M, f"{what}'s prediction") <= 1.0
    seen = [
        _errors(goal_error, _states(f"history[{j}].states", rows[j].states), f"trial {j}")
        for j in range(i)
        if len(rows[j].states)
    ]
    closest = float(min(e.min() for e in seen)) if seen else None

    n, n_pred = len(S), len(M)
    first, first_pred = _first(at), _first(at_pred)
    held, held_pred = _held_at_end(at), _held_at_end(at_pred)
    latest, latest_pred = n - hold_steps, n_pred - hold_steps  # the last step a hold can begin
    predicted = None if last.predicted_cost is None else float(last.predicted_cost)
    real = float(last.real_cost)
    J = "" if predicted is None else f" (predicted cost {predicted:.1f}, real {real:.1f})"

    if held >= hold_steps:
        cause = "solved"
        reason = (
            f"The last {held} states of {what} are at the goal (at least {hold_steps} needed): "
            "the task is done."
        )
    elif closest is None or closest > 1.0:
        cause = "model has not seen the goal"
        near = "" if closest is None else f" (the closest was {closest:.2f} times the tolerance)"
        reason = (
            f"No state of the {i} trial(s) before {what} came within the goal{near}, so the model knows nothing of what happens "
            "there and cannot plan to reach it: explore more (longer or wilder random trials, "
            "more random trials) before trusting the search."
        )
    elif first_pred is None:
        cause = "policy search stuck"
        reason = (
            f"The model has seen the goal (the closest earlier state was {closest:.2f} times the "
            f"tolerance), but the policy the search found is predicted never to reach it{J}: "
            "a local optimum of the search; try several starts of the search, re-initialise "
            "the policy, or give the search more iterations."
        )
    elif first_pred > latest_pred:
        cause = "horizon too short"
        reason = (
            f"The model's plan reaches the goal only at step {first_pred} of {n_pred - 1}, too "
            f"late to be held for the {hold_steps} final states{J}: this plan fails even on a "
            "perfect model; a longer horizon (or a cost that weighs the hold more) leaves the "
            "search room to arrive in time."
        )
    elif first is None:
        cause = "model wrong"
        reason = (
            f"The model predicted the goal at step {first_pred}, but the real trial never "
            f"reached it (its closest state was {e_real.min():.2f} times "
            f"the tolerance){J}: the model is wrong where the plan goes; the trial's data "
            "correct it, so another trial (a larger budget) or a better fit of the model (more "
            "data kept, its hyperparameters) is what to try."
        )
    else:
        cause = "late hold"
        if first > latest:
            how = f"arrived at step {first}, after step {latest}, too late to be held"
        elif held == 0:
            how = f"arrived at step {first} but had left it by the end"
        else:
            how = f"arrived at step {first} but stayed only for the last {held} state(s)"
        if held_pred >= hold_steps:
            what_next = (
                f"the model expected it to stay{J}: it is nearly right, and the data of this "
                "trial, near the goal, often fix it in the next trial (a larger budget)."
            )
        else:
            what_next = (
                f"the model's own plan does not stay either (at the goal for the last "
                f"{held_pred} state(s)){J}: the search settled on passing through the goal; a "
                "longer horizon makes the hold weigh more, and several starts of the search may "
                "find a plan that holds."
            )
        reason = (
            f"The real trial reached the goal but did not hold it for the {hold_steps} final "
            f"states: it {how}; {what_next}"
        )
    return Diagnosis(
        cause=cause,
        reason=reason,
        trial=int(last.trial),
        steps=int(n),
        hold_steps=hold_steps,
        first_at_goal_real=first,
        first_at_goal_predicted=first_pred,
        held_at_end=held,
        held_at_end_predicted=held_pred,
        closest_seen=closest,
        predicted_cost=predicted,
        real_cost=real,
    )
