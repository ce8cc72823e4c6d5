"""Every notebook follows the course's conventions (CONTRIBUTING.md, "Notebooks").

Checked on the stored ``.ipynb`` files, so what learners read on GitHub is what is tested:
the header (number, objectives, prerequisites, previous/next links), links that resolve,
imports from pegtutor, at least one widget and one static figure, exercises with a registered
checker and a folded solution, at least one nbval-checked output (the cell tag
``nbval-check-output``, no ``# NBVAL_...`` comment in the learner's code), no figure shown twice,
a summary, executed top to bottom with no errors, and no stored widget state.

Links stay inside ``notebooks/``: ``jupyter lab notebooks/00_welcome.ipynb`` (the README's
command) serves that folder and nothing above it, and the student edition is that folder's
notebooks and pages alone.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from pegtutor.exercises import registry

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))
LINK = re.compile(r"\]\(([^)\s]+)\)")
WIDGET_MIME = "application/vnd.jupyter.widget-view+json"
CHECK_TAG = "nbval-check-output"


def _load(path: Path) -> dict:
    return json.loads(path.read_text())


def _source(cell: dict) -> str:
    src = cell.get("source", "")
    return "".join(src) if isinstance(src, list) else src


def _outputs(nb: dict):
    for cell in nb["cells"]:
        yield from cell.get("outputs", [])


def test_there_are_notebooks():
    assert NOTEBOOKS, "no notebooks found"
    assert NOTEBOOKS[0].name == "00_welcome.ipynb"


@pytest.fixture(params=NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def notebook(request):
    return request.param, _load(request.param)


def test_header(notebook):
    path, nb = notebook
    number = path.name[:2]
    first = nb["cells"][0]
    assert first["cell_type"] == "markdown", "the first cell must be the Markdown header"
    text = _source(first)
    assert text.startswith(f"# {number} · "), f"header must start with '# {number} · Title'"
    assert "## Learning objectives" in text
    assert "## Prerequisites" in text
    index = NOTEBOOKS.index(path)
    if index > 0:
        assert f"]({NOTEBOOKS[index - 1].name})" in text, "header must link the previous notebook"
    if index + 1 < len(NOTEBOOKS):
        assert f"]({NOTEBOOKS[index + 1].name})" in text, "header must link the next notebook"


def test_links_resolve(notebook):
    path, nb = notebook
    for cell in nb["cells"]:
        if cell["cell_type"] != "markdown":
            continue
        for target in LINK.findall(_source(cell)):
            if re.match(r"^(https?:|mailto:|#|data:|attachment:)", target):
                continue
            file = target.split("#")[0]
            assert (path.parent / file).exists(), f"{path.name}: link to {target} does not resolve"
            assert ".." not in Path(file).parts, (
                f"{path.name}: link to {target} leaves notebooks/, which JupyterLab started as "
                "the README says cannot open: link a page in notebooks/"
            )


def test_executed_in_order_without_errors_or_widget_state(notebook):
    path, nb = notebook
    counts = [c.get("execution_count") for c in nb["cells"] if c["cell_type"] == "code"]
    assert counts, "a notebook without code"
    assert counts == list(range(1, len(counts) + 1)), (
        f"{path.name}: execution counts {counts}: restart the kernel, run all, save "
        "(python tools/run_notebook.py)"
    )
    errors = [o.get("ename") for o in _outputs(nb) if o.get("output_type") == "error"]
    assert not errors, f"{path.name}: stored error outputs {errors}"
    assert "widgets" not in nb.get("metadata", {}), f"{path.name}: strip metadata.widgets"


def test_teaching_elements(notebook):
    _, nb = notebook
    code = [_source(c) for c in nb["cells"] if c["cell_type"] == "code"]
    assert any("pegtutor" in src for src in code), "the notebook must import pegtutor"
    assert not any("sys.path" in src for src in code), "import pegtutor as an installed package"
    outputs = list(_outputs(nb))
    assert any(WIDGET_MIME in o.get("data", {}) for o in outputs), "no interactive widget shown"
    assert any("image/png" in o.get("data", {}) for o in outputs), "no static figure stored"
    tagged = [c for c in nb["cells"] if CHECK_TAG in c.get("metadata", {}).get("tags", [])]
    assert tagged, f"tag at least one cell of key seeded numbers {CHECK_TAG}"
    tail = "".join(_source(c) for c in nb["cells"][-2:])
    assert "## Summary" in tail, "the notebook must end with a ## Summary"


def test_exercises_have_checkers_and_folded_solutions(notebook):
    path, nb = notebook
    number = path.name[:2]
    known = registry()
    cells = nb["cells"]
    found = 0
    for i, cell in enumerate(cells):
        if cell["cell_type"] != "code":
            continue
        for key in re.findall(r"check\(\s*[\"']([^\"']+)[\"']", _source(cell)):
            found += 1
            assert key.startswith(f"{number}."), f"exercise {key} belongs to notebook {number}"
            assert key in known, (
                f"exercise {key} has no checker in pegtutor/exercises/nb{number}.py"
            )
            nxt = cells[i + 1] if i + 1 < len(cells) else {"cell_type": None}
            assert nxt["cell_type"] == "markdown" and "<details>" in _source(nxt), (
                f"exercise {key} must be followed by a folded solution (<details>)"
            )
    assert found >= 1, f"{path.name} has no self-checking exercise"


def test_every_notebook_is_in_the_readme():
    readme = (ROOT / "README.md").read_text()
    for path in NOTEBOOKS:
        assert f"notebooks/{path.name}" in readme, f"README.md does not list {path.name}"


def visible_markers(nb: dict) -> list[str]:
    """Test plumbing a learner would read: ``NBVAL_`` markers in any cell's text."""
    return [
        f"cell {i}: {line.strip()}"
        for i, cell in enumerate(nb["cells"])
        for line in _source(cell).splitlines()
        if "NBVAL_" in line
    ]


