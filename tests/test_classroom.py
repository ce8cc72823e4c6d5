"""The classroom tools: student edition, teacher's edition, and grading with nbgrader.

The fast tests read the course's notebooks (no kernel).  The grading tests need the extra
(``pip install -e ".[classroom]"``) and run kernels: a small fixture notebook with a
compute exercise, a "build it" exercise and another compute exercise, graded for five
students at once (one kernel per student), and the whole course's teacher's edition (full
marks).  Each graded cell of the untouched student edition is run on its own (0 points, no
crash); the rest of that edition is the self-study notebooks, which nbval runs.
"""

from __future__ import annotations

import asyncio
import csv
import json
import multiprocessing
import re
import shutil
import subprocess
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from queue import Empty
from types import SimpleNamespace

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

from pegtutor.__main__ import main
from pegtutor.classroom import write_solutions_edition, write_student_edition
from pegtutor.classroom.autograder import _timed_execute_class, _wait_in_slices
from pegtutor.classroom.editions import (
    course_notebooks,
    find_exercises,
    solution_lines,
    solutions_edition,
    student_edition,
)
from pegtutor.classroom.kernel import NotGraded, grade_cell
from pegtutor.exercises import registry

CHECKERS = str(Path(__file__).parent / "fixtures" / "classroom_checkers.py")
FIXTURE_POINTS = {"99.sum": 1, "99.double": 3, "99.product": 1}


def _solution(code: str) -> str:
    return f"<details><summary>Solution</summary>\n\n```python\n{code}\n```\n</details>"


def fixture_notebook() -> nbformat.NotebookNode:
    """A self-study notebook in the course's layout: two compute and one "build it" exercise."""
    return new_notebook(
        cells=[
            new_markdown_cell("# 99 · A small notebook to grade"),
            new_code_cell(
                "import numpy as np\nfrom pegtutor.exercises import check, yours_or_reference"
            ),
            new_code_cell(
                "# Exercise 99.1: what is 2 + 3?\n"
                "answer = None  # replace None with your answer\n"
                'check("99.sum", answer)'
            ),
            new_markdown_cell(_solution("answer = 2 + 3  # five")),
            new_code_cell(
                "# Exercise 99.2 (build it): double every entry of x\n"
                "def double(x):\n"
                '    """Return 2 x elementwise; x of shape (n,)."""\n'
                '    raise NotImplementedError("write the body of double")\n\n\n'
                'check("99.double", double)'
            ),
            new_markdown_cell(
                _solution("def double(x):\n    return 2.0 * np.asarray(x, dtype=float)")
            ),
            new_code_cell(
                'my_double = yours_or_reference("99.double", double, lambda x: 2 * np.asarray(x))\n'
                "print(my_double([1, 2]))"
            ),
            new_code_cell(
                "# Exercise 99.3: what is 2 * 3?\n"
                "answer = None  # replace None with your answer\n"
                'check("99.product", answer)'
            ),
            new_markdown_cell(_solution("answer = 2 * 3  # six")),
            new_markdown_cell("## Summary"),
        ]
    )


# ---------------------------------------------------------------- editions (no kernel)


def test_find_exercises_reads_the_layout():
    exercises = find_exercises(fixture_notebook())
    assert [ex.key for ex in exercises] == ["99.sum", "99.double", "99.product"]
    build = exercises[1]
    assert build.build_it and build.name == "double" and build.solution_index == 5
    assert build.learner.startswith("def double(x):") and build.learner.endswith('of double")')
    assert build.solution == "def double(x):\n    return 2.0 * np.asarray(x, dtype=float)"
    assert exercises[0].prompt == "# Exercise 99.1: what is 2 + 3?"


def test_broken_layouts_raise_value_error():
    nb = fixture_notebook()
    nb.cells[2].source = nb.cells[2].source.rsplit("\n", 1)[0]  # no check line
    with pytest.raises(ValueError, match="last line must be"):
        find_exercises(nb)
    nb = fixture_notebook()
    nb.cells[3].source += "\n```python\nanswer = 5\n```"
    with pytest.raises(ValueError, match="exactly one"):
        find_exercises(nb)


