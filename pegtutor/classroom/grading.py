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
limit for a whole notebook as well as for a cell (``TimedExecute``, configured with the rest of
nbgrader's machinery in :mod:`pegtutor.classroom.autograder`), submissions taken
from one folder per student (self-study copies are accepted too: their exercise cells are
found by their first line), and the results as ``grades.csv`` (one row per exercise) and
``summary.csv`` (one row per student), with the feedback of every exercise.

One submission cannot break another's grading: each student is graded in a scratch course
folder with a scratch copy of the gradebook (:func:`grade_one`), and the class's gradebook,
graded notebooks and tables are written from the students' own results
(:class:`SubmissionResult`) once all are done.  A handed-in file is read without trusting it
(not JSON, another nbformat version, a symbolic link: a row with the reason); a notebook whose
kernel dies costs its own exercises (the student's other notebooks are graded again alone);
stored outputs are cut by bytes (:func:`cap_outputs`).  With bubblewrap every kernel runs in a
sandbox (``pegtutor.classroom.sandbox``); without it a warning says that student code runs
with the teacher's rights.  Every file is written atomically.  Taught nowhere; described in
``docs/teaching.md``.
"""

from __future__ import annotations

import json
import re
import secrets
import shutil
import tempfile
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import nbformat

from pegtutor.classroom._files import write_notebook, write_text
from pegtutor.classroom.autograder import (
    MAX_OUTPUT_BYTES,
    api_timed_class,
    cap_outputs,
    ignore_gradebook_autoflush_warning,
    make_api,
    make_config,
)
from pegtutor.classroom.editions import (
    ExerciseCell,
    course_notebooks,
    find_exercises,
    find_written,
    nbgrader_source,
)
from pegtutor.classroom.gradebook import (
    ASSIGNMENT,
    GRADE_COLUMNS,
    _csv,
    _manual_scores,
    written_rows,
)
from pegtutor.classroom.gradebook import export as write_gradebook
from pegtutor.classroom.kernel import RESULT_PREFIX, fresh_registry
from pegtutor.storage import atomic_write

__all__ = [
    "GRADE_COLUMNS",
    "MAX_OUTPUT_BYTES",
    "NO_SANDBOX",
    "SUMMARY_COLUMNS",
    "GradingResult",
    "SubmissionResult",
    "cap_outputs",
    "grade_one",
    "grade_submissions",
]

SUMMARY_COLUMNS = ("student", "notebooks", "points", "max_points", "percent", "seconds")
STUDENT_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.@-]*$")
MAX_NOTEBOOK_BYTES = 64 * 2**20  # a handed-in file larger than this is not read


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
class SubmissionResult:
    """What grading one student's submission gave, before it was merged into the class's.

    Attributes
    ----------
    student : str
        The student's id (the name of the submission's folder).
    rows : list of dict
        Its rows of ``grades.csv`` (``GRADE_COLUMNS``): one per exercise of each notebook
        handed in, with the points and the feedback sentence, or 0 points and the reason the
        notebook could not be graded; one row with an empty ``exercise`` for a file that is
        not graded at all (not a course notebook, or no notebook handed in).
    problems : dict
        ``file name -> reason`` for each file that could not be graded (empty if none).
    seconds : float
        Wall time of the student's grading.
    notebook_seconds : dict
        ``notebook -> seconds`` its execution took.
    graded : dict
        ``file name -> notebook``: each graded notebook with its outputs (outputs cut to
        ``MAX_OUTPUT_BYTES``).
    """

    student: str
    rows: list
    problems: dict
    seconds: float
    notebook_seconds: dict
    graded: dict = field(default_factory=dict, repr=False)

    @property
    def points(self) -> tuple[int, int]:
        """``(points earned, points possible)`` over its rows."""
        return (
            sum(int(r["points"] or 0) for r in self.rows),  # "": a written answer awaiting
            sum(int(r["max_points"]) for r in self.rows),
        )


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
    submissions : dict
        ``student -> SubmissionResult``: each submission's own result.
    sandbox : str
        How student code ran: ``"bubblewrap"``, or ``"none"`` (with the teacher's rights).
    """

    grades_csv: Path
    summary_csv: Path
    rows: list
    seconds: dict
    seed: int
    notebook_seconds: dict
    submissions: dict
    sandbox: str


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


NO_SANDBOX = (
    "no sandbox: bubblewrap (`bwrap`, Debian package `bubblewrap`) is not installed or cannot "
    "make a sandbox here, so the students' code runs with YOUR rights: it can read, change or "
    "delete your files and use the network. Install bubblewrap, or grade on a machine or "
    "account that holds nothing else (docs/teaching.md, 'Student code and your computer')."
)
SANDBOXES = ("auto", "bwrap", "none")


def _read_submission(path: Path) -> tuple[nbformat.NotebookNode | None, str | None]:
    """``(notebook, None)``, or ``(None, why it cannot be graded)``; never raises."""
    if path.is_symlink():
        return None, "is a symbolic link, not a notebook file"
    try:
        size = path.stat().st_size
        if size > MAX_NOTEBOOK_BYTES:
            return None, f"is {size} bytes, more than the {MAX_NOTEBOOK_BYTES} a notebook may be"
        raw = path.read_bytes()
    except OSError as err:
        return None, f"could not be read ({err.strerror or err})"
    if not raw.strip():
        return None, "is empty, not a notebook"
    try:
        data = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as err:
        return None, f"is not a notebook: not valid JSON ({str(err)[:120]})"
    if not isinstance(data, dict) or not ({"cells", "worksheets"} & set(data)):
        return None, "is JSON but not a notebook (no cells)"
    version = data.get("nbformat")
    if version not in (3, 4):
        return None, (
            f"is a notebook of nbformat version {version!r}; only versions 3 and 4 can be "
            "graded (open it in Jupyter and save it again)"
        )
    try:
        nb = nbformat.reads(raw.decode("utf-8"), as_version=4)
        nbformat.writes(nb)  # what the grader writes must be writable
    except Exception as err:  # a damaged notebook: any of nbformat's errors
        return None, f"is not a valid notebook ({type(err).__name__}: {str(err)[:160]})"
    return nb, None


def _row(student, notebook, exercise, points, max_points, feedback) -> dict:
    values = (student, notebook, exercise, points, max_points, feedback)
    return dict(zip(GRADE_COLUMNS, values, strict=True))


def _failure_reason(log: str, student: str) -> str:
    lines = [ln.strip() for ln in (log or "").splitlines() if ln.strip()]
    if any("DeadKernelError" in ln or "Kernel died" in ln for ln in lines):
        why = "its kernel died (a cell called os._exit, ran out of memory or killed the kernel)"
    elif any("UnresponsiveKernelError" in ln or "became unresponsive" in ln for ln in lines):
        why = "its kernel stopped answering and could not be interrupted"
    else:
        errors = [ln for ln in lines if re.match(r"^[\w.]+(Error|Exception): ", ln)]
        why = (errors or lines or ["no log"])[-1]
    return f"nbgrader could not grade this notebook: {why} (see logs/{student}.log)"[:300]


def _autograde(
    template: dict,
    student: str,
    notebooks: dict[str, nbformat.NotebookNode],
    settings: dict,
) -> tuple[dict, str]:
    """Grade ``notebooks`` (``file name -> notebook``) of ``student`` in a scratch course.

    The scratch course is a fresh folder with a copy of the sources and of the gradebook as
    ``generate_assignment`` left them, so nothing the submission does reaches another
    student's grading; it is deleted afterwards.  Returns ``(graded, log)``: ``graded`` maps a
    notebook's stem to ``(scores, cells, seconds, autograded notebook, manual)`` (``scores``:
    ``grade_id -> (points, max)``; ``cells``: ``grade_id -> graded cell``; ``manual``: the
    written answers' ``grade_id -> score``, None while one awaits the teacher), or to the
    reason it could not be graded (a string).
    """
    scratch = Path(tempfile.mkdtemp(prefix="pegtutor-grading-"))
    try:
        shutil.copytree(template["source"], scratch / "source")
        (scratch / "gradebook.db").write_bytes(template["gradebook"])
        dest = scratch / "submitted" / student / ASSIGNMENT
        for name, nb in notebooks.items():
            write_notebook(dest / name, nb)
        sandbox = None
        if settings["bwrap"] is not None:
            from pegtutor.classroom.sandbox import Sandbox, _fresh_uid, make_socket_dir

            uid = _fresh_uid()
            sandbox = Sandbox(
                settings["bwrap"],
                make_socket_dir(scratch, uid),
                hide=tuple(settings["hide"]),
                uid=uid,
                show=tuple(settings["show"]),
            )
        config = make_config(
            scratch.resolve(),
            settings["cell_timeout"],
            settings["notebook_timeout"],
            sandbox=sandbox,
        )
        api = make_api(config)
        timed = api_timed_class(api)
        with warnings.catch_warnings():
            ignore_gradebook_autoflush_warning()
            result = api.autograde(ASSIGNMENT, student, force=True, create=True)
        log = result.get("log") or ""
        if not result["success"]:
            return {Path(name).stem: _failure_reason(log, student) for name in notebooks}, log
        graded = {}
        for name in notebooks:
            path = scratch / "autograded" / student / ASSIGNMENT / name
            try:
                nb = nbformat.read(path, as_version=4)
                scores = _scores(scratch, student, path.stem)
            except Exception as err:  # the submission damaged its own scratch copy
                graded[path.stem] = f"its graded copy could not be read back ({err})"[:300]
                continue
            cells = {
                c.metadata.get("nbgrader", {}).get("grade_id"): c
                for c in nb.cells
                if c.metadata.get("nbgrader", {}).get("grade")
            }
            seconds = timed.measured.get(path.stem, timed.measured.get(name))
            manual = _manual_scores(scratch, student, path.stem)  # written answers
            graded[path.stem] = (scores, cells, seconds, nb, manual)
        return graded, log
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def grade_one(
    student: str,
    folder: Path,
    layout: dict[str, list[ExerciseCell]],
    worth: dict[str, int],
    template: dict,
    settings: dict,
    out: Path,
    questions: dict[str, list] | None = None,
) -> SubmissionResult:
    """Grade one student's folder on its own (:func:`_autograde`) and return its result.

    A file that cannot be graded (not JSON, not a notebook, another nbformat version), a
    notebook whose kernel dies, or a folder with no notebook costs that file's exercises (0
    points, the reason as feedback), never another notebook's or student's.  When grading the
    whole submission fails, each notebook is graded again on its own.  The graded notebooks
    are kept in the result (``graded``); the log goes to ``out/logs/STUDENT.log``.
    ``questions``: each notebook's written questions (their rows await the teacher's grade).
    """
    questions = questions or {}
    t0 = time.perf_counter()
    rows, problems, ready = [], {}, {}
    handed = sorted(p for p in folder.iterdir() if p.suffix == ".ipynb")
    for path in handed:
        if path.stem not in layout:
            problems[path.name] = "is not a notebook of the course with exercises: not graded"
            continue
        nb, why = _read_submission(path)
        if why is None:
            try:
                nb = _as_submission(nb, f"{student}/{path.name}")
            except ValueError:
                pass  # a broken layout: nbgrader re-adds the graded cells where it can
            ready[path.name] = nb
        else:
            problems[path.name] = why
    graded, logs = {}, []
    if ready:
        graded, log = _autograde(template, student, ready, settings)
        logs.append(log)
        failed = [n for n in ready if isinstance(graded.get(Path(n).stem), str)]
        if len(ready) > 1 and failed:  # find which notebook it was: each one alone
            for name in failed:
                alone, log = _autograde(template, student, {name: ready[name]}, settings)
                logs.append(f"---- {name} graded alone\n{log}")
                graded.update(alone)
    write_text(out / "logs" / f"{student}.log", "\n".join(logs))
    notebook_seconds, kept = {}, {}
    for path in handed:
        if path.stem not in layout:
            continue
        outcome = graded.get(path.stem, problems.get(path.name))
        if isinstance(outcome, str):
            problems.setdefault(path.name, outcome)
            reason = outcome if outcome.startswith("nbgrader") else f"{path.name} {outcome}"
            rows += [
                _row(student, path.stem, ex.key, 0, worth[ex.key], reason)
                for ex in layout[path.stem]
            ]
            rows += written_rows(
                {}, student, path.stem, questions.get(path.stem, []), worth, reason
            )
            continue
        scores, cells, seconds, nb, manual = outcome
        if seconds is not None:
            notebook_seconds[path.stem] = seconds
        kept[path.name] = nb
        for ex in layout[path.stem]:
            points, max_points = scores.get(ex.grade_id, (0, worth[ex.key]))
            cell = cells.get(ex.grade_id)
            feedback = "graded cell missing" if cell is None else _feedback(cell)
            rows.append(_row(student, path.stem, ex.key, points, max_points, feedback))
        # written answers: awaiting the teacher's grade, not 0
        rows += written_rows(manual, student, path.stem, questions.get(path.stem, []), worth, None)
    for name, why in problems.items():
        if Path(name).stem not in layout:
            rows.append(_row(student, Path(name).stem, "", 0, 0, f"{name} {why}"))
    if not handed:
        why = "no notebook handed in (the folder holds no .ipynb file)"
        problems[""] = why
        rows.append(_row(student, "", "", 0, 0, why))
    return SubmissionResult(
        student, rows, problems, round(time.perf_counter() - t0, 1), notebook_seconds, kept
    )


def _merge(
    root: Path,
    result: SubmissionResult,
    layout: dict[str, list[ExerciseCell]],
    questions: dict[str, list] | None = None,
) -> None:
    """Record one finished submission in the class's course folder ``root``: its points in
    the gradebook, its graded notebooks under ``autograded/STUDENT/``.  A written answer
    (``questions``) awaiting a grade is left for the teacher (nbgrader's formgrader lists it);
    one left as handed out scores 0, as nbgrader's own autograde scores it."""
    for name, nb in result.graded.items():
        write_notebook(root / "autograded" / result.student / ASSIGNMENT / name, nb)
    from nbgrader.api import Gradebook

    scored = {(r["notebook"], r["exercise"]): r["points"] for r in result.rows if r["exercise"]}
    cells = [(nb, ex) for nb, exs in layout.items() for ex in exs]
    cells += [(nb, w) for nb, ws in (questions or {}).items() for w in ws]
    with Gradebook(f"sqlite:///{root.resolve() / 'gradebook.db'}", ASSIGNMENT) as gb:
        gb.update_or_create_student(result.student)
        with warnings.catch_warnings():
            ignore_gradebook_autoflush_warning()
            gb.add_submission(ASSIGNMENT, result.student)
        for notebook, cell in cells:
            if (notebook, cell.key) not in scored:
                continue
            grade = gb.find_grade(cell.grade_id, notebook, ASSIGNMENT, result.student)
            points = scored[(notebook, cell.key)]
            if points == "":  # a written answer: the teacher's to grade
                grade.needs_manual_grade = True
            else:
                grade.auto_score = float(points)
                grade.needs_manual_grade = False
        gb.db.commit()


def grade_submissions(
    submissions: str | Path,
    out: str | Path,
    *,
    notebooks: str | Path | None = None,
    seed: int | None = None,
    cell_timeout: int = 300,
    notebook_timeout: int = 1200,
    checkers: Sequence[str | Path] = (),
    sandbox: str = "auto",
) -> GradingResult:
    """Grade every student's notebooks in ``submissions`` and write ``out/grades.csv``.

    Each student is graded on their own (:func:`grade_one`): in a scratch copy of the course
    with a scratch gradebook, merged into the class's gradebook once that student is done,
    and, with bubblewrap, with every kernel in a sandbox (``pegtutor.classroom.sandbox``).

    Parameters
    ----------
    submissions : path
        One folder per student (the folder's name is the student's id), holding any of the
        course's notebooks under their file names (``02_q_learning.ipynb``, ...).
    out : path
        Output folder: ``grades.csv``, ``summary.csv``, ``grading.json`` (seed, limits and
        sandbox), ``times.json`` (seconds per notebook), ``logs/STUDENT.log`` (nbgrader's log)
        and ``nbgrader/`` (nbgrader's course folder: the class's gradebook, and every graded
        notebook with its outputs under ``autograded/STUDENT/pegtutor/``).
    notebooks : path, optional
        The self-study notebooks the exercises come from (default: the course's).
    seed : int, optional
        The hidden seed of the test cases; drawn at random (and saved in ``grading.json``)
        when not given.
    cell_timeout, notebook_timeout : int
        Seconds a cell, and a whole notebook, may run.
    checkers : sequence of path
        Python files with ``@exercise`` checkers of a teacher's own exercises.
    sandbox : {"auto", "bwrap", "none"}
        ``"bwrap"``: every kernel in a bubblewrap sandbox (``ValueError`` if bubblewrap cannot
        make one here); ``"none"``: no sandbox; ``"auto"`` (default): bubblewrap when it
        works.  Without a sandbox a ``UserWarning`` (:data:`NO_SANDBOX`) says that student
        code runs with the teacher's rights.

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
    if sandbox not in SANDBOXES:
        raise ValueError(f"sandbox must be one of {SANDBOXES}, got {sandbox!r}")
    checkers = [str(Path(c).resolve()) for c in checkers]
    for path in checkers:
        if not Path(path).is_file():
            raise ValueError(f"checkers: no such file {path}")
    from pegtutor.classroom.sandbox import find_bwrap

    bwrap = None if sandbox == "none" else find_bwrap()
    if sandbox == "bwrap" and bwrap is None:
        raise ValueError(
            "sandbox='bwrap' but bubblewrap cannot make a sandbox here: install it "
            "(`apt-get install bubblewrap`; it needs `prlimit` too) or choose sandbox='none'"
        )
    if bwrap is None:
        warnings.warn(NO_SANDBOX, UserWarning, stacklevel=2)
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

    api = make_api(make_config(root.resolve(), cell_timeout, notebook_timeout))
    result = api.generate_assignment(ASSIGNMENT, force=True, create=True)
    if not result["success"]:
        raise RuntimeError(f"nbgrader generate_assignment failed:\n{result['log']}")
    template = {"source": root / "source", "gradebook": (root / "gradebook.db").read_bytes()}
    used = "bubblewrap" if bwrap else "none"
    write_text(
        out / "grading.json",
        json.dumps(
            {
                "seed": seed,
                "cell_timeout": cell_timeout,
                "notebook_timeout": notebook_timeout,
                "sandbox": used,
            },
            indent=2,
        )
        + "\n",
    )
    settings = {
        "bwrap": bwrap,
        "cell_timeout": cell_timeout,
        "notebook_timeout": notebook_timeout,
        # what a sandboxed kernel must not see: every grading output and every submission
        "hide": [str(out.resolve()), str(submissions.resolve())],
        "show": checkers,  # ... but the teacher's checkers, wherever they are
    }
    results = {
        student: grade_one(
            student, submissions / student, layout, worth, template, settings, out, questions
        )
        for student in students
    }
    # the class's gradebook is written once every submission is done, from the gradebook
    # generate_assignment left: nothing a submission did to this folder while it ran stays
    shutil.rmtree(root / "autograded", ignore_errors=True)
    atomic_write(root / "gradebook.db", template["gradebook"])
    for result in results.values():
        _merge(root, result, layout, questions)
    rows = [row for r in results.values() for row in r.rows]
    summary = []
    for student, r in results.items():
        got, total = r.points
        summary.append(
            {
                "student": student,
                "notebooks": len({row["notebook"] for row in r.rows if row["exercise"]}),
                "points": got,
                "max_points": total,
                "percent": round(100 * got / total, 1) if total else 0.0,
                "seconds": r.seconds,
            }
        )
    notebook_seconds = {s: r.notebook_seconds for s, r in results.items()}
    grades_csv = write_text(out / "grades.csv", _csv(rows, GRADE_COLUMNS))
    summary_csv = write_text(out / "summary.csv", _csv(summary, SUMMARY_COLUMNS))
    write_text(out / "times.json", json.dumps(notebook_seconds, indent=2, sort_keys=True) + "\n")
    maxima = {nb: sum(worth[e.key] for e in layout[nb] + questions[nb]) for nb in layout}
    export(out, list(layout), maxima)  # gradebook.csv and the feedback pages (gradebook.py)
    return GradingResult(
        grades_csv,
        summary_csv,
        rows,
        {s: r.seconds for s, r in results.items()},
        seed,
        notebook_seconds,
        results,
        used,
    )


def _feedback_html(out: Path, students: Sequence[str]) -> list[Path]:
    """nbgrader's feedback pages, copied to ``out/feedback/STUDENT/NOTEBOOK.html``."""
    root = (out / "nbgrader").resolve()
    if not (root / "autograded").is_dir():
        return []
    api = make_api(make_config(root, 300, 1200))
    written = []
    for student in students:
        if not (root / "autograded" / student / ASSIGNMENT).is_dir():
            continue
        try:  # a page that cannot be made must not lose the grades already written
            api.generate_feedback(ASSIGNMENT, student, force=True)
        except Exception:  # (nbgrader reports its own failures in the log it returns)
            continue
        for page in sorted((root / "feedback" / student / ASSIGNMENT).glob("*.html")):
            dest = out / "feedback" / student / page.name
            dest.parent.mkdir(parents=True, exist_ok=True)
            tmp = dest.with_name(dest.name + ".tmp")
            shutil.copyfile(page, tmp)
            tmp.replace(dest)
            written.append(dest)
    return written


def export(
    out: str | Path,
    notebooks: Sequence[str] | None = None,
    maxima: dict[str, float] | None = None,
) -> dict[str, Path]:
    """:func:`pegtutor.classroom.gradebook.export` with nbgrader's feedback pages: what a
    grading run ends with and what ``python -m pegtutor classroom export DIR`` runs again after
    hand grading."""
    return write_gradebook(out, notebooks, maxima, feedback_pages=_feedback_html)


def _scores(root: Path, student: str, notebook: str) -> dict[str, tuple[int, int]]:
    """``grade_id -> (points, max_points)`` from nbgrader's gradebook."""
    from nbgrader.api import Gradebook

    with Gradebook(f"sqlite:///{root.resolve() / 'gradebook.db'}", ASSIGNMENT) as gb:
        sub = gb.find_submission_notebook(notebook, ASSIGNMENT, student)
        return {g.name: (round(g.score or 0), round(g.max_score)) for g in sub.grades}