def repeated_figures(nb: dict) -> list[str]:
    """Stored figures shown more than once: the same PNG in two outputs of the notebook.

    A panel's output carries its figure itself (``pegtutor/widgets/base.py``), so a cell that
    displays the panel's figure again shows it twice to every reader without a live kernel.
    """
    seen: dict[str, int] = {}
    repeats = []
    for i, cell in enumerate(nb["cells"]):
        for out in cell.get("outputs", []):
            png = out.get("data", {}).get("image/png")
            if png is None:
                continue
            key = "".join(png).strip()
            if key in seen:
                repeats.append(f"cell {i} repeats the figure of cell {seen[key]}")
            else:
                seen[key] = i
    return repeats


def test_no_test_plumbing_and_no_figure_twice(notebook):
    path, nb = notebook
    assert not visible_markers(nb), (
        f"{path.name}: use the cell tag {CHECK_TAG}, not a comment: {visible_markers(nb)}"
    )
    assert not repeated_figures(nb), f"{path.name}: {repeated_figures(nb)}"


def test_the_checks_catch_a_planted_repeat_and_marker():
    """The two checks above fail on a notebook planted with what issue 40 removed."""
    nb = _load(NOTEBOOKS[0])
    assert not visible_markers(nb) and not repeated_figures(nb)
    panel = next(
        i
        for i, c in enumerate(nb["cells"])
        for o in c.get("outputs", [])
        if WIDGET_MIME in o.get("data", {}) and "image/png" in o["data"]
    )
    png = next(o["data"]["image/png"] for o in nb["cells"][panel]["outputs"] if "data" in o)
    static = {
        "cell_type": "code",
        "metadata": {},
        "source": "# the static figure, for readers without a live kernel\npanel.figure",
        "outputs": [{"output_type": "execute_result", "data": {"image/png": png}}],
    }
    nb["cells"].insert(panel + 1, static)
    assert repeated_figures(nb) == [f"cell {panel + 1} repeats the figure of cell {panel}"]
    checked = next(c for c in nb["cells"] if CHECK_TAG in c["metadata"].get("tags", []))
    checked["source"] = "# NBVAL_CHECK_OUTPUT\n" + _source(checked)
    assert visible_markers(nb) == [f"cell {nb['cells'].index(checked)}: # NBVAL_CHECK_OUTPUT"]


def test_links_leaving_notebooks_are_caught(tmp_path):
    """test_links_resolve rejects the old ``../docs/notation.md`` even where it resolves."""
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "notation.md").write_text("# Notation")
    (tmp_path / "notebooks").mkdir()
    path = tmp_path / "notebooks" / "00_x.ipynb"
    cell = {"cell_type": "markdown", "metadata": {}, "source": "[notation](../docs/notation.md)"}
    with pytest.raises(AssertionError, match="leaves notebooks/"):
        test_links_resolve((path, {"cells": [cell]}))
