"""Grading a class's submissions with nbgrader: ``python -m pegtutor classroom grade``.

nbgrader (Jupyter's grading tool) does the grading proper:

1. ``generate_assignment`` reads the nbgrader source of every course notebook (the student
   edition whose graded cells hold the hidden grading code, see
   ``pegtutor.classroom.editions``) and records each graded cell in its gradebook;
2. ``autograde`` takes each student's notebooks, puts back every graded cell exactly as the
   source has it (hidden code included; cells a student deleted are re-added), executes the
   notebook in a fresh kernel with a time limit per cell (a cell that runs too long is
   interrupted and the rest of the notebook still runs), and scores each graded cell: its
   points if it ran without error, 0 if it raised.

What this module adds on top: the sources generated from the course's own notebooks, a time
limit for a whole notebook as well as for a cell (:class:`TimedExecute`), submissions taken
from one folder per student (self-study copies are accepted too: their exercise cells are
found by their first line), and the results as ``grades.csv`` (one row per exercise) and
``summary.csv`` (one row per student), with the feedback of every exercise.  Every file is
written atomically.  Taught nowhere; described in ``docs/teaching.md``.
"""

from __future__ import annotations

import csv
import io
import json
import logging
import math
import os
import re
import secrets
import shutil
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from queue import Empty

import nbformat

from pegtutor.classroom._files import write_notebook, write_text
from pegtutor.classroom.editions import (
    ExerciseCell,
    course_notebooks,
    find_exercises,
    find_written,
    nbgrader_source,
)
from pegtutor.classroom.gradebook import export, written_rows
from pegtutor.classroom.kernel import RESULT_PREFIX, fresh_registry

__all__ = ["GRADE_COLUMNS", "SUMMARY_COLUMNS", "GradingResult", "grade_submissions"]

ASSIGNMENT = "pegtutor"
GRADE_COLUMNS = ("student", "notebook", "exercise", "points", "max_points", "feedback")
SUMMARY_COLUMNS = ("student", "notebooks", "points", "max_points", "percent", "seconds")
STUDENT_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.@-]*$")


def hidden_code(ex: ExerciseCell, seed: int, points: int, checkers: Sequence[str]) -> str:
    """The grading code of one graded cell (hidden from students)."""
    return "\n".join(
        [
            "import importlib as _pegtutor_importlib",
            "import pegtutor.classroom.kernel as _pegtutor_kernel",
            "_pegtutor_points = _pegtutor_importlib.reload(_pegtutor_kernel).grade_cell(",
            f"    {ex.key!r}, {ex.name!r}, globals(), {int(seed)}, {int(points)}, "
            f"{[str(c) for c in checkers]!r}",
            ")",
        ]
    )


def _wait_in_slices(channel, step: float = 1.0) -> None:
    """Make ``channel.get_msg(timeout)`` (a kernel client's channel) wait in ``step`` slices.

    nbclient waits for a cell's reply in one poll of the whole cell timeout.  pyzmq's asyncio
    poller can miss the wake-up of a message that arrives just as it starts to wait (a ZeroMQ
    socket's file descriptor signals edges, not levels), and a fresh poll sees the message at
    once.  Graded under load, the reply to a cell that displays a widget was seen only when the
    300 s cell timeout ran out (no error: the reply was there all along), once per such cell;
    in slices, a missed wake-up costs at most ``step`` seconds.
    """
    get_msg = channel.get_msg

    async def sliced(timeout: float | None = None):
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            left = None if deadline is None else deadline - time.monotonic()
            try:
                return await get_msg(timeout=step if left is None else max(0.0, min(step, left)))
            except Empty:
                if left is not None and left <= step:
                    raise

    channel.get_msg = sliced