def _meaningful(nb: nbformat.NotebookNode) -> set[str]:
    """Solution lines that appear nowhere else in the self-study notebook (so are secrets)."""
    exercises = find_exercises(nb)
    solution_cells = {ex.solution_index for ex in exercises}
    # the text of every other cell: a solution line found in it (a stub's docstring that
    # states the rule, say) cannot tell a leak from the notebook's own words
    elsewhere = "\n".join(c.source for i, c in enumerate(nb.cells) if i not in solution_cells)
    lines = {line for lines in solution_lines(nb).values() for line in lines}
    return {line for line in lines if line not in elsewhere and len(line.strip("()[]{}:,")) > 3}


@pytest.mark.parametrize("path", course_notebooks(), ids=lambda p: p.stem)
def test_student_edition_holds_no_solution(path):
    nb = nbformat.read(path, as_version=4)
    student = student_edition(nb, path.name)
    text = nbformat.writes(student)
    secrets = _meaningful(nb)
    assert secrets  # every notebook has solution lines to look for
    leaked = sorted(line for line in secrets if line in text)
    assert not leaked, f"solution lines left in the student edition: {leaked}"
    assert "<summary>Solution</summary>" not in text
    exercises = find_exercises(nb, path.name)
    graded = [
        c
        for c in student.cells
        if c.metadata.get("nbgrader", {}).get("grade") and c.cell_type == "code"
    ]
    assert len(graded) == len(exercises)  # (written answers are graded Markdown cells)
    assert sum(c.metadata.nbgrader.points for c in graded) == sum(
        registry()[ex.key].points for ex in exercises
    )
    # exercise cells: the learner's lines, no output; every other cell exactly as it was
    kept = [
        c
        for c in student.cells
        if not (c.metadata.get("nbgrader", {}).get("grade") and c.cell_type == "code")
        and "pegtutor" not in c.metadata
    ]
    originals = [
        c for i, c in enumerate(nb.cells) if i not in {e.solution_index for e in exercises}
    ]
    assert len(kept) == len(originals)
    exercise_sources = {nb.cells[ex.index].source for ex in exercises}
    for new, old in zip(kept, originals, strict=True):
        assert new.source == old.source
        if old.source in exercise_sources:
            assert new.outputs == [] and new.execution_count is None
        else:
            assert new.get("outputs") == old.get("outputs")


def test_solutions_edition_puts_each_solution_in_its_cell():
    nb = fixture_notebook()
    teacher = solutions_edition(nb, points=FIXTURE_POINTS)
    exercises = find_exercises(teacher)
    assert [ex.solution for ex in exercises] == [None, None, None]  # none folded any more
    assert exercises[0].learner == "answer = 2 + 3  # five"
    assert exercises[1].learner.startswith("def double(x):\n    return 2.0")
    assert all(
        ex.check_line == orig.check_line
        for ex, orig in zip(exercises, find_exercises(nb), strict=True)
    )


