"""The diagnosis of a PILCO run against histories built by hand: for each cause a history whose
trajectories were drawn to have it (the expected cause is read off the drawing, not computed),
the figures against the drawing, the order of the rows where two could apply, and bad input.

The drawings: a state is ``(x, 0)`` and the goal is ``|x| <= 1`` (``goal_error = |x|``); a
trial has T + 1 = 10 states (steps 0..9) and success needs the last 3 at the goal, so a hold
must begin by step 7.  In the strings below each character is one step: ``G`` at the goal
(x = 0.5), ``.`` away from it (x = 3).
"""

import json

import numpy as np
import pytest

from pegtutor.pilco import CAUSES, Diagnosis, TrialRecord, diagnose

HOLD = 3


def goal_error(states):
    return np.abs(np.asarray(states)[:, 0])


def path(drawing: str) -> list:
    return [[0.5 if c == "G" else 3.0, 0.0] for c in drawing]


def record(k, drawing, plan=None, kind="policy"):
    return TrialRecord(
        trial=k,
        kind=kind,
        real_cost=float(drawing.count(".")),
        predicted_cost=None if plan is None else float(plan.count(".")),
        predicted_sd=None,
        success=False,
        collisions=0,
        n_data=9 * k,
        seconds=0.0,
        states=path(drawing),
        predicted_means=[] if plan is None else path(plan),
    )


SEEN = "....GG...."  # a random trial that passed through the goal
UNSEEN = ".........."  # one that never came near it


def history(real, plan, first=SEEN):
    return [record(0, first, kind="random"), record(1, real, plan)]


# (the earlier trial, the real trajectory, the plan) -> the cause, as drawn
CASES = {
    "held for the last 3 steps": (SEEN, "......GGGG", "......GGGG", "solved"),
    "held, though the model had not seen the goal": (UNSEEN, ".......GGG", "..........", "solved"),
    "data never near the goal": (UNSEEN, "...GG.....", "...GGGGGGG", "model has not seen the goal"),
    "plan never gets there": (SEEN, "..........", "..........", "policy search stuck"),
    "plan arrives at step 8, too late": (SEEN, "..........", "........GG", "horizon too short"),
    "plan late, real arrives in time and falls off": (
        SEEN, "..GGG.....", "........GG", "horizon too short",
    ),
    "plan in time, the real trial never arrives": (SEEN, "..........", "..GGGGGGGG", "model wrong"),
    "plan in time, the real trial arrives at step 8": (
        SEEN, "........GG", "...GGGGGGG", "late hold",
    ),
    "plan in time, the real trial falls off": (SEEN, "..GGGG...G", "..GGGGGGGG", "late hold"),
    "plan and real fall off alike": (SEEN, "..GGGG....", "..GGGG....", "late hold"),
    "held 2 of the 3 steps": (SEEN, ".......GG.", "....GGGGGG", "late hold"),
}  # fmt: skip


@pytest.mark.parametrize("name", CASES)
def test_each_drawn_history_gets_the_cause_it_was_drawn_with(name):
    first, real, plan, cause = CASES[name]
    d = diagnose(history(real, plan, first), goal_error, HOLD)
    assert d.cause == cause, d.reason
    assert d.cause in CAUSES and isinstance(d, Diagnosis)
    assert d.trial == 1 and d.steps == 10 and d.hold_steps == HOLD


def test_every_cause_is_drawn():
    assert {case[-1] for case in CASES.values()} == set(CAUSES)


def test_the_figures_are_those_of_the_drawing():
    d = diagnose(history("..GGGG...G", "..GGGG....", SEEN), goal_error, HOLD)
    assert (d.first_at_goal_real, d.first_at_goal_predicted) == (2, 2)
    assert (d.held_at_end, d.held_at_end_predicted) == (1, 0)
    assert d.closest_seen == 0.5 and (d.predicted_cost, d.real_cost) == (6.0, 5.0)
    assert "step 2" in d.reason and "last 1 state" in d.reason and "plan does not stay" in d.reason
    d = diagnose(history("..GGGG....", "..GGGGGGGG"), goal_error, HOLD)
    assert "had left it" in d.reason and "expected it to stay" in d.reason
    d = diagnose(history("..........", "..........", UNSEEN), goal_error, HOLD)
    assert (d.first_at_goal_real, d.first_at_goal_predicted, d.held_at_end) == (None, None, 0)
    assert d.closest_seen == 3.0 and "3.00 times" in d.reason