def _timed_execute_class():
    """nbgrader's ``Execute`` with a time limit for the whole notebook as well as each cell."""
    from typing import ClassVar

    from nbformat import NotebookNode
    from nbgrader.preprocessors import Execute
    from traitlets import Integer

    class TimedExecute(Execute):
        """Run cells until the notebook's budget is spent; the rest are marked as not run.

        Each cell may take ``timeout`` seconds (nbgrader interrupts it after that and goes on)
        and no longer than what is left of ``notebook_timeout``.  The kernel's replies are
        waited for in slices of a second (:func:`_wait_in_slices`).
        """

        notebook_timeout = Integer(600, help="seconds for the whole notebook").tag(config=True)
        measured: ClassVar[
            dict
        ] = {}  # notebook name -> seconds of the last run (read by the grader)

        def preprocess(self, nb, resources=None, km=None):
            self._started = time.monotonic()
            self._spent = False  # a cell was cut by the notebook's budget: run nothing more
            self._cell_timeout = self.timeout
            try:
                return super().preprocess(nb, resources, km=km)
            finally:
                name = (resources or {}).get("unique_key", "notebook")
                TimedExecute.measured[name] = round(time.monotonic() - self._started, 1)

        def preprocess_cell(self, cell, resources, index):
            # (here, not in async_start_new_kernel_client: nbclient's synchronous
            # start_new_kernel_client is bound to the base class's coroutine)
            if self.kc is not None and not getattr(self.kc, "_pegtutor_sliced", False):
                _wait_in_slices(self.kc.shell_channel)
                _wait_in_slices(self.kc.iopub_channel)
                self.kc._pegtutor_sliced = True
            left = self.notebook_timeout - (time.monotonic() - self._started)
            if cell.cell_type == "code" and (left <= 0 or self._spent):
                cell.outputs = [
                    NotebookNode(
                        output_type="error",
                        ename="NotebookTimeLimit",
                        evalue=f"not run: the notebook's time limit ({self.notebook_timeout} s) "
                        "was reached",
                        traceback=[],
                    )
                ]
                return cell, resources
            self.timeout = max(1, math.ceil(min(self._cell_timeout, left)))
            t0 = time.monotonic()
            try:
                return super().preprocess_cell(cell, resources, index)
            finally:
                if left < self._cell_timeout and time.monotonic() - t0 >= self.timeout:
                    self._spent = True  # interrupted at what was left of the budget

    return TimedExecute


def _config(root: Path, cell_timeout: int, notebook_timeout: int):
    from nbconvert.preprocessors import ClearMetadataPreprocessor
    from nbgrader.preprocessors import (
        AssignLatePenalties,
        CheckCellMetadata,
        IgnorePattern,
        LimitOutput,
        SaveAutoGrades,
    )
    from traitlets.config import Config

    timed = _timed_execute_class()
    c = Config()
    c.CourseDirectory.root = str(root)
    c.CourseDirectory.course_id = ASSIGNMENT
    c.CourseDirectory.db_url = f"sqlite:///{root / 'gradebook.db'}"
    # the sources already hold the stubs the students get: nbgrader's ClearSolutions would
    # record its own generic stub instead.  (nbgrader's release/ is not handed out: it also
    # clears every output, figures included; `classroom student` keeps them.)
    from nbgrader.converters import GenerateAssignment
    from nbgrader.preprocessors import ClearSolutions

    c.GenerateAssignment.preprocessors = [
        p
        for p in GenerateAssignment.class_traits()["preprocessors"].default()
        if p is not ClearSolutions
    ]
    c.OverwriteCells.add_missing_cells = True
    c.Execute.timeout = int(cell_timeout)
    c.Execute.interrupt_on_timeout = True
    # on a busy machine the last outputs of a cell can arrive late: wait for them, and do not
    # fail the whole notebook when they do not come (errors are recorded from the kernel's
    # reply anyway, so a failing graded cell still scores 0)
    c.Execute.iopub_timeout = 30
    c.Execute.raise_on_iopub_timeout = False
    c.TimedExecute.timeout = int(cell_timeout)
    c.TimedExecute.notebook_timeout = int(notebook_timeout)
    c.Autograde.autograde_preprocessors = [
        timed,
        IgnorePattern,
        ClearMetadataPreprocessor,
        LimitOutput,
        SaveAutoGrades,
        AssignLatePenalties,
        CheckCellMetadata,
    ]
    return c


def api_timed_class(api):
    """The :class:`TimedExecute` class the grader's configuration uses."""
    return api.config.Autograde.autograde_preprocessors[0]


def _api(config):
    from nbgrader.apps import NbGraderAPI

    # nbgrader runs the `alembic` command of its environment: find it when that environment's
    # python was started without activating it
    here = str(Path(sys.executable).parent)
    if shutil.which("alembic") is None and shutil.which("alembic", path=here):
        os.environ["PATH"] = here + os.pathsep + os.environ.get("PATH", "")

    logging.getLogger("traitlets").setLevel(logging.WARNING)
    return NbGraderAPI(config=config)


def _as_submission(nb: nbformat.NotebookNode, where: str) -> nbformat.NotebookNode:
    """Tag the exercise cells of a submitted notebook for nbgrader where the tags are missing.

    A student edition already carries them; a learner's copy of the self-study notebook does
    not, and nbgrader would not know where to put the graded cells back.
    """
    for ex in find_exercises(nb, where, strict=False):
        cell = nb.cells[ex.index]
        meta = cell.metadata.get("nbgrader")
        if not meta or meta.get("grade_id") != ex.answer_id:
            cell.metadata["nbgrader"] = {
                "grade": False,
                "grade_id": ex.answer_id,
                "locked": False,
                "schema_version": 3,
                "solution": True,
                "task": False,
            }
    return nb


