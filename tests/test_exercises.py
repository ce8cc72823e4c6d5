"""The exercise machinery, and the checkers of notebook 00 with right and wrong answers."""

import numpy as np
import pytest

from pegtutor.exercises import check, exercise, grade, is_correct, registry, yours_or_reference
from pegtutor.exercises.diagnose import across_cases, compare, first_disagreement
from pegtutor.scene import default_scene


def test_registry_loads_every_notebook_module():
    keys = registry()
    assert "00.hole-cells" in keys and "00.start-target-distance" in keys
    assert all(k[:2].isdigit() and k[2] == "." for k in keys)


def test_check_says_right_wrong_and_unanswered(capsys):
    s = default_scene()
    distance = float(np.hypot(0.7 - 0.2, 0.225 - 0.75))  # by hand
    check("00.start-target-distance", distance)
    assert "Correct" in capsys.readouterr().out
    check("00.start-target-distance", distance + 0.01)
    out = capsys.readouterr().out
    assert "Not yet" in out and "Hint: scene.start_xy" in out
    check("00.start-target-distance", None)
    assert "Not answered" in capsys.readouterr().out
    check("00.start-target-distance", "far")
    assert "wrong form" in capsys.readouterr().out
    assert is_correct("00.start-target-distance", distance)
    assert not is_correct("00.start-target-distance", None)
    # the hole is 0.12 m wide; 20 x 20 cells of 0.05 m: centres 0.625..0.775 -> 0.675, 0.725
    assert s.hole_width == 0.12
    assert is_correct("00.hole-cells", 2)
    assert not is_correct("00.hole-cells", 3)
    assert not is_correct("00.hole-cells", 2.5)


def test_unknown_key_and_duplicate_registration(capsys):
    check("99.nothing", 1)  # a typo in a key is said, not raised
    assert "no exercise called '99.nothing'" in capsys.readouterr().out
    with pytest.raises(ValueError, match="twice"):
        exercise("00.hole-cells")(lambda a: True)
    with pytest.raises(ValueError, match="kind"):
        exercise("00.x", kind="essay")
    with pytest.raises(ValueError, match="points"):
        exercise("00.x", points=0)
    with pytest.raises(ValueError, match=r"NN\.name"):
        exercise("hole-cells")
    with pytest.raises(ValueError, match="fn, rng"):
        exercise("00.y", kind="implement")(lambda fn: True)


class _Hostile:
    """An answer whose every conversion raises something unusual."""

    def __float__(self):
        raise OverflowError("no")

    def __int__(self):
        raise MemoryError("no")

    def __repr__(self):
        raise RuntimeError("no repr either")


@pytest.mark.parametrize(
    "answer",
    [
        float("inf"),
        float("nan"),
        10**400,
        -(10**400),
        "2",
        [2],
        {2: 2},
        _Hostile(),
        object(),
        np.array([np.nan, 1.0]),
        lambda *a: 1 / 0,
        len,
    ],
)
def test_check_never_raises(answer, capsys):
    for key in registry():
        check(key, answer)  # must not raise, whatever the answer
    out = capsys.readouterr().out.splitlines()
    assert len(out) == len(registry()) and all(line.startswith("[") for line in out)


def test_registry_describes_every_exercise_as_data():
    exercises = registry()
    assert list(exercises) == sorted(exercises)
    for key, ex in exercises.items():
        assert ex.key == key and ex.notebook == key[:2]
        assert ex.kind in ("compute", "concept", "implement", "assemble", "written")
        assert isinstance(ex.points, int) and ex.points >= 1
        assert bool(ex.rubric) == (ex.kind == "written")  # a rubric for what is graded by hand
        # what a build-it answer, or an assemble-it answer in code, must not call (the challenge's
        # answer is four numbers)
        code = ex.kind == "implement" or (ex.kind == "assemble" and key != "11.challenge")
        assert bool(ex.refuses) == code, key


def test_grade_is_all_or_nothing_and_never_raises():
    distance = float(np.hypot(0.5, 0.525))
    points = registry()["00.start-target-distance"].points
    assert grade("00.start-target-distance", distance, seed=1)[0] == points
    score, feedback = grade("00.start-target-distance", distance + 1, seed=1)
    assert score == 0 and "Not yet" in feedback
    assert grade("00.start-target-distance", None, seed=1)[0] == 0
    assert grade("99.nothing", 1, seed=1)[0] == 0


def test_an_unwritten_stub_is_not_answered_yet(capsys):
    def stub(x):
        raise NotImplementedError

    exercise("00.test-stub", kind="implement")(lambda fn, rng: fn(rng.normal()) == 0)
    try:
        check("00.test-stub", stub)
        assert "Not written yet" in capsys.readouterr().out
        assert not is_correct("00.test-stub", stub)
        assert is_correct("00.test-stub", lambda x: 0)
        assert yours_or_reference("00.test-stub", stub, abs) is abs
        assert "using pegtutor's abs" in capsys.readouterr().out
        mine = lambda x: 0  # noqa: E731
        assert yours_or_reference("00.test-stub", mine, abs) is mine
    finally:
        from pegtutor.exercises import _REGISTRY

        del _REGISTRY["00.test-stub"]


def test_compare_diagnoses_the_usual_mistakes():
    want = np.array([[1.0, 2.0], [3.0, 4.0]])
    assert compare(want + 1e-12, want) is None
    assert "shape (4,)" in compare(want.ravel(), want)
    assert "shape (3,)" in compare(np.ones(3), want)
    assert "transpose" in compare(want.T, want)
    assert "wrong sign" in compare(-want, want)
    assert "constant factor" not in compare(0.5 * want, want)  # one case: any error is a factor
    assert compare(0.865, 1.0) == "the result is 0.865; the right value is 1."
    assert "non-finite" in compare(want * np.nan, want)
    assert "up to 1" in compare(want + np.eye(2), want)
    assert "number or an array" in compare("x", want)
    calls = [("x = 1", (1.0,)), ("x = 2", (2.0,))]
    assert first_disagreement(lambda x: x * x, lambda x: x * x, calls) is None
    assert first_disagreement(lambda x: 2 * x, lambda x: x * x, calls).startswith("on x = 1")


def test_a_constant_factor_or_offset_is_named_only_when_two_cases_share_it():
    a, b = np.array([1.0, -2.0]), np.array([[3.0, 0.5], [0.25, 4.0]])
    assert across_cases([(0.5 * a, a)]) is None  # a single case says nothing
    assert "0.5 times" in across_cases([(0.5 * a, a), (0.5 * b, b)], "Q")
    assert across_cases([(0.5 * a, a), (0.7 * b, b)]) is None
    assert "0.1 more" in across_cases([(a + 0.1, a), (b + 0.1, b), (2.1, 2.0)])
    assert "0.25 less" in across_cases([(-1.25, -1.0), (2.75, 3.0)])
    # F - 1 on two cases: an offset, never a factor
    message = across_cases([(0.8 - 1, 0.8), (-3.0 - 1, -3.0)], "F")
    assert "added constant" in message and "factor" not in message
