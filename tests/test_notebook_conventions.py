"""Every notebook follows the course's conventions (CONTRIBUTING.md, "Notebooks").

Checked on the stored ``.ipynb`` files, so what learners read on GitHub is what is tested:
the header (number, objectives, prerequisites, previous/next links), links that resolve,
imports from pegtutor, at least one widget and one static figure, exercises with a registered
checker and a folded solution, at least one nbval-checked output, a summary, executed top to
bottom with no errors, and no stored widget state.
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
    assert any(src.lstrip().startswith("# NBVAL_CHECK_OUTPUT") for src in code), (
        "mark at least one cell of key seeded numbers with # NBVAL_CHECK_OUTPUT"
    )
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