@dataclass(frozen=True)
class GradingResult:
    """Where a grading run wrote its results, and its totals.

    Attributes
    ----------
    grades_csv, summary_csv : Path
        ``DIR/grades.csv`` (one row per student, notebook and exercise) and ``DIR/summary.csv``.
    rows : list of dict
        The rows of ``grades.csv``.
    seconds : dict
        Wall time of each student's grading, in seconds.
    seed : int
        The hidden seed the exercises were graded on.
    notebook_seconds : dict
        ``student -> notebook -> seconds`` the notebook's execution took (also in
        ``DIR/times.json``).
    """

    grades_csv: Path
    summary_csv: Path
    rows: list
    seconds: dict
    seed: int
    notebook_seconds: dict


def _feedback(cell: nbformat.NotebookNode) -> str:
    texts = []
    for out in cell.get("outputs", []):
        if out.output_type == "stream" and out.name == "stdout":
            for line in out.text.splitlines():
                if line.startswith(RESULT_PREFIX):
                    texts.append(line[len(RESULT_PREFIX) :].strip())
        elif out.output_type == "error":
            if out.ename == "NotGraded":
                texts.append(out.evalue)
            elif out.ename in ("CellTimeoutError", "KeyboardInterrupt"):
                texts.append("stopped: the cell ran past the time limit")
            elif out.ename == "NotebookTimeLimit":
                texts.append(out.evalue)
            else:
                texts.append(f"the graded cell raised {out.ename}: {out.evalue}"[:300])
    text = " ".join(dict.fromkeys(texts)) or "no output"  # nbgrader may record an error twice
    return re.sub(r"^\[[^\]]*\] \d+/\d+ ", "", text).replace("\n", " ")