def test_the_goal_includes_its_edge_and_the_hold_must_be_whole():
    at_edge = [[1.0, 0.0]] * 3  # goal_error exactly 1: at the goal
    h = history("..........", "..GGGGGGGG")
    h[1].states = path(".......") + at_edge
    assert diagnose(h, goal_error, HOLD).cause == "solved"
    h[1].states = [*path("......."), [1.0 + 1e-12, 0.0], *at_edge[:2]]
    assert diagnose(h, goal_error, HOLD).cause == "late hold"
    # a hold may begin at step 7 and no later: arriving at 7 is held, at 8 is too late
    assert diagnose(history(".......GGG", "..GGGGGGGG"), goal_error, HOLD).cause == "solved"
    late = diagnose(history("..........", ".......GGG"), goal_error, HOLD)
    assert late.cause == "model wrong" and late.first_at_goal_predicted == 7


def test_what_the_model_saw_is_every_trial_before_the_one_judged_and_not_that_one():
    # the judged trial passes through the goal, but no earlier one did
    h = history("...GG.....", "...GGGGGGG", UNSEEN)
    assert diagnose(h, goal_error, HOLD).cause == "model has not seen the goal"
    # a learned trial before it did: the model was fitted on that one too
    h = [h[0], record(1, "....G.....", ".........."), record(2, "...GG.....", "...GGGGGGG")]
    d = diagnose(h, goal_error, HOLD)
    assert (d.cause, d.trial, d.closest_seen) == ("late hold", 2, 0.5)


def test_the_diagnosis_is_json_ready():
    d = diagnose(history("..GGGG...G", "..GGGG...."), goal_error, HOLD)
    back = json.loads(json.dumps(d.as_dict()))
    assert back["cause"] == "late hold" and back["first_at_goal_real"] == 2
    assert set(back) == set(Diagnosis.__dataclass_fields__)


def test_against_a_reference_read_off_the_strings():
    """Every drawing of the at-goal flags of a 6-step trial and its plan (hold 2), the cause
    found by reading the strings (str.find, rstrip) and the table's rows."""
    rng = np.random.default_rng(0)
    for _ in range(300):
        real = "".join(rng.choice(["G", "."], 6))
        plan = "".join(rng.choice(["G", "."], 6))
        first = rng.choice([SEEN, UNSEEN])
        held = len(real) - len(real.rstrip("G"))
        if held >= 2:
            want = "solved"
        elif "G" not in first:
            want = "model has not seen the goal"
        elif "G" not in plan:
            want = "policy search stuck"
        elif plan.find("G") > 6 - 2:
            want = "horizon too short"
        elif "G" not in real:
            want = "model wrong"
        else:
            want = "late hold"
        got = diagnose(history(real, plan, first), goal_error, 2)
        assert got.cause == want, (real, plan, first)
        assert got.held_at_end == held
        assert got.first_at_goal_real == (None if "G" not in real else real.find("G"))


def test_bad_input_is_refused_naming_the_argument():
    h = history("..GGGG...G", "..GGGG....")
    for bad in (0, -1, 2.5, True, "3", 11):
        with pytest.raises(ValueError, match="hold_steps"):
            diagnose(h, goal_error, bad)
    with pytest.raises(ValueError, match="goal_error"):
        diagnose(h, "upright", HOLD)
    with pytest.raises(ValueError, match=r"goal_error.*shape"):
        diagnose(h, lambda s: goal_error(s)[:-1], HOLD)
    with pytest.raises(ValueError, match=r"goal_error.*finite"):
        diagnose(h, lambda s: goal_error(s) * np.nan, HOLD)
    with pytest.raises(ValueError, match="goal_error failed"):
        diagnose(h, lambda s: s[:, 7], HOLD)
    with pytest.raises(ValueError, match="history has no learned trial"):
        diagnose(h[:1], goal_error, HOLD)
    with pytest.raises(ValueError, match="history has no learned trial"):
        diagnose([], goal_error, HOLD)
    with pytest.raises(ValueError, match="history"):
        diagnose(None, goal_error, HOLD)
    with pytest.raises(ValueError, match="history"):
        diagnose([1, 2], goal_error, HOLD)
    no_plan = [h[0], record(1, "..GGGG...G")]
    with pytest.raises(ValueError, match=r"history\[1\].*predicted_means"):
        diagnose(no_plan, goal_error, HOLD)
    h[1].states[4] = [np.nan, 0.0]
    with pytest.raises(ValueError, match=r"history\[1\]\.states.*finite"):
        diagnose(h, goal_error, HOLD)
