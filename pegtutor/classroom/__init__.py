"""Teaching the course to a class: student edition, grading, teacher's guide.

The command line (``python -m pegtutor classroom ...``) is a thin layer over these:

- :func:`write_student_edition` (``classroom student --out DIR``): every notebook as a student
  gets it, solutions removed (``editions.student_edition``);
- :func:`write_solutions_edition` (``classroom solutions --out DIR``): the teacher's answer key;
- :func:`grade_submissions` (``classroom grade SUBMISSIONS --out DIR``): nbgrader executes and
  scores every student's notebooks, each student on their own and, with bubblewrap, every
  kernel in a sandbox (``grading``, ``sandbox``); ``DIR/grades.csv`` gets one row per exercise;
- ``guide.update_guide`` (``classroom guide``): the generated tables of ``docs/teaching.md``.

The self-study notebooks in ``notebooks/`` are never changed.  How a teacher uses all this is
in ``docs/teaching.md``.  nbgrader is the extra ``pip install -e ".[classroom]"``; only grading
needs it.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Sequence
from pathlib import Path

from pegtutor.classroom.kernel import fresh_registry

__all__ = [
    "GradingResult",
    "grade_submissions",
    "write_solutions_edition",
    "write_student_edition",
]

# This file imports nothing heavy.  A graded cell imports ``pegtutor.classroom.kernel`` inside
# the student's kernel, and Python runs this package's ``__init__`` first: importing nbformat
# here (its JSON-schema format checkers) took 2.5-4 s of the first graded cell's time limit in
# every notebook graded.  So nbformat, the editions and the grader are imported where they are
# used, and ``grade_submissions`` and ``GradingResult`` are looked up on first use (PEP 562).
_LAZY = {"GradingResult": "grading", "grade_submissions": "grading"}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


def _write_edition(make, out: str | os.PathLike, notebooks, checkers: Sequence[str]) -> list[Path]:
    import nbformat  # (see the note on imports above)

    from pegtutor.classroom._files import write_notebook, write_text
    from pegtutor.classroom.editions import course_notebooks

    points = {key: ex.points for key, ex in fresh_registry([str(c) for c in checkers]).items()}
    written = []
    paths = course_notebooks(notebooks)
    for path in paths:
        nb = nbformat.read(path, as_version=4)
        written.append(write_notebook(Path(out) / path.name, make(nb, path.name, points=points)))
    # the pages the notebooks link to (notation.md, references.md) sit beside them
    for page in sorted(paths[0].parent.glob("*.md")):
        written.append(write_text(Path(out) / page.name, page.read_text(encoding="utf-8")))
    return written


def write_student_edition(
    out: str | os.PathLike, notebooks: str | os.PathLike | None = None, checkers: Sequence[str] = ()
) -> list[Path]:
    """Write the student edition of every course notebook into folder ``out``; return the paths.

    The pages the notebooks link to (``notation.md``, ``references.md``) are copied beside
    them, so every link of the edition resolves in the folder a student opens.

    ``notebooks`` is the folder of self-study notebooks (default: the course's); ``checkers``
    are files with a teacher's own ``@exercise`` checkers.
    """
    from pegtutor.classroom.editions import student_edition

    return _write_edition(student_edition, out, notebooks, checkers)


def write_solutions_edition(
    out: str | os.PathLike, notebooks: str | os.PathLike | None = None, checkers: Sequence[str] = ()
) -> list[Path]:
    """Write the teacher's edition (every solution in its exercise cell) into folder ``out``."""
    from pegtutor.classroom.editions import solutions_edition

    return _write_edition(solutions_edition, out, notebooks, checkers)
