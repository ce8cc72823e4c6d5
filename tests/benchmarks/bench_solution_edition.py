"""Each notebook's run time with every exercise answered: the teacher's edition, graded.

    PYTHONPATH=$PWD python tests/benchmarks/bench_solution_edition.py [NN ...]   # ~8 min
    PYTHONPATH=$PWD python tests/benchmarks/bench_solution_edition.py --run [NN ...]

The course's budget is 90 s a notebook, and a notebook with its answers filled in also runs
each exercise's check: the assemble-it exercises (08, 11) learn on hidden seeds as they are
graded.  This writes the teacher's edition (every solution in its exercise cell), grades it
with ``pegtutor.classroom.grade_submissions`` exactly as ``python -m pegtutor classroom
grade`` does (nbgrader, a fresh kernel a notebook, one notebook after the other) and prints,
for each notebook, the seconds nbgrader measured against the budget, and the points scored.
The notebooks run one at a time, so on a quiet machine each figure is that notebook's own.
Give notebook numbers (``08 11``) to time only those.

``--run`` times what nbval does instead (the budget's own measure): the course's notebook with
every answer filled in (the teacher's edition without nbgrader's graded cells), run top to
bottom in a fresh kernel, so each exercise's ``check`` runs once (grading runs each a second
time, in its graded cell); it prints each notebook's seconds and its cells over 1 s.
"""

from __future__ import annotations

import csv
import shutil
import sys
import tempfile
import time
from pathlib import Path

from pegtutor.classroom import grade_submissions, write_solutions_edition
from pegtutor.classroom.editions import course_notebooks

BUDGET_S = 90.0


def _copy_course(paths: list[Path], tmp: Path) -> Path:
    """The notebooks ``paths`` copied into ``tmp/course`` (the editions are written from it)."""
    course = tmp / "course"
    course.mkdir()
    for p in paths:
        shutil.copy(p, course / p.name)
    return course


def _graded_code(cell) -> bool:
    meta = cell.metadata.get("nbgrader", {})
    return cell.cell_type == "code" and meta.get("grade", False) and not meta.get("solution")


def run_only(only: list[str]) -> None:
    """Each teacher's-edition notebook executed in a fresh kernel (as nbval runs it), timed."""
    import nbformat
    from nbclient import NotebookClient

    paths = [p for p in course_notebooks() if not only or p.stem[:2] in only]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        course = _copy_course(paths, tmp)
        write_solutions_edition(tmp / "teacher", course)
        print(f"{'notebook':28s} {'seconds':>8s} {'budget':>7s}")
        for p in sorted((tmp / "teacher").rglob("*.ipynb")):
            nb = nbformat.read(p, as_version=4)
            # the course's notebook with its answers in: the graded cells nbgrader runs go
            nb.cells = [c for c in nb.cells if not _graded_code(c)]
            cells: list[tuple[int, float]] = []

            def timed(cell, cell_index, cells=cells, **_):
                cells.append((cell_index, time.perf_counter()))

            client = NotebookClient(
                nb,
                timeout=600,
                kernel_name="python3",
                resources={"metadata": {"path": str(p.parent)}},
            )
            client.on_cell_execute = timed
            t0 = time.perf_counter()
            client.execute()
            seconds = time.perf_counter() - t0
            verdict = "within" if seconds <= BUDGET_S else "OVER"
            print(f"{p.stem:28s} {seconds:8.1f} {BUDGET_S:7.0f}  {verdict}")
            ends = [t for _, t in cells[1:]] + [t0 + seconds]
            for (i, start), end in zip(cells, ends, strict=True):
                if end - start > 1.0:
                    first = "".join(nb.cells[i].source).splitlines()[0][:60]
                    print(f"    cell {i:2d} {end - start:6.1f} s  {first}")


def main(only: list[str]) -> None:
    paths = [p for p in course_notebooks() if not only or p.stem[:2] in only]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        course = _copy_course(paths, tmp)
        write_solutions_edition(tmp / "subs" / "teacher", course)
        t0 = time.perf_counter()
        result = grade_submissions(tmp / "subs", tmp / "out", notebooks=course, seed=12)
        total = time.perf_counter() - t0
        with open(tmp / "out" / "grades.csv", newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    seconds = result.notebook_seconds["teacher"]
    print(f"{'notebook':28s} {'seconds':>8s} {'budget':>7s}  points")
    for p in paths:
        mine = [r for r in rows if r["notebook"] == p.stem]
        got = sum(int(r["points"] or 0) for r in mine)
        out_of = sum(int(r["max_points"]) for r in mine)
        s = seconds.get(p.stem)
        shown = "-" if s is None else f"{s:8.1f}"
        verdict = "" if s is None else ("within" if s <= BUDGET_S else "OVER")
        print(f"{p.stem:28s} {shown:>8s} {BUDGET_S:7.0f}  {got}/{out_of}  {verdict}")
    print(f"graded in {total:.0f} s in all (nbgrader's set-up included)")


if __name__ == "__main__":
    if sys.argv[1:2] == ["--run"]:
        run_only(sys.argv[2:])
    else:
        main(sys.argv[1:])
