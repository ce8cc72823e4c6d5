"""The three editions of a course notebook: self-study, student, and the teacher's.

- The **self-study** notebook (``notebooks/``) has every solution folded in a Markdown cell
  under its exercise.
- The **student** edition has the folded solutions removed, the exercise cells left as the
  learner gets them (``answer = None`` or a stub that raises ``NotImplementedError``) with their
  outputs cleared, and after each exercise a locked *graded cell* where the grader scores the
  answer.  Everything else (text, figures, the static pictures of the widgets) is kept.
- The **solutions** edition is the student edition with each solution in its exercise cell:
  the teacher's answer key, and what a perfect submission looks like.

The grader (``pegtutor.classroom.grading``) builds a fourth, the **nbgrader source**: the
student edition whose graded cells also hold the hidden grading code (between
``### BEGIN HIDDEN TESTS`` and ``### END HIDDEN TESTS``), which nbgrader strips from what
students see and puts back when it grades.

The layout the parser relies on is the one every exercise follows (see
``pegtutor.exercises``): a code cell whose first line is ``# Exercise NN.k: ...`` (or
``# Exercise NN.k (build it): ...``, or ``(assemble it)`` for a whole algorithm), the question in comment lines, the learner's lines, and
a last line ``check("NN.key", name)``; then a Markdown cell
``<details><summary>Solution</summary>`` holding exactly one ``python`` block that replaces
the learner's lines.  Used by ``python -m pegtutor classroom``; described in
``docs/teaching.md``.
"""

from __future__ import annotations

import ast
import copy
import re
from dataclasses import dataclass
from pathlib import Path

import nbformat

__all__ = [
    "ExerciseCell",
    "WrittenCell",
    "course_notebooks",
    "find_exercises",
    "find_written",
    "grade_cell_source",
    "nbgrader_source",
    "solution_lines",
    "solutions_edition",
    "student_edition",
]

EXERCISE_RE = re.compile(
    r"^# Exercise (?P<number>\d\d\.\d+)(?P<build> \((?:build|assemble) it\))?:"
)
CHECK_RE = re.compile(r"^check\(\s*\"(?P<key>\d\d\.[^\"]+)\"\s*,\s*(?P<name>[A-Za-z_]\w*)\s*\)\s*$")
SOLUTION_START = "<details><summary>Solution</summary>"
FENCE_RE = re.compile(r"^```python[ \t]*\n(?P<code>.*?)\n?^```[ \t]*$", re.M | re.S)
WRITTEN_RE = re.compile(
    r"^\*\*Written question (?P<number>\d\d\.\d+)\*\* \(`(?P<key>\d\d\.[A-Za-z0-9_-]+)`\)"
)
ANSWER_START = "*Your answer:*"
HIDDEN_BEGIN = "### BEGIN HIDDEN TESTS"
HIDDEN_END = "### END HIDDEN TESTS"
NBGRADER_SCHEMA = 3
TEACHER_NOTE = (
    "> **Teacher's edition.** Every exercise cell holds its solution; graded, this notebook "
    "scores full marks. Do not hand it out."
)
CLASS_NOTE = (
    "> **Class edition.** This copy of the notebook has no solutions. `check` still tells you "
    "whether an answer is right; after each exercise a locked *graded cell* is where your "
    "teacher's grader scores it, on cases you have not seen. Keep the exercise's variable or "
    "function name, and hand in this file under its own name."
)


def grade_id_of(key: str) -> str:
    """nbgrader's grade id of exercise ``key``: ``"ex"`` and the key, every character other
    than a letter, a digit or ``-`` made ``_`` (``02.q-update`` -> ``ex02_q-update``)."""
    return "ex" + re.sub(r"[^A-Za-z0-9-]", "_", key)


