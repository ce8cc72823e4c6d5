"""Self-checking exercises: every exercise in the notebooks ends with ``check(key, answer)``.

An exercise cell in a notebook reads::

    # Exercise 02.1: the question, wrapped at 88 characters
    answer = None  # replace None with your answer
    check("02.update", answer)

and a "build it" exercise hands the learner a stub to complete::

    # Exercise 02.6 (build it): the Q-learning update of one step (Eq 3-5, 3-6)
    def q_update(Q, s, a, r, s_next, terminated, alpha, gamma):
        \"\"\"... shapes ...\"\"\"
        raise NotImplementedError("write the body of q_update")


    check("02.q-update", q_update)

The lines between the prompt comment and the ``check`` line are the learner's; the Markdown
cell that follows holds the solution, folded in ``<details>``, as one ``python`` block that
replaces exactly those lines.  The classroom tools (``python -m pegtutor classroom``) rely on
that layout.

Exercises are data.  Each one is registered with its key ``"NN.name"`` (``NN`` is the
notebook), its ``kind`` and its ``points``:

- ``"compute"``: a number, array or list worked out by hand or with a few lines of code;
- ``"concept"``: a choice or a short answer that shows a reading of the idea;
- ``"implement"``: a function the learner writes; the checker calls it on fresh random cases
  it never showed, compares with the package's implementation and names what is wrong;
- ``"assemble"``: a whole algorithm the learner puts together from their own pieces (an
  episode loop, a predicted cost over T steps, a gradient checker, PILCO's outer loop); the
  checker runs it on hidden seeds and grades what it *achieves* (a policy that reaches the
  goal, a cost that matches the package's prediction, wrong derivatives caught, a pendulum
  swung up), set beside the package's own result, and diagnoses the usual ways such a loop
  fails.  Its checker bounds the work it lets the answer do (a step or trial budget), so a
  loop that never ends is a diagnosis, not a hung notebook.
- ``"written"``: a short explanation in words, graded by the teacher with the rubric kept in
  the registry (``check`` has nothing to check; the classroom edition makes it an nbgrader
  manually graded cell).

An ``implement`` exercise also says, as data, which package functions compute its answer
(``refuses``: calling any of them from the learner's function scores 0, see
:mod:`pegtutor.exercises.guard`), what the learner may build on (``may_call``), which
arguments the contract updates in place (``in_place``; every other array argument must come
back unchanged) and which function :func:`yours_or_reference` falls back to (``reference``).

``check`` prints whether the answer is right and, if not, a hint; it never raises, whatever
the answer, so a notebook with unanswered exercises still runs top to bottom.  The learner's
code runs under a time limit (``TIME_LIMIT`` seconds by default, ``time_limit=`` to change it),
and an answer that calls ``exit()`` or is interrupted gets a verdict too (``_limits``).  A key
that names no exercise is said as such: ``check`` prints it, ``grade`` scores it 0 with that
sentence, and ``is_correct`` raises ``KeyError`` (a misspelt key in a notebook's code is a
bug to fix, not a wrong answer).  ``grade``
scores an answer for the classroom tools on hidden cases (a seed the learner never sees).
The checkers live here, one file per notebook (``nb00.py``, ``nb01.py``, ...), and are
unit-tested with the rest of the package (``tests/test_exercises*.py``).

How exercises work is explained in ``00_welcome.ipynb``.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pegtutor.exercises._limits import Stopped, run_learner
from pegtutor.exercises.guard import RaisedOnCase, Refused, guarded

__all__ = [
    "ASSEMBLE_TIME_LIMIT",
    "KINDS",
    "OWN_LIMIT",
    "TIME_LIMIT",
    "Exercise",
    "check",
    "exercise",
    "grade",
    "is_correct",
    "registry",
    "written",
    "yours_or_reference",
]

KINDS = ("compute", "concept", "implement", "assemble", "written")
DEFAULT_POINTS = {"compute": 1, "concept": 1, "implement": 3, "assemble": 5, "written": 2}
TIME_LIMIT = 10.0  # seconds the checking of one answer may take (the learner's code included)
#: the time limit of an assemble-it check, which runs the learner's whole algorithm (and the
#: package's beside it) on hidden seeds; an exercise may register its own (``time_limit=``)
ASSEMBLE_TIME_LIMIT = 240.0


@dataclass(frozen=True)
class Exercise:
    """One exercise of the course, described as data.

    Attributes
    ----------
    key : str
        ``"NN.name"``; ``NN`` is the notebook's number.
    notebook : str
        The notebook's number, ``"00"`` to ``"99"``.
    kind : str
        One of :data:`KINDS`: ``"compute"``, ``"concept"``, ``"implement"``, ``"assemble"``.
    points : int
        What the exercise is worth in the classroom edition.
    hint : str
        Shown with a wrong answer.
    checker : callable
        ``checker(answer, rng=None) -> (correct, message)``; ``rng`` draws the test cases of
        an ``implement`` exercise and the hidden seeds of an ``assemble`` one (fresh ones
        when ``None``; the other kinds ignore it).
    time_limit : float
        The seconds its check may take by default (:data:`TIME_LIMIT`, or
        :data:`ASSEMBLE_TIME_LIMIT` for an ``assemble`` exercise, unless registered).
    reference : str
        ``implement``: import path of the package's function that :func:`yours_or_reference`
        falls back to (``""`` when there is none).
    refuses : tuple of str
        ``implement`` and ``assemble``: import paths of the package functions that compute
        the answer (for ``assemble``, the package's whole algorithm); the learner's function
        must not call them (:mod:`pegtutor.exercises.guard`).
    may_call : tuple of str
        ``implement``: what the learner may build on (told in the refusal's message).
    in_place : dict
        ``implement``: ``argument name -> position`` of the arguments the contract updates in
        place (exempt from the unchanged-inputs rule; the checker checks the update).
    question, rubric : str
        ``written``: the question as the notebook prints it, and the teacher's rubric.
    """

    key: str
    notebook: str
    kind: str
    points: int
    hint: str
    checker: Callable[[object, np.random.Generator], tuple[bool, str]]
    reference: str = ""
    refuses: tuple[str, ...] = ()
    may_call: tuple[str, ...] = ()
    in_place: tuple[tuple[str, int], ...] = ()
    question: str = ""
    rubric: str = ""
    time_limit: float = TIME_LIMIT


_REGISTRY: dict[str, Exercise] = {}


def exercise(
    key: str,
    hint: str = "",
    kind: str = "compute",
    points: int | None = None,
    time_limit: float | None = None,
    *,
    reference: str = "",
    refuses: tuple[str, ...] = (),
    may_call: tuple[str, ...] = (),
    in_place: dict[str, int] | None = None,
):
    """Register a checker as exercise ``key``.

    The checker is ``fn(answer) -> bool | (bool, message)``, or, for ``kind="implement"`` and
    ``kind="assemble"``, ``fn(answer, rng) -> bool | (bool, message)`` where ``rng`` is a
    ``numpy.random.Generator`` that draws the cases (or the hidden seeds) the learner's code
    is tried on.  It may raise ``TypeError`` or ``ValueError`` for answers of the wrong kind;
    the learner sees the message, not a traceback.  ``points`` defaults to
    :data:`DEFAULT_POINTS` (1, 3 for ``implement``, 5 for ``assemble``); ``time_limit``, the
    seconds its check may take, to :data:`TIME_LIMIT` (:data:`ASSEMBLE_TIME_LIMIT` for
    ``assemble``).  ``reference``, ``refuses``, ``may_call`` and ``in_place`` are the data of an
    ``implement`` or ``assemble`` exercise described in :class:`Exercise` (every course
    exercise with code for an answer refuses at least one function;
    ``tests/test_exercises_guard.py`` checks that).  (``written`` questions are
    registered with :func:`written`.)
    """
    _check_key(key)
    if kind not in KINDS or kind == "written":
        raise ValueError(f"kind must be one of {KINDS[:-1]} (written: use written()), got {kind!r}")
    if points is None:
        points = DEFAULT_POINTS[kind]
    if isinstance(points, bool) or not isinstance(points, int) or points < 1:
        raise ValueError(f"points must be a positive integer, got {points!r}")
    if time_limit is None:
        time_limit = ASSEMBLE_TIME_LIMIT if kind == "assemble" else TIME_LIMIT
    time_limit = _check_time_limit(time_limit)

    def register(fn: Callable) -> Callable:
        takes_rng = len(inspect.signature(fn).parameters) >= 2
        if kind in ("implement", "assemble") and not takes_rng:
            raise ValueError(f"the checker of {kind} exercise {key!r} must take (fn, rng)")

        def checker(answer: object, rng: np.random.Generator | None = None) -> tuple[bool, str]:
            if rng is None:
                rng = np.random.default_rng()
            result = fn(answer, rng) if takes_rng else fn(answer)
            if isinstance(result, tuple):
                return bool(result[0]), str(result[1])
            return bool(result), ""

        _add(
            Exercise(
                key,
                key[:2],
                kind,
                points,
                hint,
                checker,
                reference=reference,
                refuses=tuple(refuses),
                may_call=tuple(may_call),
                in_place=tuple((in_place or {}).items()),
                time_limit=time_limit,
            )
        )
        return fn

    return register


def _check_key(key: str) -> None:
    if not (isinstance(key, str) and len(key) > 3 and key[:2].isdigit() and key[2] == "."):
        raise ValueError(f"key must read 'NN.name' (NN the notebook's number), got {key!r}")


def _add(ex: Exercise) -> None:
    if ex.key in _REGISTRY:
        raise ValueError(f"exercise {ex.key!r} is registered twice")
    _REGISTRY[ex.key] = ex


def _not_checked(answer: object) -> tuple[bool, str]:
    return False, "a written answer is graded by your teacher; check has nothing to say."


def written(key: str, question: str, rubric: str, points: int = DEFAULT_POINTS["written"]) -> None:
    """Register written question ``key``: an explanation in words, graded by hand.

    ``question`` is printed in the notebook (in the Markdown cell that starts
    ``**Written question NN.k**``); ``rubric`` says what earns the ``points`` (shown in the
    teacher's edition only).
    """
    _check_key(key)
    if isinstance(points, bool) or not isinstance(points, int) or points < 1:
        raise ValueError(f"points must be a positive integer, got {points!r}")
    if not question.strip() or not rubric.strip():
        raise ValueError(f"written question {key!r} needs a question and a rubric")
    _add(
        Exercise(
            key,
            key[:2],
            "written",
            points,
            "",
            lambda answer, rng=None: _not_checked(answer),
            question=question.strip(),
            rubric=rubric.strip(),
        )
    )


def registry() -> dict[str, Exercise]:
    """All exercises of the course, by key, in notebook order (loads every ``nbXX`` module)."""
    for info in pkgutil.iter_modules(__path__):
        importlib.import_module(f"{__name__}.{info.name}")
    return dict(sorted(_REGISTRY.items()))


def _describe_error(err: BaseException) -> str:
    text = str(err)
    if len(text) > 300:
        text = text[:300] + " ..."
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


#: ``time_limit=OWN_LIMIT`` (the default of check, is_correct and grade): the exercise's own
OWN_LIMIT = "the exercise's own"


def _check_time_limit(time_limit: float | str | None) -> float | str | None:
    if time_limit is None or time_limit is OWN_LIMIT:
        return time_limit
    if isinstance(time_limit, bool) or not isinstance(time_limit, (int, float)):
        raise ValueError(f"time_limit must be a number of seconds or None, got {time_limit!r}")
    if not time_limit > 0 or time_limit == float("inf"):
        raise ValueError(f"time_limit must be positive and finite, got {time_limit!r}")
    return float(time_limit)


def _verdict(
    key: str, answer: object, rng: np.random.Generator, time_limit: float | str | None = OWN_LIMIT
) -> tuple[bool | None, str]:
    """``(True | False | None, message)``: right, wrong, or not answered.  Never raises."""
    try:
        exercises = registry()
    except Exception as err:  # a broken checker module must not break the learner's notebook
        return False, f"the exercise checkers could not be loaded ({_describe_error(err)})."
    if key not in exercises:
        return None, f"there is no exercise called {key!r}; known: {', '.join(exercises)}."
    ex = exercises[key]
    if time_limit is OWN_LIMIT:
        time_limit = ex.time_limit
    if answer is None or answer is Ellipsis:
        return None, "Not answered yet: replace None with your answer and run the cell again."
    if ex.kind == "written":
        return None, "A written answer: your teacher grades it with the course's rubric."
    if ex.kind in ("implement", "assemble") and callable(answer):
        answer = guarded(answer, ex.refuses, ex.may_call, dict(ex.in_place))
    try:
        ok, message = run_learner(lambda: ex.checker(answer, rng), time_limit)
    except (Stopped, Refused, RaisedOnCase) as err:
        ok, message = False, str(err)
    except NotImplementedError:
        name = getattr(answer, "__name__", "your function")
        return None, f"Not written yet: replace the `raise NotImplementedError` in {name}."
    except (TypeError, ValueError, ArithmeticError) as err:
        ok, message = False, f"that answer has the wrong form: {err}"
    except RecursionError:
        ok, message = False, "your answer recursed without end."
    except Exception as err:  # the learner's function may raise anything
        ok, message = False, f"running your answer raised {_describe_error(err)}."
    if ok:
        return True, f"Correct. {message}".rstrip()
    hint = f" Hint: {ex.hint}" if ex.hint else ""
    return False, f"Not yet. {message}{hint}".rstrip()


def is_correct(
    key: str, answer: object, seed: int | None = None, *, time_limit: float | str | None = OWN_LIMIT
) -> bool:
    """Whether ``answer`` solves exercise ``key`` (no printing).

    ``seed`` fixes the cases an ``implement`` exercise is tried on; ``None`` draws fresh ones.
    ``time_limit`` is the seconds the check may take (the exercise's own by default,
    :attr:`Exercise.time_limit`; ``None``: no limit); an answer that
    runs longer is not correct.  Whatever the answer, this returns a bool; but a ``key`` that
    names no exercise raises ``KeyError`` (with the known keys), so that a misspelt key is not
    taken for a wrong answer.
    """
    time_limit = _check_time_limit(time_limit)
    try:
        known = registry()
    except Exception:  # a broken checker module: _verdict says so; here it is not correct
        return False
    if key not in known:
        raise KeyError(f"there is no exercise called {key!r}; known: {', '.join(known)}")
    return _verdict(key, answer, np.random.default_rng(seed), time_limit)[0] is True


def check(key: str, answer: object, *, time_limit: float | str | None = OWN_LIMIT) -> None:
    """Check the learner's ``answer`` to exercise ``key`` and print the verdict (with a hint).

    Never raises: a wrong key, an answer of the wrong kind, a function that crashes, runs
    past ``time_limit`` seconds (the exercise's own by default; ``None``: no limit), calls ``exit()`` or is interrupted all
    end in a printed sentence.  ``implement`` exercises are tried on fresh random cases.
    """
    try:
        limit = _check_time_limit(time_limit)
        print(f"[{key}] {_verdict(key, answer, np.random.default_rng(), limit)[1]}")
    except Exception as err:  # printing itself failed (an answer whose repr raises, say)
        print(f"[{key}] the answer could not be checked ({_describe_error(err)}).")


def grade(
    key: str, answer: object, seed: int, *, time_limit: float | str | None = OWN_LIMIT
) -> tuple[int, str]:
    """Score ``answer`` for the classroom tools: ``(points earned, feedback)``; never raises.

    All or nothing: the exercise's points when it is right, 0 otherwise (an unknown ``key``
    included, with a sentence that says so).  ``seed`` draws the hidden cases of an
    ``implement`` exercise (the grader's own, never shown to learners); ``time_limit`` as in
    :func:`check`.
    """
    try:
        exercises = registry()
        if key not in exercises:
            return 0, f"there is no exercise called {key!r}"
        ex = exercises[key]
        limit = _check_time_limit(time_limit)
        ok, message = _verdict(key, answer, np.random.default_rng(seed), limit)
    except Exception as err:
        return 0, f"could not be graded ({_describe_error(err)})"
    return (ex.points if ok is True else 0), message


def yours_or_reference(key: str, yours: Callable, reference: Callable | None = None) -> Callable:
    """The learner's function if it passes exercise ``key``, else the package's reference.

    Used right after a "build it" exercise, so the rest of the notebook runs the learner's
    code once it is right and still runs (on the package's code) before it is.  Prints which
    one is used.  ``reference`` defaults to the exercise's registered ``reference`` (an
    import path resolved here, so the notebook never imports the answer itself).  A ``key`` that names no exercise
    raises ``KeyError`` (see :func:`is_correct`).
    """
    if reference is None:
        from pegtutor.exercises.guard import resolve

        path = registry()[key].reference
        if not path:
            raise ValueError(f"exercise {key!r} has no registered reference: pass one")
        reference = resolve(path)
    name = getattr(reference, "__qualname__", "the package's function")
    if is_correct(key, yours):
        print(f"Using your {getattr(yours, '__name__', 'function')} from here on.")
        return yours
    print(f"Your function does not pass {key} yet: using pegtutor's {name} from here on.")
    return reference
