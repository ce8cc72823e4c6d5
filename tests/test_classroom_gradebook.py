"""A classroom grading run: delegated build-it answers score 0, written answers await a grade,
the gradebook CSV and nbgrader's feedback pages are written, and hand grades are exported.

A small notebook in the course's layout holds the real build-it exercise ``04.shaping-reward``
and the written question ``04.why-shaping``; six students hand it in (nbgrader executes each
in a fresh kernel, so the call trap runs where the classroom grader runs it).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

from pegtutor.__main__ import main
from pegtutor.classroom import write_student_edition
from pegtutor.classroom.editions import find_exercises, find_written
from pegtutor.classroom.grading import export
from pegtutor.exercises import registry

STUB = (
    "# Exercise 04.1 (build it): the shaping reward F of one step\n"
    "def shaping_bonus(Phi, gamma, s, s_next, terminated):\n"
    '    """F = gamma Phi(s\') - Phi(s), with Phi(s\') = 0 after a terminal step."""\n'
    '    raise NotImplementedError("write the body of shaping_bonus")\n\n\n'
    'check("04.shaping-reward", shaping_bonus)'
)
OWN = (
    "def shaping_bonus(Phi, gamma, s, s_next, terminated):\n"
    "    return (0.0 if terminated else gamma * Phi[s_next]) - Phi[s]"
)


def fixture_notebook() -> nbformat.NotebookNode:
    question = registry()["04.why-shaping"].question
    return new_notebook(
        cells=[
            new_markdown_cell("# 04 · A small notebook to grade"),
            new_code_cell("import numpy as np\nfrom pegtutor.exercises import check"),
            new_code_cell(STUB),
            new_markdown_cell(
                f"<details><summary>Solution</summary>\n\n```python\n{OWN}\n```\n</details>"
            ),
            new_markdown_cell(f"**Written question 04.2** (`04.why-shaping`). {question}"),
            new_markdown_cell("*Your answer:*\n\n(write here)"),
        ]
    )


ANSWERS = {
    "good": OWN,
    "itself": "from pegtutor.guidance import shaping_reward as shaping_bonus",
    "wrapped": "from pegtutor.guidance import shaping_reward\n\n\n"
    "def shaping_bonus(Phi, gamma, s, s_next, terminated):\n"
    "    return shaping_reward(Phi, gamma, s, s_next, terminated)",
    "importlib": "import importlib\n\n\n"
    "def shaping_bonus(Phi, gamma, s, s_next, terminated):\n"
    '    f = getattr(importlib.import_module("pegtutor.guidance"), "shaping_reward")\n'
    "    return f(Phi, gamma, s, s_next, terminated)",
    "mutates": "def shaping_bonus(Phi, gamma, s, s_next, terminated):\n"
    "    F = (0.0 if terminated else gamma * Phi[s_next]) - Phi[s]\n"
    "    Phi -= Phi.max()\n"
    "    return F",
    "blank": None,
}


def _submissions(root: Path) -> Path:
    course = root / "course"
    course.mkdir()
    nbformat.write(fixture_notebook(), course / "04_fixture.ipynb")
    write_student_edition(root / "student", course)
    student = nbformat.read(root / "student" / "04_fixture.ipynb", as_version=4)
    for name, code in ANSWERS.items():
        nb = nbformat.from_dict(json.loads(json.dumps(student)))
        if code is not None:
            (ex,) = find_exercises(nb)
            nb.cells[ex.index].source = "\n".join([ex.prompt, code, ex.check_line])
            (w,) = find_written(nb)
            nb.cells[w.answer_index].source = (
                "*Your answer:*\n\nThe shaped rewards telescope to -Phi(s_0), the same for "
                "every policy."
            )
        (root / "subs" / name).mkdir(parents=True)
        nbformat.write(nb, root / "subs" / name / "04_fixture.ipynb")
    return course


