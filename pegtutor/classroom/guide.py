"""The generated parts of the teacher's guide, ``docs/teaching.md``.

The guide is written by hand except for the sections between
``<!-- BEGIN GENERATED: name -->`` and ``<!-- END GENERATED: name -->``, which
``python -m pegtutor classroom guide`` rewrites from the exercise registry and the notebooks
themselves, so they cannot drift from the course:

- ``notebooks``: per notebook its exercises and points, its measured run time, and the reading
  and working time estimates (:func:`estimate_minutes` says how they are estimated);
- ``prerequisites``: each notebook's own "Prerequisites" list;
- ``exercises``: every exercise with its kind, points and the hint a wrong answer gets (a
  written question: graded by hand);
- ``build-it``: every build-it exercise with the package functions it refuses and what it may
  build on (:mod:`pegtutor.exercises.guard`).

Run times are measurements, not something the registry knows: they are kept in
``docs/notebook_times.json`` (``notebook -> seconds``), which ``--times DIR/times.json`` of a
grading run updates.  ``tests/test_classroom_guide.py`` fails when the committed guide is stale.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import nbformat

from pegtutor.classroom._files import write_text
from pegtutor.classroom.editions import course_notebooks, find_exercises, find_written

__all__ = ["estimate_minutes", "generated_sections", "render_guide", "update_guide"]

ROOT = Path(__file__).resolve().parents[2]
GUIDE = ROOT / "docs" / "teaching.md"
TIMES = ROOT / "docs" / "notebook_times.json"
SECTION_RE = re.compile(
    r"(<!-- BEGIN GENERATED: (?P<name>[a-z-]+) -->\n)(?P<body>.*?)(<!-- END GENERATED: (?P=name) -->)",
    re.S,
)
WORDS_PER_MINUTE = 150  # technical text with equations (careful reading, not skimming)
MINUTES_PER_CODE_CELL = 0.5  # read it, run it, look at what it printed or drew
MINUTES_PER_EXERCISE = {"compute": 6, "concept": 4, "implement": 20, "assemble": 40, "written": 8}


def _title(nb: nbformat.NotebookNode, fallback: str) -> str:
    first = nb.cells[0].source.split("\n", 1)[0] if nb.cells else ""
    return first.lstrip("# ").strip() or fallback


def _words(nb: nbformat.NotebookNode) -> int:
    skip = {ex.solution_index for ex in find_exercises(nb)}
    text = " ".join(
        c.source for i, c in enumerate(nb.cells) if c.cell_type == "markdown" and i not in skip
    )
    text = re.sub(r"\$[^$]*\$", " x ", text)  # a formula reads like a word or two
    return len(re.findall(r"[A-Za-z0-9]+", text))


def estimate_minutes(nb: nbformat.NotebookNode) -> tuple[int, int]:
    """``(reading, working)`` minutes a learner needs for notebook ``nb``.

    Reading: the Markdown's words (solutions excluded) at ``WORDS_PER_MINUTE``, plus
    ``MINUTES_PER_CODE_CELL`` for each code cell.  Working: ``MINUTES_PER_EXERCISE`` by kind
    (a by-hand computation, a conceptual choice, a function to write, a whole algorithm to
    assemble and debug), summed.  Rounded up to
    5 minutes.  These are planning figures, to be corrected with a class's own timings.
    """
    from pegtutor.exercises import registry

    exercises = registry()
    code = sum(
        1 for c in nb.cells if c.cell_type == "code" and not c.source.startswith("# Exercise")
    )
    reading = _words(nb) / WORDS_PER_MINUTE + MINUTES_PER_CODE_CELL * code
    working = sum(
        MINUTES_PER_EXERCISE[exercises[ex.key].kind]
        for ex in [*find_exercises(nb), *find_written(nb)]
    )
    return 5 * math.ceil(reading / 5), 5 * math.ceil(working / 5)


def _prerequisites(nb: nbformat.NotebookNode) -> str:
    head = nb.cells[0].source if nb.cells else ""
    match = re.search(r"^## Prerequisites\n(?P<body>.*?)(?=^## |\Z)", head, re.S | re.M)
    if not match:
        return "- (none listed)"
    # links between notebooks are relative to notebooks/; the guide lives in docs/
    return re.sub(r"\]\((\d\d_[\w-]+\.ipynb)", r"](../notebooks/\1", match["body"].strip())


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ").strip()


def generated_sections(
    notebooks: str | Path | None = None, times: dict[str, float] | None = None
) -> dict[str, str]:
    """The body of every generated section, by name (Markdown)."""
    from pegtutor.exercises import registry
    from pegtutor.exercises.guard import split_rule

    exercises = registry()
    times = {} if times is None else times
    rows = [
        "| notebook | exercises | points | run time | reading | working |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    prereq, table = (
        [],
        ["| exercise | key | kind | points | a wrong answer's hint |", "|---|---|---|---:|---|"],
    )
    total = {"n": 0, "points": 0, "run": 0.0, "read": 0, "work": 0}
    for path in course_notebooks(notebooks):
        nb = nbformat.read(path, as_version=4)
        found = find_exercises(nb, path.name)
        asked = find_written(nb, path.name)
        points = sum(exercises[ex.key].points for ex in [*found, *asked])
        reading, working = estimate_minutes(nb)
        run = times.get(path.stem)
        run_text = f"{run:.0f} s" if run is not None else "not measured"
        rows.append(
            f"| [{path.stem}](../notebooks/{path.name}) | {len(found) + len(asked)} | {points} "
            f"| {run_text} "
            f"| {reading} min | {working} min |"
        )
        total["n"] += len(found) + len(asked)
        total["points"] += points
        total["run"] += run or 0.0
        total["read"] += reading
        total["work"] += working
        prereq.append(f"**{_title(nb, path.stem)}**\n\n{_prerequisites(nb)}\n")
        for ex in found:
            e = exercises[ex.key]
            kind = e.kind + (" (build it)" if ex.build_it and e.kind != "assemble" else "")
            table.append(f"| {ex.number} | `{ex.key}` | {kind} | {e.points} | {_cell(e.hint)} |")
        for w in asked:
            table.append(
                f"| {w.number} | `{w.key}` | written | {exercises[w.key].points} | graded by hand "
                "(the rubric is in the teacher's edition) |"
            )
    rows.append(
        f"| **course** | {total['n']} | {total['points']} | {total['run']:.0f} s "
        f"| {total['read']} min | {total['work']} min |"
    )
    build = [
        "| exercise | refuses (calling any of them scores 0) | may build on |",
        "|---|---|---|",
    ]
    for key, e in exercises.items():
        if e.kind not in ("implement", "assemble") or not e.refuses:
            continue
        refused = ", ".join(f"`{split_rule(r)[0]}`" for r in e.refuses)
        allowed = ", ".join(m if " " in m else f"`{m}`" for m in e.may_call) or "numpy, scipy"
        build.append(f"| `{key}` | {refused} | {allowed} |")
    return {
        "build-it": "\n".join(build) + "\n",
        "notebooks": "\n".join(rows) + "\n",
        "prerequisites": "\n".join(prereq),
        "exercises": "\n".join(table) + "\n",
    }


def _load_times(path: Path) -> dict[str, float]:
    return json.loads(path.read_text()) if path.is_file() else {}


def render_guide(
    text: str, notebooks: str | Path | None = None, times: dict[str, float] | None = None
) -> str:
    """``text`` with every generated section rewritten; ``ValueError`` if one is unknown."""
    sections = generated_sections(notebooks, _load_times(TIMES) if times is None else times)

    def replace(match: re.Match) -> str:
        name = match["name"]
        if name not in sections:
            raise ValueError(
                f"guide: unknown generated section {name!r}; known: {sorted(sections)}"
            )
        return match.group(1) + "\n" + sections[name] + "\n" + match.group(4)

    return SECTION_RE.sub(replace, text)


def update_guide(guide: str | Path | None = None, times: str | Path | None = None) -> Path:
    """Rewrite the generated sections of ``guide`` (default ``docs/teaching.md``) in place.

    ``times`` is the ``times.json`` of a grading run (``student -> notebook -> seconds``):
    each notebook's fastest run is stored in ``docs/notebook_times.json`` first.
    """
    guide = GUIDE if guide is None else Path(guide)
    if not guide.is_file():
        raise ValueError(f"guide: no such file {guide}")
    if times is not None:
        runs = json.loads(Path(times).read_text())
        best: dict[str, float] = dict(_load_times(TIMES))
        fresh: dict[str, float] = {}
        for per_notebook in runs.values():
            for name, seconds in per_notebook.items():
                fresh[name] = min(seconds, fresh.get(name, math.inf))
        best.update(fresh)
        write_text(TIMES, json.dumps(dict(sorted(best.items())), indent=2) + "\n")
    write_text(guide, render_guide(guide.read_text()))
    return guide