@dataclass(frozen=True)
class ExerciseCell:
    """One exercise as it sits in a notebook.

    Attributes
    ----------
    index : int
        Position of the exercise's code cell in the notebook.
    solution_index : int or None
        Position of its folded solution (Markdown), ``None`` where it has been removed.
    number : str
        ``"NN.k"`` as printed in the first line.
    key : str
        The registry key in the ``check`` line, ``"NN.name"``.
    name : str
        The variable or function the ``check`` line hands over (``answer``, ``q_update``).
    build_it : bool
        Whether the first line says ``(build it)``.
    prompt : str
        The leading comment lines (the question).
    learner : str
        The lines between the question and the ``check`` line.
    check_line : str
        The last line, ``check("NN.key", name)``.
    solution : str or None
        The code of the folded solution, which replaces ``learner``.
    """

    index: int
    solution_index: int | None
    number: str
    key: str
    name: str
    build_it: bool
    prompt: str
    learner: str
    check_line: str
    solution: str | None

    @property
    def answer_id(self) -> str:
        """nbgrader's id of the exercise cell (the learner's answer)."""
        return self.grade_id + "-answer"

    @property
    def grade_id(self) -> str:
        """nbgrader's id of the graded cell that follows the exercise (``02.update`` ->
        ``ex02_update``: nbgrader's ids are letters, digits, ``_`` and ``-``)."""
        return grade_id_of(self.key)


def _split_exercise(source: str) -> tuple[str, str, str]:
    lines = source.rstrip("\n").split("\n")
    n_prompt = 0
    while n_prompt < len(lines) - 1 and lines[n_prompt].lstrip().startswith("#"):
        n_prompt += 1
    prompt = "\n".join(lines[:n_prompt])
    learner = "\n".join(lines[n_prompt:-1]).strip("\n")
    return prompt, learner, lines[-1]


def _solution_code(source: str, where: str) -> str:
    blocks = FENCE_RE.findall(source)
    if len(blocks) != 1:
        raise ValueError(
            f"{where}: the solution must hold exactly one ```python block, found {len(blocks)}"
        )
    return blocks[0].strip("\n")


def find_exercises(
    nb: nbformat.NotebookNode, where: str = "notebook", strict: bool = True
) -> list[ExerciseCell]:
    """Every exercise of ``nb`` in order, with its parts; ``ValueError`` if the layout is broken.

    Parameters
    ----------
    nb : nbformat.NotebookNode
        A notebook in any of the editions.
    where : str
        How to name the notebook in error messages.
    strict : bool
        Raise on an exercise cell whose last line is not its ``check``; with ``False`` such
        cells are left out (a submission may have edited them).

    Returns
    -------
    list of ExerciseCell
        ``solution`` is ``None`` when the folded solution cell is absent (student edition).
    """
    found = []
    for i, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        first = cell.source.split("\n", 1)[0]
        match = EXERCISE_RE.match(first)
        if not match:
            continue
        prompt, learner, last = _split_exercise(cell.source)
        check = CHECK_RE.match(last.strip())
        if not check and not strict:
            continue
        if not check:
            raise ValueError(
                f"{where}, cell {i} (exercise {match['number']}): the last line must be "
                f'check("NN.key", name), got {last!r}'
            )
        solution, solution_index = None, None
        nxt = nb.cells[i + 1] if i + 1 < len(nb.cells) else None
        if (
            nxt is not None
            and nxt.cell_type == "markdown"
            and nxt.source.startswith(SOLUTION_START)
        ):
            solution = _solution_code(nxt.source, f"{where}, cell {i + 1}")
            solution_index = i + 1
        found.append(
            ExerciseCell(
                index=i,
                solution_index=solution_index,
                number=match["number"],
                key=check["key"],
                name=check["name"],
                build_it=bool(match["build"]),
                prompt=prompt,
                learner=learner,
                check_line=last.strip(),
                solution=solution,
            )
        )
    keys = [ex.key for ex in found]
    if len({ex.grade_id for ex in found}) != len(keys):
        raise ValueError(f"{where}: an exercise key is used twice: {keys}")
    return found


@dataclass(frozen=True)
class WrittenCell:
    """One written question as it sits in a notebook.

    A Markdown cell whose first line reads ``**Written question NN.k** (`NN.key`) ...``
    (the question), followed by a Markdown cell that starts ``*Your answer:*`` (the learner's
    answer, an nbgrader manually graded cell in the classroom edition).
    """

    index: int
    answer_index: int
    number: str
    key: str

    @property
    def grade_id(self) -> str:
        """nbgrader's id of the answer cell (``04.why-shaping`` -> ``ex04_why-shaping``)."""
        return grade_id_of(self.key)