def _csv_text(rows: list[dict], columns: Sequence[str]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(columns), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def grade_submissions(
    submissions: str | Path,
    out: str | Path,
    *,
    notebooks: str | Path | None = None,
    seed: int | None = None,
    cell_timeout: int = 300,
    notebook_timeout: int = 1200,
    checkers: Sequence[str | Path] = (),
) -> GradingResult:
    """Grade every student's notebooks in ``submissions`` and write ``out/grades.csv``.

    Parameters
    ----------
    submissions : path
        One folder per student (the folder's name is the student's id), holding any of the
        course's notebooks under their file names (``02_q_learning.ipynb``, ...).
    out : path
        Output folder: ``grades.csv``, ``summary.csv``, ``grading.json`` (seed and limits),
        ``times.json`` (seconds per notebook), ``logs/STUDENT.log`` (nbgrader's log) and
        ``nbgrader/`` (nbgrader's course folder: gradebook, and every graded notebook
        with its outputs under ``autograded/STUDENT/pegtutor/``).
    notebooks : path, optional
        The self-study notebooks the exercises come from (default: the course's).
    seed : int, optional
        The hidden seed of the test cases; drawn at random (and saved in ``grading.json``)
        when not given.
    cell_timeout, notebook_timeout : int
        Seconds a cell, and a whole notebook, may run.
    checkers : sequence of path
        Python files with ``@exercise`` checkers of a teacher's own exercises.

    Returns
    -------
    GradingResult
    """
    submissions, out = Path(submissions), Path(out)
    if not submissions.is_dir():
        raise ValueError(
            f"submissions must be a folder with one folder per student, got {submissions}"
        )
    students = sorted(p.name for p in submissions.iterdir() if p.is_dir())
    if not students:
        raise ValueError(f"submissions: {submissions} holds no student folders")
    bad = [s for s in students if not STUDENT_RE.match(s)]
    if bad:
        raise ValueError(f"submissions: student folder names must be plain ids, got {bad}")
    for name, value in (("cell_timeout", cell_timeout), ("notebook_timeout", notebook_timeout)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{name} must be a positive number of seconds, got {value!r}")
    checkers = [str(Path(c).resolve()) for c in checkers]
    for path in checkers:
        if not Path(path).is_file():
            raise ValueError(f"checkers: no such file {path}")
    if seed is None:
        seed = secrets.randbelow(2**31)
    exercises = fresh_registry(checkers)
    worth = {key: ex.points for key, ex in exercises.items()}
    root = out / "nbgrader"
    if root.exists():
        shutil.rmtree(root)
    source_dir = root / "source" / ASSIGNMENT
    layout: dict[str, list[ExerciseCell]] = {}
    questions: dict[str, list] = {}  # notebook -> its written questions (graded by hand)
    for path in course_notebooks(notebooks):
        nb = nbformat.read(path, as_version=4)
        questions[path.stem] = find_written(nb, path.name)
        found = find_exercises(nb, path.name)
        if not found:
            continue
        hidden = {ex.key: hidden_code(ex, seed, exercises[ex.key].points, checkers) for ex in found}
        write_notebook(source_dir / path.name, nbgrader_source(nb, hidden, path.name, worth))
        layout[path.stem] = found
    if not layout:
        raise ValueError("notebooks: none of them has an exercise")

    api = _api(_config(root.resolve(), cell_timeout, notebook_timeout))
    result = api.generate_assignment(ASSIGNMENT, force=True, create=True)
    if not result["success"]:
        raise RuntimeError(f"nbgrader generate_assignment failed:\n{result['log']}")
    write_text(
        out / "grading.json",
        json.dumps(
            {"seed": seed, "cell_timeout": cell_timeout, "notebook_timeout": notebook_timeout},
            indent=2,
        )
        + "\n",
    )

    rows, summary, seconds, notebook_seconds = [], [], {}, {}
    timed = api_timed_class(api)
    for student in students:
        handed_in = sorted(p for p in (submissions / student).glob("*.ipynb") if p.stem in layout)
        dest = root / "submitted" / student / ASSIGNMENT
        dest.mkdir(parents=True, exist_ok=True)
        for path in handed_in:
            nb = nbformat.read(path, as_version=4)
            try:
                nb = _as_submission(nb, f"{student}/{path.name}")
            except ValueError:
                pass  # a broken layout: nbgrader re-adds the graded cells where it can
            write_notebook(dest / path.name, nb)
        t0 = time.perf_counter()
        timed.measured.clear()
        failed = None
        if handed_in:
            result = api.autograde(ASSIGNMENT, student, force=True, create=True)
            write_text(out / "logs" / f"{student}.log", result.get("log") or "")
            if not result["success"]:  # one broken submission must not stop the class's run
                lines = [ln.strip() for ln in (result.get("log") or "").splitlines() if ln.strip()]
                errors = [ln for ln in lines if re.match(r"^[\w.]+(Error|Exception): ", ln)]
                why = (errors or lines or ["no log"])[-1]
                failed = f"nbgrader could not grade this submission ({why}; see logs/{student}.log)"
                failed = failed[:300]
        seconds[student] = round(time.perf_counter() - t0, 1)
        notebook_seconds[student] = dict(timed.measured)
        got = total = 0
        for path in handed_in:
            graded = root / "autograded" / student / ASSIGNMENT / path.name
            cells, scores = {}, {}
            if failed is None:
                nb = nbformat.read(graded, as_version=4)
                cells = {
                    c.metadata.get("nbgrader", {}).get("grade_id"): c
                    for c in nb.cells
                    if c.metadata.get("nbgrader", {}).get("grade")
                }
                scores = _scores(root, student, path.stem)
            for ex in layout[path.stem]:
                points, max_points = scores.get(ex.grade_id, (0, exercises[ex.key].points))
                cell = cells.get(ex.grade_id)
                if failed is not None:
                    feedback = failed
                elif cell is None:
                    feedback = "graded cell missing"
                else:
                    feedback = _feedback(cell)
                rows.append(
                    {
                        "student": student,
                        "notebook": path.stem,
                        "exercise": ex.key,
                        "points": points,
                        "max_points": max_points,
                        "feedback": feedback,
                    }
                )
                got += points
                total += max_points
            for row in written_rows(
                root, student, path.stem, questions[path.stem], worth, failed
            ):  # written answers: awaiting the teacher's grade, not 0
                rows.append(row)
                got += row["points"] or 0
                total += row["max_points"]
        summary.append(
            {
                "student": student,
                "notebooks": len(handed_in),
                "points": got,
                "max_points": total,
                "percent": round(100 * got / total, 1) if total else 0.0,
                "seconds": seconds[student],
            }
        )
    grades_csv = write_text(out / "grades.csv", _csv_text(rows, GRADE_COLUMNS))
    summary_csv = write_text(out / "summary.csv", _csv_text(summary, SUMMARY_COLUMNS))
    write_text(out / "times.json", json.dumps(notebook_seconds, indent=2, sort_keys=True) + "\n")
    maxima = {nb: sum(worth[e.key] for e in layout[nb] + questions[nb]) for nb in layout}
    export(out, list(layout), maxima)  # gradebook.csv and the feedback pages (gradebook.py)
    return GradingResult(grades_csv, summary_csv, rows, seconds, seed, notebook_seconds)


def _scores(root: Path, student: str, notebook: str) -> dict[str, tuple[int, int]]:
    """``grade_id -> (points, max_points)`` from nbgrader's gradebook."""
    from nbgrader.api import Gradebook

    with Gradebook(f"sqlite:///{root.resolve() / 'gradebook.db'}", ASSIGNMENT) as gb:
        sub = gb.find_submission_notebook(notebook, ASSIGNMENT, student)
        return {g.name: (round(g.score or 0), round(g.max_score)) for g in sub.grades}
