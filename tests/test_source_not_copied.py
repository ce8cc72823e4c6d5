"""The course explains the source chapter in its own words: no notebook copies its sentences.

Every run of ten consecutive words in the notebooks' Markdown and in the package's docstrings is
looked up among the source chapter's ten-word runs (case and punctuation folded).  Equations are
left out (they are meant to match), and so are short quotations in quotation marks, which a
"Note on the source" uses to say exactly what the source wrote before correcting it.  The chapter lives in the course's shared folder
(``../shared/seeds/`` beside the repository), which CI provides; set ``PEGTUTOR_SOURCE`` to check
against another copy.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
N = 10


def _source_path() -> Path | None:
    if os.environ.get("PEGTUTOR_SOURCE"):
        return Path(os.environ["PEGTUTOR_SOURCE"])
    for candidate in (ROOT.parent / "shared" / "seeds", ROOT.parent.parent / "shared" / "seeds"):
        files = sorted(candidate.glob("*.txt")) if candidate.exists() else []
        if files:
            return files[0]
    return None


def _words(text: str, quotations: bool = False) -> list[str]:
    text = re.sub(r"\$\$.*?\$\$|\$[^$]*\$|```.*?```|`[^`]*`", " ", text, flags=re.S)
    if quotations:  # notebook Markdown: quotations, marked as such, are allowed
        text = re.sub(r"[\"“][^\"”]{1,200}[\"”]", " ", text)
    return re.findall(r"[a-z0-9]+", text.lower())


def _shingles(words: list[str]) -> set[tuple[str, ...]]:
    return {tuple(words[i : i + N]) for i in range(len(words) - N + 1)}


def _course_texts():
    for nb in sorted((ROOT / "notebooks").glob("*.ipynb")):
        cells = json.loads(nb.read_text())["cells"]
        text = "\n".join(
            "".join(c["source"]) if isinstance(c["source"], list) else c["source"]
            for c in cells
            if c["cell_type"] == "markdown"
        )
        yield nb.name, _words(text, quotations=True)
    for py in sorted((ROOT / "pegtutor").rglob("*.py")):
        yield str(py.relative_to(ROOT)), _words(py.read_text())


def test_no_ten_word_run_of_the_source_is_copied():
    path = _source_path()
    if path is None:
        pytest.skip("the source chapter is not beside the repository (set PEGTUTOR_SOURCE)")
    source = _shingles(_words(path.read_text(errors="replace")))
    assert len(source) > 1000, f"{path} does not look like the source chapter"
    copied = {}
    for name, words in _course_texts():
        hits = _shingles(words) & source
        if hits:
            copied[name] = [" ".join(h) for h in sorted(hits)[:3]]
    assert not copied, f"text copied from the source chapter: {copied}"