def find_written(nb: nbformat.NotebookNode, where: str = "notebook") -> list[WrittenCell]:
    """Every written question of ``nb``; ``ValueError`` if one has no answer cell after it."""
    found = []
    for i, cell in enumerate(nb.cells):
        match = WRITTEN_RE.match(cell.source) if cell.cell_type == "markdown" else None
        if not match:
            continue
        nxt = nb.cells[i + 1] if i + 1 < len(nb.cells) else None
        if nxt is None or nxt.cell_type != "markdown" or not nxt.source.startswith(ANSWER_START):
            raise ValueError(
                f"{where}, cell {i} (written question {match['number']}): the next cell must "
                f"be a Markdown cell starting {ANSWER_START!r}"
            )
        found.append(WrittenCell(i, i + 1, match["number"], match["key"]))
    return found


def rubric_source(key: str, points: int, rubric: str) -> str:
    """The teacher's rubric cell of written question ``key``."""
    unit = "point" if points == 1 else "points"
    return f"> **Rubric of `{key}`** ({points} {unit}, graded by hand). {rubric}"


def _points(key: str, points: dict[str, int] | None) -> int:
    if points is None:
        from pegtutor.exercises import registry

        points = {k: ex.points for k, ex in registry().items()}
    if key not in points:
        raise ValueError(
            f"exercise {key!r} is in a notebook but not in pegtutor.exercises.registry()"
        )
    return points[key]


def grade_cell_source(ex: ExerciseCell, points: int, hidden: str | None = None) -> str:
    """The source of the graded cell after exercise ``ex``; ``hidden`` is the grading code."""
    unit = "point" if points == 1 else "points"
    lines = [
        f"# Graded cell of exercise {ex.number} ({points} {unit}): the grader scores your "
        f"`{ex.name}`",
        "# here, on cases you have not seen. It is locked: leave it as it is.",
    ]
    if hidden is not None:
        lines += [HIDDEN_BEGIN, hidden.rstrip("\n"), HIDDEN_END]
    return "\n".join(lines)


def _nbgrader_meta(grade_id: str, *, solution: bool, grade: bool, locked: bool, points: int = 0):
    meta = {
        "grade": grade,
        "grade_id": grade_id,
        "locked": locked,
        "schema_version": NBGRADER_SCHEMA,
        "solution": solution,
        "task": False,
    }
    if grade:
        meta["points"] = points
    return meta


def _clear(cell: nbformat.NotebookNode) -> None:
    cell.outputs = []
    cell.execution_count = None


def student_edition(
    nb: nbformat.NotebookNode,
    where: str = "notebook",
    hidden: dict[str, str] | None = None,
    points: dict[str, int] | None = None,
) -> nbformat.NotebookNode:
    """The student edition of a self-study notebook (a new notebook; ``nb`` is not changed).

    Folded solutions are removed; exercise cells keep the learner's lines (``answer = None``,
    or the stub of a "build it" function) and lose their outputs; a locked graded cell is
    inserted after each, and a short note on the class edition after the header.  ``hidden`` (key -> code) puts the grader's hidden code into the
    graded cells: that is the nbgrader source, see :func:`nbgrader_source`.  ``points`` (key ->
    points) defaults to the registry's.
    """
    exercises = find_exercises(nb, where)
    out = copy.deepcopy(nb)
    by_index = {ex.index: ex for ex in exercises}
    drop = {ex.solution_index for ex in exercises if ex.solution_index is not None}
    cells = []
    for i, cell in enumerate(out.cells):
        if i in drop:
            continue
        if i not in by_index:
            cells.append(cell)
            continue
        ex = by_index[i]
        worth = _points(ex.key, points)
        _clear(cell)
        cell.metadata["nbgrader"] = _nbgrader_meta(
            ex.answer_id, solution=True, grade=False, locked=False
        )
        cells.append(cell)
        graded = nbformat.v4.new_code_cell(
            grade_cell_source(ex, worth, None if hidden is None else hidden[ex.key])
        )
        graded["id"] = "graded-" + ex.grade_id
        graded.metadata["nbgrader"] = _nbgrader_meta(
            ex.grade_id, solution=False, grade=True, locked=True, points=worth
        )
        graded.metadata["editable"] = False
        graded.metadata["deletable"] = False
        cells.append(graded)
    for w in find_written(out, where):
        answer = out.cells[w.answer_index]
        answer.metadata["nbgrader"] = _nbgrader_meta(
            w.grade_id, solution=True, grade=True, locked=False, points=_points(w.key, points)
        )
    note = nbformat.v4.new_markdown_cell(CLASS_NOTE)
    note.metadata["pegtutor"] = {"class_note": True}
    if "id" in out.cells[0]:
        note["id"] = "pegtutor-class-note"
    out.cells = [*cells[:1], note, *cells[1:]]
    return out