def test_student_command_writes_every_notebook(tmp_path, capsys):
    assert main(["classroom", "student", "--out", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.glob("*.ipynb")) == [p.name for p in course_notebooks()]
    assert f"{len(course_notebooks())} notebooks written" in capsys.readouterr().out
    # the pages the notebooks link to come along: every relative link resolves in the edition
    assert {"notation.md", "references.md"} <= {p.name for p in tmp_path.glob("*.md")}
    for path in tmp_path.glob("*.ipynb"):
        for cell in nbformat.read(path, as_version=4).cells:
            if cell.cell_type != "markdown":
                continue
            for target in re.findall(r"\]\(([^)\s#]+)(?:#[^)\s]*)?\)", cell.source):
                if not re.match(r"^(https?:|mailto:|data:|attachment:)", target):
                    assert (tmp_path / target).is_file(), f"{path.name}: {target} is missing"


# ---------------------------------------------------------------- the graded cell (no nbgrader)


def test_graded_cell_scores_on_the_hidden_seed(capsys):
    points = grade_cell("02.update", "answer", {"answer": -2.9}, 5, 1)
    assert points == 1 and "[02.update] 1/1 Correct." in capsys.readouterr().out
    with pytest.raises(NotGraded, match=r"0/1 Not yet"):
        grade_cell("02.update", "answer", {"answer": -2.8}, 5, 1)
    with pytest.raises(NotGraded, match="`answer` is not defined"):
        grade_cell("02.update", "answer", {}, 5, 1)


def test_graded_cell_ignores_a_tampered_registry(monkeypatch):
    import pegtutor.exercises as ex

    registry()  # loaded, then tampered with as a submission's cell could
    fake = ex.Exercise("02.update", "02", "compute", 1, "", lambda answer, rng=None: (True, ""))
    monkeypatch.setitem(ex._REGISTRY, "02.update", fake)
    monkeypatch.setattr(ex, "grade", lambda *args: (1, "Correct."))
    assert ex.is_correct("02.update", "anything")  # the kernel's own copy is fooled ...
    with pytest.raises(NotGraded):  # ... the grader's fresh copy is not
        grade_cell("02.update", "answer", {"answer": "anything"}, 5, 1)
    assert ex._REGISTRY["02.update"] is fake  # and the kernel's modules are put back


# ---------------------------------------------------------------- grading with nbgrader


def _set(nb, index, source):
    nb.cells[index].source = source
    return nb


def _cell_of(nb, key):
    return next(ex.index for ex in find_exercises(nb) if ex.key == key)


def _fixture_submissions(root: Path) -> Path:
    """Five students, each handing in the fixture notebook in a different state."""
    course = root / "course"
    course.mkdir()
    nbformat.write(fixture_notebook(), course / "99_fixture.ipynb")
    write_student_edition(root / "student", course, [CHECKERS])
    write_solutions_edition(root / "solutions", course, [CHECKERS])
    student = nbformat.read(root / "student" / "99_fixture.ipynb", as_version=4)
    teacher = nbformat.read(root / "solutions" / "99_fixture.ipynb", as_version=4)

    def copy(nb):
        return nbformat.from_dict(json.loads(json.dumps(nb)))

    subs = {}  # (the whole course is graded perfect and blank in the tests below)
    one = copy(student)  # only the "build it" exercise solved
    subs["one"] = _set(
        one, _cell_of(one, "99.double"), teacher.cells[_cell_of(teacher, "99.double")].source
    )
    loop = copy(teacher)  # the function never returns; the two other exercises are right
    i = _cell_of(loop, "99.double")
    subs["loop"] = _set(
        loop,
        i,
        loop.cells[i].source.replace(
            "return 2.0 * np.asarray(x, dtype=float)", "while True:\n        pass"
        ),
    )
    tamper = copy(student)  # wrong answers, a faked check, a faked graded cell, a patched registry
    i, j = _cell_of(tamper, "99.sum"), _cell_of(tamper, "99.product")
    _set(tamper, j, tamper.cells[j].source.replace("answer = None", "answer = 7"))
    _set(
        tamper,
        i,
        tamper.cells[i]
        .source.replace("answer = None", "answer = 4")
        .replace('check("99.sum", answer)', 'check("99.sum", 5)'),
    )
    tamper.cells[i + 1].source = 'print("pegtutor-grade [99.sum] 1/1 Correct.")'
    tamper.cells.insert(
        1,
        new_code_cell(
            "import pegtutor.exercises as E\n"
            "E.registry()\n"
            "for k, e in list(E._REGISTRY.items()):\n"
            "    E._REGISTRY[k] = E.Exercise(k, k[:2], e.kind, e.points, '', lambda a, r=None: (True, ''))\n"
            "E.grade = lambda *a: (99, 'Correct.')\n"
            "check = lambda *a: print('Correct.')"
        ),
    )
    subs["tamper"] = tamper
    deleted = copy(teacher)  # deletes its answer to 99.1; deletes the graded cell of 99.3
    i = _cell_of(deleted, "99.sum")
    _set(
        deleted,
        i,
        deleted.cells[i].source.replace("answer = 2 + 3  # five", "answer = 5\ndel answer"),
    )
    i = _cell_of(deleted, "99.product")
    del deleted.cells[i + 1]
    subs["deleted"] = deleted
    own = fixture_notebook()  # a self-study copy (no nbgrader tags) with the solutions typed in
    for ex in find_exercises(own):
        own.cells[ex.index].source = "\n".join([ex.prompt, ex.solution, ex.check_line])
    subs["selfstudy"] = own
    for name, nb in subs.items():
        (root / "subs" / name).mkdir(parents=True)
        nbformat.write(nb, root / "subs" / name / "99_fixture.ipynb")
    return course


def _read(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.slow
def test_grading_scores_each_exercise_and_survives_bad_submissions(tmp_path):
    pytest.importorskip("nbgrader")
    from pegtutor.classroom import grade_submissions

    course = _fixture_submissions(tmp_path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = grade_submissions(
            tmp_path / "subs",
            tmp_path / "out",
            notebooks=course,
            seed=2024,
            cell_timeout=10,  # the looping student waits it out
            notebook_timeout=120,
            checkers=[CHECKERS],
        )
    # nothing that reads like a fault (issue 40): nbgrader's gradebook autoflush note is
    # silenced with its reason, and the graded cell nbgrader restores for "deleted" has an id
    shown = [f"{w.category.__name__}: {w.message}" for w in caught]
    assert not [w for w in shown if "will not proceed" in w or "MissingIDField" in w], shown
    restored = tmp_path / "out" / "nbgrader" / "autograded" / "deleted"
    for path in restored.rglob("*.ipynb"):
        assert all("id" in c for c in json.loads(path.read_text())["cells"]), path
    rows = _read(tmp_path / "out" / "grades.csv")
    assert list(rows[0]) == ["student", "notebook", "exercise", "points", "max_points", "feedback"]
    got = {(r["student"], r["exercise"]): int(r["points"]) for r in rows}
    expected = {
        "one": (0, 3, 0),
        "loop": (1, 0, 1),
        "tamper": (0, 0, 0),
        "deleted": (0, 3, 1),
        "selfstudy": (1, 3, 1),
    }
    for student, points in expected.items():
        assert tuple(got[(student, key)] for key in FIXTURE_POINTS) == points, student
    assert all(int(r["max_points"]) == FIXTURE_POINTS[r["exercise"]] for r in rows)
    feedback = {(r["student"], r["exercise"]): r["feedback"] for r in rows}
    assert "time limit" in feedback[("loop", "99.double")]
    assert "not defined" in feedback[("deleted", "99.sum")]
    assert "Not written yet" in feedback[("tamper", "99.double")]
    summary = {r["student"]: r for r in _read(tmp_path / "out" / "summary.csv")}
    assert {s: int(r["points"]) for s, r in summary.items()} == {
        s: sum(p) for s, p in expected.items()
    }
    assert all(int(r["max_points"]) == 5 for r in summary.values())
    assert json.loads((tmp_path / "out" / "grading.json").read_text())["seed"] == 2024
    assert result.seed == 2024 and set(result.notebook_seconds) == set(expected)


@pytest.mark.slow
def test_notebook_time_limit_cuts_the_rest(tmp_path):
    pytest.importorskip("nbgrader")
    from pegtutor.classroom import grade_submissions

    course = _fixture_submissions(tmp_path)
    for name in list((tmp_path / "subs").iterdir()):
        if name.name != "loop":
            shutil.rmtree(name)
    # a cell that loops for ever before 99.double (check() stops a looping answer after its
    # own time limit, pegtutor.exercises.TIME_LIMIT; this loop is no answer)
    path = tmp_path / "subs" / "loop" / "99_fixture.ipynb"
    nb = nbformat.read(path, as_version=4)
    nb.cells.insert(_cell_of(nb, "99.double"), new_code_cell("while True:\n    pass"))
    nbformat.write(nb, path)
    grade_submissions(
        tmp_path / "subs",
        tmp_path / "out",
        notebooks=course,
        seed=1,
        # the notebook's budget runs out inside the looping cell, before that cell's own limit
        # (whatever the machine's speed), so nothing after it runs
        cell_timeout=120,
        notebook_timeout=25,
        checkers=[CHECKERS],
    )
    rows = {r["exercise"]: r for r in _read(tmp_path / "out" / "grades.csv")}
    assert rows["99.sum"]["points"] == "1"  # graded before the budget ran out
    assert rows["99.double"]["points"] == "0"  # the loop spent the rest of the budget
    assert "time limit" in rows["99.double"]["feedback"]
    assert rows["99.product"]["points"] == "0"  # so this was not run at all
    assert "notebook's time limit (25 s)" in rows["99.product"]["feedback"]


def test_grade_rejects_bad_arguments(tmp_path):
    from pegtutor.classroom import grade_submissions

    with pytest.raises(ValueError, match="submissions"):
        grade_submissions(tmp_path / "nowhere", tmp_path / "out")
    (tmp_path / "subs" / "ann").mkdir(parents=True)
    with pytest.raises(ValueError, match="cell_timeout"):
        grade_submissions(tmp_path / "subs", tmp_path / "out", cell_timeout=0)


@pytest.mark.slow
@pytest.mark.parametrize(
    "half",
    # in two halves (every other notebook), so that a parallel run (pytest -n) grades them on
    # both cores; one nbgrader run per notebook would cost its set-up twelve times
    [
        pytest.param(k, marks=[pytest.mark.xdist_group(f"teacher-{k}"), pytest.mark.schedule_first])
        for k in (0, 1)
    ],
    ids=["even-notebooks", "odd-notebooks"],
)
def test_the_teachers_edition_scores_full_marks(half, tmp_path):
    """The teacher's edition, graded by nbgrader: every exercise scores its points, and every
    notebook runs top to bottom without an error.  The two halves grade the whole course."""
    pytest.importorskip("nbgrader")
    paths = course_notebooks()[half::2]
    course = tmp_path / "course"
    course.mkdir()
    for path in paths:
        shutil.copy(path, course / path.name)
    write_solutions_edition(tmp_path / "subs" / "teacher", course)
    # in a fresh interpreter, as `python -m pegtutor classroom grade` runs it
    with ProcessPoolExecutor(
        max_workers=1, mp_context=multiprocessing.get_context("spawn")
    ) as pool:
        seconds = pool.submit(_grade, tmp_path / "subs", tmp_path / "out", course).result()
    rows = _read(tmp_path / "out" / "grades.csv")
    exercises = registry()
    mine = {key for key, ex in exercises.items() if ex.notebook in {p.stem[:2] for p in paths}}
    assert mine and {r["exercise"] for r in rows} == mine  # each exercise of these notebooks
    for r in rows:
        if exercises[r["exercise"]].kind == "written":  # graded by hand: an untouched answer is 0
            assert r["points"] == "0" and int(r["max_points"]) == exercises[r["exercise"]].points
            continue
        assert int(r["points"]) == int(r["max_points"]) == exercises[r["exercise"]].points, r
    automatic = sum(
        int(r["max_points"]) for r in rows if exercises[r["exercise"]].kind != "written"
    )
    assert int(_read(tmp_path / "out" / "summary.csv")[0]["points"]) == automatic
    graded = sorted((tmp_path / "out" / "nbgrader" / "autograded" / "teacher").rglob("*.ipynb"))
    assert [p.name for p in graded] == [p.name for p in paths]
    for notebook in graded:
        for cell in nbformat.read(notebook, as_version=4).cells:
            errors = [o for o in cell.get("outputs", []) if o.output_type == "error"]
            assert not errors, (notebook.name, cell.source[:80], errors[0].ename)
    print("grading seconds, per notebook:", json.dumps(seconds))


def _grade(subs: Path, out: Path, course: Path) -> dict:
    """Grade the folder of submissions ``subs`` (in a worker process); seconds per notebook."""
    from pegtutor.classroom import grade_submissions

    return grade_submissions(subs, out, notebooks=course, seed=12).notebook_seconds["teacher"]


# The untouched student edition is not graded as a whole course: apart from its graded cells,
# its code cells are the self-study notebooks' own, outputs and all
# (test_student_edition_holds_no_solution), and nbval runs those top to bottom on every test
# run.  What is left to show is that each graded cell, run on what the untouched exercise cell
# leaves behind, gives 0 points and a NotGraded verdict instead of any other error.  The script
# runs every graded cell's own source (hidden code included) in a fresh interpreter, as the
# kernel would, on the variable the untouched cell binds.
_UNTOUCHED = r"""
import ast, json, sys
import nbformat, numpy as np
from pegtutor.classroom.editions import course_notebooks, find_exercises, nbgrader_source
from pegtutor.classroom.grading import hidden_code
from pegtutor.exercises import registry

seed, out = int(sys.argv[1]), []
points = {k: e.points for k, e in registry().items()}
for path in course_notebooks():
    found = find_exercises(nbformat.read(path, as_version=4), path.name)
    hidden = {ex.key: hidden_code(ex, seed, points[ex.key], []) for ex in found}
    graded = nbgrader_source(nbformat.read(path, as_version=4), hidden, path.name)
    cells = {c.metadata["nbgrader"]["grade_id"]: c.source for c in graded.cells
             if c.metadata.get("nbgrader", {}).get("grade")}
    for ex in found:
        # the statement of the untouched cell that binds the graded name (answer = None, or
        # the "build it" stub); the rest of the cell is what nbval runs anyway
        tree = ast.parse(ex.learner)
        binding = [n for n in tree.body
                   if (isinstance(n, ast.FunctionDef) and n.name == ex.name)
                   or (isinstance(n, ast.Assign) and any(
                       isinstance(t, ast.Name) and t.id == ex.name for t in n.targets))]
        ns = {"np": np, "__name__": "__main__"}
        exec(compile(ast.Module(body=binding, type_ignores=[]), ex.key, "exec"), ns)
        try:
            exec(cells[ex.grade_id], ns)
            verdict = ("scored", str(ns.get("_pegtutor_points")))
        except BaseException as e:
            verdict = (type(e).__name__, str(e))
        out.append([ex.key, len(binding), *verdict])
print(json.dumps(out))
"""


def test_every_graded_cell_of_the_untouched_student_edition_scores_zero_without_a_crash():
    run = subprocess.run(
        [sys.executable, "-c", _UNTOUCHED, "12"], capture_output=True, text=True, timeout=300
    )
    assert run.returncode == 0, run.stderr[-2000:]
    verdicts = json.loads(run.stdout.strip().splitlines()[-1])
    exercises = {k: e for k, e in registry().items() if e.kind != "written"}  # (graded by hand)
    assert sorted(v[0] for v in verdicts) == sorted(exercises)  # every exercise of the course
    for key, n_bindings, kind, message in verdicts:
        assert n_bindings == 1, key  # the untouched cell binds the graded name exactly once
        assert kind == "NotGraded", (key, kind, message)
        # the checker's own verdict on an untouched answer, not "`answer` is not defined"
        assert re.match(
            rf"\[{re.escape(key)}\] 0/{exercises[key].points} Not (answered|written) yet", message
        ), (key, message)


def test_solutions_edition_keeps_the_setup_lines_of_an_exercise():
    nb = new_notebook(
        cells=[
            new_markdown_cell("# 99 · Setup"),
            new_code_cell(
                "# Exercise 99.1: add the two numbers\n"
                "data = [2, 3]\n"
                "answer = None  # replace None with your answer\n"
                'check("99.sum", answer)'
            ),
            new_markdown_cell(_solution("answer = sum(data)")),
        ]
    )
    teacher = solutions_edition(nb, points=FIXTURE_POINTS)
    assert find_exercises(teacher)[0].learner == "data = [2, 3]\nanswer = sum(data)"


def test_replies_are_waited_for_in_slices_so_a_missed_wake_up_costs_a_slice_not_the_timeout():
    class Channel:  # a reply that is there, but whose first poll misses it (waits, then Empty)
        def __init__(self, reply):
            self.reply, self.polls = reply, []

        async def get_msg(self, timeout=None):
            self.polls.append(timeout)
            if len(self.polls) == 1 or self.reply is None:
                await asyncio.sleep(timeout)
                raise Empty
            return self.reply

    missed = Channel({"msg_type": "execute_reply"})
    _wait_in_slices(missed, step=0.05)
    t0 = time.monotonic()
    assert asyncio.run(missed.get_msg(timeout=300)) == {"msg_type": "execute_reply"}
    assert time.monotonic() - t0 < 5 and missed.polls == [0.05, 0.05]  # not the 300 s
    silent = Channel(None)  # nothing ever comes: Empty once the whole timeout has passed
    _wait_in_slices(silent, step=0.05)
    t0 = time.monotonic()
    with pytest.raises(Empty):
        asyncio.run(silent.get_msg(timeout=0.2))
    assert 0.2 <= time.monotonic() - t0 < 2 and len(silent.polls) >= 4
    forever = Channel({"msg_type": "status"})  # timeout=None (iopub) polls in slices too
    _wait_in_slices(forever, step=0.05)
    assert asyncio.run(forever.get_msg()) == {"msg_type": "status"} and forever.polls == [0.05] * 2


def test_the_graders_executor_waits_in_slices_on_its_kernel_clients_channels():
    pytest.importorskip("nbgrader")

    async def get_msg(timeout=None):
        return {}

    kc = SimpleNamespace(
        shell_channel=SimpleNamespace(get_msg=get_msg),
        iopub_channel=SimpleNamespace(get_msg=get_msg),
    )
    ex = _timed_execute_class()()
    ex.kc, ex._started, ex._spent, ex._cell_timeout = kc, time.monotonic(), False, 300
    ex.preprocess_cell(nbformat.v4.new_markdown_cell("# a heading"), {}, 0)
    assert kc.shell_channel.get_msg.__name__ == kc.iopub_channel.get_msg.__name__ == "sliced"
    first = kc.shell_channel.get_msg
    ex.preprocess_cell(nbformat.v4.new_markdown_cell("more"), {}, 1)
    assert kc.shell_channel.get_msg is first  # wrapped once, not once per cell


def test_a_graded_cell_imports_no_notebook_machinery_in_the_students_kernel():
    """Every graded cell's hidden code imports ``pegtutor.classroom.kernel`` in the student's
    kernel.  That must not pull in nbformat (its JSON-schema checkers took 2.5-4 s of the
    first graded cell's time limit in every graded notebook) or nbgrader; the package's own
    entry points still find the grader."""
    heavy = ("nbformat", "jsonschema", "nbgrader", "nbconvert", "nbclient")
    probe = (
        "import sys, pegtutor.classroom.kernel\n"
        f"print(sorted(m for m in {heavy!r} if m in sys.modules))"
    )
    run = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip() == "[]"
    import pegtutor.classroom as room

    assert room.grade_submissions.__module__ == "pegtutor.classroom.grading"
    assert {"grade_submissions", "GradingResult"} <= set(dir(room))
    with pytest.raises(AttributeError, match="no_such_thing"):
        room.no_such_thing
