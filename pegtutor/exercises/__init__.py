"""Self-checking exercises: every exercise in the notebooks ends with ``check(key, answer)``.

An exercise cell in a notebook reads::

    answer = None  # replace None with your answer
    check("00.hole-cells", answer)

``check`` prints whether the answer is right and, if not, a hint; it never raises, so a
notebook with unanswered exercises still runs top to bottom.  The checkers live here, in
one file per notebook (``nb00.py``, ``nb01.py``, ...), so they are unit-tested with the rest
of the package (``tests/test_exercises.py``).  Solutions are in the notebooks, folded in a
``<details>`` block under the exercise.

How exercises work is explained in ``00_welcome.ipynb``.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["Exercise", "check", "exercise", "is_correct", "registry"]


@dataclass(frozen=True)
class Exercise:
    """One exercise: ``checker(answer)`` returns ``(correct, message)``."""

    key: str
    checker: Callable[[object], tuple[bool, str]]
    hint: str = ""


_REGISTRY: dict[str, Exercise] = {}


def exercise(key: str, hint: str = "") -> Callable:
    """Register ``fn(answer) -> bool | (bool, message)`` as the checker of exercise ``key``.

    The checker may raise ``TypeError`` or ``ValueError`` for answers of the wrong kind; the
    learner sees the message, not a traceback.
    """

    def register(fn: Callable) -> Callable:
        def checker(answer: object) -> tuple[bool, str]:
            result = fn(answer)
            if isinstance(result, tuple):
                return bool(result[0]), str(result[1])
            return bool(result), ""

        if key in _REGISTRY:
            raise ValueError(f"exercise {key!r} is registered twice")
        _REGISTRY[key] = Exercise(key, checker, hint)
        return fn

    return register


def registry() -> dict[str, Exercise]:
    """All exercises of the course, by key (loads every ``nbXX`` module)."""
    for info in pkgutil.iter_modules(__path__):
        importlib.import_module(f"{__name__}.{info.name}")
    return dict(_REGISTRY)


def _verdict(key: str, answer: object) -> tuple[bool | None, str]:
    exercises = registry()
    if key not in exercises:
        raise KeyError(f"no exercise called {key!r}; known: {sorted(exercises)}")
    ex = exercises[key]
    if answer is None or answer is Ellipsis:
        return None, "Not answered yet: replace None with your answer and run the cell again."
    try:
        ok, message = ex.checker(answer)
    except (TypeError, ValueError) as err:
        ok, message = False, f"that answer has the wrong form: {err}"
    if ok:
        return True, f"Correct. {message}".rstrip()
    hint = f" Hint: {ex.hint}" if ex.hint else ""
    return False, f"Not yet. {message}{hint}".rstrip()


def is_correct(key: str, answer: object) -> bool:
    """Whether ``answer`` solves exercise ``key`` (no printing)."""
    return bool(_verdict(key, answer)[0])


def check(key: str, answer: object) -> None:
    """Check the learner's ``answer`` to exercise ``key`` and print the verdict (with a hint)."""
    print(f"[{key}] {_verdict(key, answer)[1]}")