def _with_solution(ex: ExerciseCell, solution: str) -> str:
    """The learner's lines with ``solution`` in place of the stub.

    The solution replaces the stub's function definitions and the placeholder
    ``name = None``; other top-level statements of the learner's lines (setting up data the
    question refers to, such as a dataset collected in the cell) are kept, before or after the
    solution as they were, unless the solution repeats them.
    """
    try:
        tree = ast.parse(ex.learner)
    except SyntaxError:
        return solution
    before, after, seen = [], [], False
    for node in tree.body:
        text = ast.get_source_segment(ex.learner, node) or ""
        placeholder = (
            isinstance(node, ast.Assign)
            and len(node.targets) == 1
            and isinstance(node.targets[0], ast.Name)
            and node.targets[0].id == ex.name
            and isinstance(node.value, ast.Constant)
            and node.value.value is None
        )
        if placeholder:
            seen = True
        elif not isinstance(node, ast.FunctionDef | ast.ClassDef) and text not in solution:
            (after if seen else before).append(text)
    return "\n".join([*before, solution, *after])


def solutions_edition(
    nb: nbformat.NotebookNode, where: str = "notebook", points: dict[str, int] | None = None
) -> nbformat.NotebookNode:
    """The teacher's edition: the student edition with every solution in its exercise cell.

    ``nb`` is a self-study notebook (it holds the folded solutions).  Graded as a submission,
    this edition scores full marks.
    """
    exercises = find_exercises(nb, where)
    missing = [ex.key for ex in exercises if ex.solution is None]
    if missing:
        raise ValueError(f"{where}: exercises without a folded solution: {missing}")
    solutions = {ex.key: ex for ex in exercises}
    out = student_edition(nb, where, points=points)
    for cell in out.cells:
        if cell.metadata.get("pegtutor", {}).get("class_note"):
            cell.source = TEACHER_NOTE
    for ex in find_exercises(out, where):
        cell = out.cells[ex.index]
        cell.source = "\n".join(
            part
            for part in (ex.prompt, _with_solution(ex, solutions[ex.key].solution), ex.check_line)
            if part
        )
    _add_rubrics(out, where, points)
    return out


def _add_rubrics(nb: nbformat.NotebookNode, where: str, points: dict[str, int] | None) -> None:
    """Put each written question's rubric (from the registry) after its answer cell."""
    from pegtutor.exercises import registry

    exercises = registry()
    for w in reversed(find_written(nb, where)):
        ex = exercises.get(w.key)
        if ex is None or ex.kind != "written":
            raise ValueError(f"{where}: written question {w.key!r} is not in the registry")
        cell = nbformat.v4.new_markdown_cell(
            rubric_source(w.key, _points(w.key, points), ex.rubric)
        )
        if "id" in nb.cells[w.index]:
            cell["id"] = "rubric-" + w.grade_id
        nb.cells.insert(w.answer_index + 1, cell)


def nbgrader_source(
    nb: nbformat.NotebookNode,
    hidden: dict[str, str],
    where: str = "notebook",
    points: dict[str, int] | None = None,
) -> nbformat.NotebookNode:
    """What nbgrader's ``generate_assignment`` reads: the student edition plus hidden code.

    ``hidden`` maps every exercise key of ``nb`` to the code its graded cell runs.
    """
    return student_edition(nb, where, hidden=hidden, points=points)


def solution_lines(nb: nbformat.NotebookNode) -> dict[str, list[str]]:
    """The code lines of every folded solution of a self-study notebook, by exercise key."""
    return {
        ex.key: [line.strip() for line in ex.solution.split("\n") if line.strip()]
        for ex in find_exercises(nb)
        if ex.solution is not None
    }


def course_notebooks(folder: str | Path | None = None) -> list[Path]:
    """The course's notebooks (``NN_name.ipynb``) in ``folder`` (default: the repository's)."""
    if folder is None:
        folder = Path(__file__).resolve().parents[2] / "notebooks"
    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"notebooks must be a folder of NN_name.ipynb files, got {folder}")
    paths = sorted(p for p in folder.glob("[0-9][0-9]_*.ipynb"))
    if not paths:
        raise ValueError(f"notebooks: no NN_name.ipynb files in {folder}")
    return paths