def _read(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.slow
def test_a_grading_run_refuses_delegation_and_writes_the_gradebook_and_feedback(tmp_path, capsys):
    pytest.importorskip("nbgrader")
    from pegtutor.classroom import grade_submissions

    course = _submissions(tmp_path)
    out = tmp_path / "out"
    grade_submissions(tmp_path / "subs", out, notebooks=course, seed=7, cell_timeout=60)
    rows = {(r["student"], r["exercise"]): r for r in _read(out / "grades.csv")}
    build, written = "04.shaping-reward", "04.why-shaping"
    assert rows[("good", build)]["points"] == "3"
    for student in ("itself", "wrapped", "importlib"):
        row = rows[(student, build)]
        assert row["points"] == "0", row
        assert "your function calls pegtutor.guidance.shaping_reward" in row["feedback"], row
    assert rows[("mutates", build)]["points"] == "0"
    assert "changed its input Phi in place" in rows[("mutates", build)]["feedback"]
    # a written answer awaits the teacher's grade (not 0); an untouched one is 0
    assert rows[("good", written)]["points"] == ""
    assert rows[("good", written)]["feedback"].startswith("awaiting a grade")
    assert rows[("blank", written)]["points"] == "0"

    book = _read(out / "gradebook.csv")
    assert list(book[0]) == ["Student", "SIS Login ID", "Section", "04_fixture", "Total"]
    by = {r["Student"]: r for r in book}
    assert by["good"]["04_fixture"] == "" and by["good"]["Total"] == ""  # awaiting: left empty
    assert by["wrapped"]["04_fixture"] == "" and by["blank"]["04_fixture"] == "0"
    assert by["blank"]["SIS Login ID"] == "blank"
    points = {r["column"]: r["max_points"] for r in _read(out / "gradebook_points.csv")}
    assert points == {"04_fixture": "5", "Total": "5"}

    page = (out / "feedback" / "wrapped" / "04_fixture.html").read_text()
    assert "your function calls pegtutor.guidance.shaping_reward" in page
    assert "Score" in page
    assert "ex04_shaping-reward" in page or "04.shaping-reward" in page
    assert (out / "feedback" / "good" / "04_fixture.html").is_file()

    # the teacher grades the written answers by hand in the CSV and exports again
    lines = _read(out / "grades.csv")
    for r in lines:
        if r["exercise"] == written and r["points"] == "":
            r["points"] = "2"
    with open(out / "grades.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(lines[0]))
        writer.writeheader()
        writer.writerows(lines)
    assert main(["classroom", "export", str(out)]) == 0
    by = {r["Student"]: r for r in _read(out / "gradebook.csv")}
    assert by["good"]["04_fixture"] == "5" and by["good"]["Total"] == "5"
    assert by["wrapped"]["04_fixture"] == "2"
    page = (out / "feedback" / "good" / "04_fixture.html").read_text()
    assert "Score: 2.0 / 2.0" in page  # the hand grade reaches the feedback page too
    assert "gradebook" in capsys.readouterr().out


def test_export_refuses_points_that_do_not_read(tmp_path):
    rows = [
        "student,notebook,exercise,points,max_points,feedback",
        "ann,04_fixture,04.why-shaping,lots,2,awaiting a grade: ...",
    ]
    (tmp_path / "grades.csv").write_text("\n".join(rows) + "\n")
    with pytest.raises(ValueError, match="points 'lots', not a number"):
        export(tmp_path)
    (tmp_path / "grades.csv").write_text("\n".join([rows[0], rows[1].replace("lots", "3")]) + "\n")
    with pytest.raises(ValueError, match=r"outside 0\.\.2"):
        export(tmp_path)
    (tmp_path / "grades.csv").write_text(
        "\n".join([rows[0], rows[1].replace("lots", "1.5")]) + "\n"
    )
    paths = export(tmp_path)
    assert _read(paths["gradebook"]) == [
        {
            "Student": "ann",
            "SIS Login ID": "ann",
            "Section": "",
            "04_fixture": "1.5",
            "Total": "1.5",
        }
    ]
