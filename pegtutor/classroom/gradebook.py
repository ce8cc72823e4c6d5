"""A grading run's results as a school's gradebook, and as feedback each student can read.

``python -m pegtutor classroom grade`` calls :func:`export` after scoring; ``python -m
pegtutor classroom export OUT`` calls it again later, once written answers are graded.  It
writes, into the grading run's folder ``OUT``:

- ``gradebook.csv``: one row per student, one column per notebook, and the total, for a
  learning platform's CSV gradebook import (Canvas: *Grades > Import*; Moodle: *Grades >
  Import > CSV file*).  Columns: ``Student`` and ``SIS Login ID`` (both the student's folder
  name, so name the submission folders by the platform's login id), ``Section`` (empty: the
  column of Canvas's own gradebook export, which its import reads), then one column per
  course notebook with the points earned (``01_mdps_and_bellman``, ...; a notebook not handed
  in earns 0), then ``Total``.  A notebook with a written answer still awaiting its grade is
  left **empty**, and so is the total: a platform import skips empty cells instead of
  recording an unfinished grade.  ``gradebook_points.csv`` lists each column's maximum.
- ``feedback/STUDENT/NOTEBOOK.html``: nbgrader's own feedback page of each graded notebook
  (``nbgrader generate_feedback``): the notebook with each graded cell's score and the
  grader's message under it.

Written answers (``kind="written"``) are graded by hand: in nbgrader's formgrader (on the
run's ``OUT/nbgrader`` course folder), or by typing the points into the row of
``grades.csv`` that says it awaits a grade.  :func:`export` takes the formgrader's grades
from nbgrader's gradebook, then the CSV's, and rewrites ``grades.csv`` and the files above.
Described in ``docs/teaching.md``; taught nowhere.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Sequence
from pathlib import Path

from pegtutor.classroom._files import write_text
from pegtutor.classroom.editions import grade_id_of

__all__ = ["ASSIGNMENT", "AWAITING", "GRADEBOOK_COLUMNS", "export", "written_rows"]

AWAITING = "awaiting a grade"
#: the name of the nbgrader assignment every grading run makes (one assignment: the course)
ASSIGNMENT = "pegtutor"
#: the columns of ``grades.csv``: one row per student, notebook and exercise
GRADE_COLUMNS = ("student", "notebook", "exercise", "points", "max_points", "feedback")
GRADEBOOK_COLUMNS = ("Student", "SIS Login ID", "Section")  # then the notebooks, then "Total"


def _manual_scores(root: Path, student: str, notebook: str) -> dict[str, float | None]:
    """``grade_id -> score`` of nbgrader's gradebook (``None``: still needs a manual grade)."""
    from nbgrader.api import Gradebook, MissingEntry

    db = root / "gradebook.db"
    if not db.is_file():
        return {}
    with Gradebook(f"sqlite:///{db.resolve()}", ASSIGNMENT) as gb:
        try:
            sub = gb.find_submission_notebook(notebook, ASSIGNMENT, student)
        except MissingEntry:
            return {}
        return {g.name: (None if g.needs_manual_grade else float(g.score or 0)) for g in sub.grades}


def written_rows(
    scores: dict[str, float | None],
    student: str,
    notebook: str,
    questions: Sequence,
    worth: dict[str, int],
    failed: str | None,
) -> list[dict]:
    """The ``grades.csv`` rows of a notebook's written questions (``questions``: WrittenCell).

    ``scores`` is nbgrader's ``grade_id -> score`` of the graded notebook (:func:`_manual_scores`
    of the submission's gradebook; None for an answer that needs the teacher).  An answer left
    as handed out scores 0 (nbgrader's rule for an unchanged answer cell); a written answer gets
    no points until the teacher grades it: its row says it awaits a grade.  ``failed``: the
    reason the notebook could not be graded (then every row is 0 with it).
    """
    scores = {} if failed else scores
    rows = []
    for w in questions:
        score = scores.get(w.grade_id, 0.0 if failed or w.grade_id not in scores else None)
        if failed:
            feedback = failed
        elif score is None:
            feedback = (
                f"{AWAITING}: a written answer, graded by hand (nbgrader's formgrader, or type "
                "the points here and run `python -m pegtutor classroom export`)"
            )
        else:
            feedback = "no answer" if score == 0 else "graded by hand"
        rows.append(
            {
                "student": student,
                "notebook": notebook,
                "exercise": w.key,
                "points": "" if score is None else _number(score),
                "max_points": worth[w.key],
                "feedback": feedback,
            }
        )
    return rows


def _number(value: float) -> int | float:
    return int(value) if float(value).is_integer() else round(float(value), 2)


def _read_rows(path: Path) -> list[dict]:
    try:
        with open(path, newline="") as fh:
            rows = list(csv.DictReader(fh))
    except (OSError, csv.Error) as err:
        raise ValueError(f"grades: cannot read {path} ({err})") from None
    need = {"student", "notebook", "exercise", "points", "max_points", "feedback"}
    if rows and not need <= set(rows[0]):
        raise ValueError(f"grades: {path} lacks the columns {sorted(need - set(rows[0]))}")
    return rows


