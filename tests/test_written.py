"""Written questions: one per notebook 01-11, the registry's text, graded by hand in a class."""

from __future__ import annotations

import re

import nbformat
import pytest

from pegtutor.classroom.editions import (
    course_notebooks,
    find_exercises,
    find_written,
    solutions_edition,
    student_edition,
)
from pegtutor.exercises import _verdict, grade, registry, written

NOTEBOOKS = [p for p in course_notebooks() if "01" <= p.name[:2] <= "11"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_every_notebook_asks_a_written_question_the_registry_knows(path):
    nb = nbformat.read(path, as_version=4)
    found = find_written(nb, path.name)
    assert found, f"{path.name} has no written question"
    exercises = registry()
    for w in found:
        ex = exercises[w.key]
        assert ex.kind == "written" and ex.notebook == path.name[:2] and ex.points >= 1
        assert ex.question in nb.cells[w.index].source  # the notebook prints the registry's text
        assert ex.rubric and ex.rubric not in nbformat.writes(nb)  # the rubric is the teacher's
    numbers = [ex.number for ex in find_exercises(nb)] + [w.number for w in found]
    assert len(numbers) == len(set(numbers)), numbers


@pytest.mark.parametrize("path", NOTEBOOKS[:2] + NOTEBOOKS[-2:], ids=lambda p: p.stem)
def test_editions_make_the_answer_a_manually_graded_cell_and_show_the_rubric_to_teachers(path):
    nb = nbformat.read(path, as_version=4)
    student = student_edition(nb, path.name)
    teacher = solutions_edition(nb, path.name)
    for w in find_written(student, path.name):
        meta = student.cells[w.answer_index].metadata["nbgrader"]
        assert meta["grade"] and meta["solution"] and not meta["locked"]
        assert student.cells[w.answer_index].cell_type == "markdown"  # graded by hand
        assert meta["points"] == registry()[w.key].points
        assert meta["grade_id"] == w.grade_id
    rubric = registry()[find_written(nb)[0].key].rubric
    assert rubric not in nbformat.writes(student)
    w = find_written(teacher, path.name)[0]
    assert rubric in teacher.cells[w.answer_index + 1].source


def test_a_written_question_is_not_checked_and_scores_nothing_automatically():
    key = find_written(nbformat.read(NOTEBOOKS[3], as_version=4))[0].key
    ok, message = _verdict(key, "Because the shaped returns telescope.", None)
    assert ok is None and "your teacher grades it" in message
    assert grade(key, "an answer", 0)[0] == 0


def test_written_rejects_bad_registrations():
    with pytest.raises(ValueError, match="key must read"):
        written("x", "q?", "r")
    with pytest.raises(ValueError, match="needs a question and a rubric"):
        written("98.empty", "  ", "r")
    with pytest.raises(ValueError, match="positive integer"):
        written("98.zero", "q?", "r", points=0)


def test_student_editions_do_not_import_the_answers():
    """The notebooks hand the references to yours_or_reference by key, not by import."""
    refs = [ex.reference for ex in registry().values() if ex.kind == "implement" and ex.reference]
    for path in NOTEBOOKS:
        student = student_edition(nbformat.read(path, as_version=4), path.name)
        code = "\n".join(c.source for c in student.cells if c.cell_type == "code")
        for ref in refs:
            module, _, name = ref.rpartition(".")
            imported = re.search(rf"from {re.escape(module)} import [^\n]*\b{name}\b", code)
            assert not imported and ref not in code, f"{path.name} imports {ref}"
