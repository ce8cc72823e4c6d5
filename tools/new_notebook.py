"""Start a new course notebook with the course's standard skeleton.

    python tools/new_notebook.py 04_guided_q_learning "Guided Q-learning" guidance

writes ``notebooks/04_guided_q_learning.ipynb`` with the header (title, previous/next links,
learning objectives, prerequisites), an imports cell, one exercise in the course's pattern
(``check`` + folded solution), and the summary with links -- the structure
``tests/test_notebook_conventions.py`` checks.  Fill it in, then store it executed with
``python tools/run_notebook.py``.  Remember to add the notebook to README.md and to the links
of its neighbours.
"""

from __future__ import annotations

import sys
from pathlib import Path

import nbformat as nbf

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"


def _neighbours(name: str) -> tuple[str | None, str | None]:
    names = sorted({p.stem for p in NOTEBOOKS.glob("[0-9][0-9]_*.ipynb")} | {name})
    i = names.index(name)
    prev = names[i - 1] if i > 0 else None
    nxt = names[i + 1] if i + 1 < len(names) else None
    return prev, nxt


def links(name: str) -> str:
    """The navigation line: previous · course map · next."""
    prev, nxt = _neighbours(name)
    parts = []
    if prev:
        parts.append(f"[← {prev[:2]}]({prev}.ipynb)")
    parts.append("[course map](00_welcome.ipynb)")
    if nxt:
        parts.append(f"[{nxt[:2]} →]({nxt}.ipynb)")
    return " · ".join(parts)


def checked_cell(source: str) -> nbf.NotebookNode:
    """A code cell whose output nbval compares (the cell tag ``nbval-check-output``)."""
    cell = nbf.v4.new_code_cell(source)
    cell.metadata["tags"] = ["nbval-check-output"]
    return cell


def skeleton(name: str, title: str, module: str) -> nbf.NotebookNode:
    number = name[:2]
    md, code = nbf.v4.new_markdown_cell, nbf.v4.new_code_cell
    cells = [
        md(
            f"# {number} · {title}\n\n{links(name)}\n\n"
            "## Learning objectives\n- ...\n\n## Prerequisites\n- ...\n"
        ),
        code(f"from pegtutor.exercises import check\nfrom pegtutor.{module} import ..."),
        md("## ...\n\nExplain in the course's own words; number equations as in the source."),
        checked_cell("# print the key seeded numbers, rounded"),
        code(
            f"# Exercise {number}.1: the question, in one line\n"
            "answer = None  # replace None with your answer\n"
            f'check("{number}.key", answer)'
        ),
        md("<details><summary>Solution</summary>\n\n```python\nanswer = ...\n```\n</details>"),
        md(f"## Summary\n\n- ...\n\n{links(name)}"),
    ]
    nb = nbf.v4.new_notebook(cells=cells)
    nb.metadata["kernelspec"] = {
        "name": "python3",
        "display_name": "Python 3",
        "language": "python",
    }
    return nb


if __name__ == "__main__":
    if len(sys.argv) != 4 or not sys.argv[1][:2].isdigit():
        sys.exit(__doc__)
    name, title, module = sys.argv[1:]
    path = NOTEBOOKS / f"{name}.ipynb"
    if path.exists():
        sys.exit(f"{path} exists already")
    nbf.write(skeleton(name, title, module), path)
    print(f"wrote {path}")