def _points(row: dict, where: str) -> float | None:
    text = str(row["points"]).strip()
    if text == "":
        return None
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"grades: {where} has points {text!r}, not a number") from None
    if not 0 <= value <= float(row["max_points"]):
        raise ValueError(f"grades: {where} has points {value:g} outside 0..{row['max_points']}")
    return value


def _csv(rows: list[dict], columns: Sequence[str]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(columns), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def _record_hand_grades(root: Path, rows: list[dict]) -> None:
    """Write the points of graded written answers into nbgrader's gradebook (so the feedback
    pages show them); a grade the formgrader already holds is left as it is."""
    from nbgrader.api import Gradebook, MissingEntry

    db = root / "gradebook.db"
    hand = [r for r in rows if r["feedback"] == "graded by hand"]
    if not db.is_file() or not hand:
        return
    with Gradebook(f"sqlite:///{db.resolve()}", ASSIGNMENT) as gb:
        for r in hand:
            grade_id = grade_id_of(r["exercise"])
            try:
                grade = gb.find_grade(grade_id, r["notebook"], ASSIGNMENT, r["student"])
            except MissingEntry:
                continue
            if grade.manual_score is None:
                grade.manual_score = float(r["points"])
                grade.needs_manual_grade = False
        gb.db.commit()


def export(
    out: str | Path,
    notebooks: Sequence[str] | None = None,
    maxima: dict[str, float] | None = None,
    feedback_pages: Callable[[Path, Sequence[str]], list[Path]] | None = None,
) -> dict[str, Path]:
    """Write ``gradebook.csv``, ``gradebook_points.csv`` and the feedback pages of run ``out``.

    ``feedback_pages(out, students)`` writes the pages (nbgrader's, made by
    :func:`pegtutor.classroom.grading.export`, which is what the grader and the ``classroom
    export`` command call); None writes none.

    Reads ``out/grades.csv``; a written answer's row awaiting a grade takes the formgrader's
    grade if nbgrader's gradebook has one, else the points typed into the CSV.  Rewrites
    ``grades.csv`` with those points.  ``notebooks`` are the gradebook's columns (default:
    every notebook named in ``grades.csv``) and ``maxima`` their maximum points (default: from
    the rows).  Returns the paths written.
    """
    out = Path(out)
    rows = _read_rows(out / "grades.csv")
    if not rows:
        raise ValueError(f"grades: {out / 'grades.csv'} has no rows")
    root = out / "nbgrader"
    cache: dict[tuple[str, str], dict] = {}
    for i, row in enumerate(rows):
        where = f"row {i + 2} ({row['student']}, {row['exercise']})"
        if str(row["points"]).strip() == "" or row["feedback"].startswith(AWAITING):
            key = (row["student"], row["notebook"])
            if key not in cache:
                try:
                    cache[key] = _manual_scores(root, *key)
                except ImportError:  # nbgrader not installed: the CSV's points only
                    cache[key] = {}
            grade_id = grade_id_of(row["exercise"])
            manual = cache[key].get(grade_id)
            if manual is not None:
                row["points"] = _number(manual)
            if _points(row, where) is not None:
                row["feedback"] = "graded by hand"
        _points(row, where)  # every row's points must read
    columns = list(notebooks) if notebooks is not None else sorted({r["notebook"] for r in rows})
    students = sorted({r["student"] for r in rows})
    per: dict[tuple[str, str], list] = {}
    for r in rows:
        per.setdefault((r["student"], r["notebook"]), []).append(r)
    maxima = dict(maxima or {})
    for nb in columns:  # else from the rows of any student who handed the notebook in
        if nb not in maxima:
            handed = next((v for (_, n), v in per.items() if n == nb), [])
            maxima[nb] = sum(float(r["max_points"]) for r in handed)
    book = []
    for student in students:
        line: dict[str, object] = {"Student": student, "SIS Login ID": student, "Section": ""}
        total: float | None = 0.0
        for nb in columns:
            mine = per.get((student, nb), [])
            points = [_points(r, "") for r in mine]
            if any(p is None for p in points):
                line[nb], total = "", None
            else:
                value = sum(points)
                line[nb] = _number(value)
                total = None if total is None else total + value
        line["Total"] = "" if total is None else _number(total)
        book.append(line)
    header = [*GRADEBOOK_COLUMNS, *columns, "Total"]
    paths = {
        "grades": write_text(out / "grades.csv", _csv(rows, GRADE_COLUMNS)),
        "gradebook": write_text(out / "gradebook.csv", _csv(book, header)),
        "points": write_text(
            out / "gradebook_points.csv",
            _csv(
                [{"column": nb, "max_points": _number(maxima[nb])} for nb in columns]
                + [{"column": "Total", "max_points": _number(sum(maxima[nb] for nb in columns))}],
                ["column", "max_points"],
            ),
        ),
    }
    try:
        _record_hand_grades(root, rows)
        pages = feedback_pages(out, students) if feedback_pages else []
    except ImportError:
        pages = []
    if pages:
        paths["feedback"] = out / "feedback"
    return paths
