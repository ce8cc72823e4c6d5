"""nbgrader as the course runs it: time limits, restored cell ids, capped outputs, the API.

:mod:`pegtutor.classroom.grading` grades a class; this module is the nbgrader machinery it
configures for each scratch course:

- :func:`make_config` -- the nbgrader configuration: the sources keep the course's own stubs,
  deleted graded cells come back with a cell id, every kernel optionally runs in a sandbox
  (:mod:`pegtutor.classroom.sandbox`), and autograding runs through
- ``TimedExecute`` (built by ``_timed_execute_class``) -- nbgrader's executor with a time
  limit for the whole notebook as well as for each cell, waiting for the kernel's replies in
  slices of a second, and
- ``CapOutputBytes`` -- :func:`cap_outputs`, every stored output cut to ``MAX_OUTPUT_BYTES``;
- :func:`make_api` -- nbgrader's API on a configuration (finding its ``alembic`` command).

nbgrader is imported only inside these functions: the course runs without it.  Taught
nowhere; described in ``docs/teaching.md`` ("Which tool does what").
"""

from __future__ import annotations

import json
import logging
import math
import os
import re
import shutil
import sys
import time
import warnings
from pathlib import Path
from queue import Empty

import nbformat

from pegtutor.classroom.gradebook import ASSIGNMENT

__all__ = [
    "MAX_OUTPUT_BYTES",
    "api_timed_class",
    "cap_outputs",
    "ignore_gradebook_autoflush_warning",
    "make_api",
    "make_config",
]

MAX_OUTPUT_BYTES = 2**20  # each stored output of a graded notebook (a figure fits, 10 MB not)


def _wait_in_slices(channel, step: float = 1.0) -> None:
    """Make ``channel.get_msg(timeout)`` (a kernel client's channel) wait in ``step`` slices.

    nbclient waits for a cell's reply in one poll of the whole cell timeout.  pyzmq's asyncio
    poller can miss the wake-up of a message that arrives just as it starts to wait (a ZeroMQ
    socket's file descriptor signals edges, not levels), and a fresh poll sees the message at
    once.  Graded under load, the reply to a cell that displays a widget was seen only when the
    300 s cell timeout ran out (no error: the reply was there all along), once per such cell;
    in slices, a missed wake-up costs at most ``step`` seconds.
    """
    get_msg = channel.get_msg

    async def sliced(timeout: float | None = None):
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            left = None if deadline is None else deadline - time.monotonic()
            try:
                return await get_msg(timeout=step if left is None else max(0.0, min(step, left)))
            except Empty:
                if left is not None and left <= step:
                    raise

    channel.get_msg = sliced


def _timed_execute_class():
    """nbgrader's ``Execute`` with a time limit for the whole notebook as well as each cell."""
    from typing import ClassVar

    from nbformat import NotebookNode
    from nbgrader.preprocessors import Execute
    from traitlets import Integer

    class TimedExecute(Execute):
        """Run cells until the notebook's budget is spent; the rest are marked as not run.

        Each cell may take ``timeout`` seconds (nbgrader interrupts it after that and goes on)
        and no longer than what is left of ``notebook_timeout``.  The kernel's replies are
        waited for in slices of a second (:func:`_wait_in_slices`).
        """

        notebook_timeout = Integer(600, help="seconds for the whole notebook").tag(config=True)
        measured: ClassVar[
            dict
        ] = {}  # notebook name -> seconds of the last run (read by the grader)

        def preprocess(self, nb, resources=None, km=None):
            self._started = time.monotonic()
            self._spent = False  # a cell was cut by the notebook's budget: run nothing more
            self._cell_timeout = self.timeout
            try:
                return super().preprocess(nb, resources, km=km)
            finally:
                name = (resources or {}).get("unique_key", "notebook")
                TimedExecute.measured[name] = round(time.monotonic() - self._started, 1)

        def preprocess_cell(self, cell, resources, index):
            # (here, not in async_start_new_kernel_client: nbclient's synchronous
            # start_new_kernel_client is bound to the base class's coroutine)
            if self.kc is not None and not getattr(self.kc, "_pegtutor_sliced", False):
                _wait_in_slices(self.kc.shell_channel)
                _wait_in_slices(self.kc.iopub_channel)
                self.kc._pegtutor_sliced = True
            left = self.notebook_timeout - (time.monotonic() - self._started)
            if cell.cell_type == "code" and (left <= 0 or self._spent):
                cell.outputs = [
                    NotebookNode(
                        output_type="error",
                        ename="NotebookTimeLimit",
                        evalue=f"not run: the notebook's time limit ({self.notebook_timeout} s) "
                        "was reached",
                        traceback=[],
                    )
                ]
                return cell, resources
            self.timeout = max(1, math.ceil(min(self._cell_timeout, left)))
            t0 = time.monotonic()
            try:
                return super().preprocess_cell(cell, resources, index)
            finally:
                if left < self._cell_timeout and time.monotonic() - t0 >= self.timeout:
                    self._spent = True  # interrupted at what was left of the budget

    return TimedExecute


def _overwrite_cells_class():
    """nbgrader's ``OverwriteCells``, giving every graded cell it puts back a cell id.

    When a student has deleted a graded cell, nbgrader 0.9 re-adds it from the gradebook as a
    cell without an ``id`` (``OverwriteCells.missing_cell_transform``), which nbformat 4.5
    requires: nbformat warns (``MissingIDFieldWarning``, "will become a hard error") at every
    validation of that notebook.  The restored cell gets ``restored-GRADE_ID``, unique because
    grade ids are.
    """
    from nbgrader.preprocessors import OverwriteCells

    class OverwriteCellsWithIds(OverwriteCells):
        def missing_cell_transform(self, source_cell, max_score, is_solution=False, is_task=False):
            cell = super().missing_cell_transform(
                source_cell, max_score, is_solution=is_solution, is_task=is_task
            )
            if "id" not in cell:
                cell["id"] = re.sub(r"[^A-Za-z0-9_-]", "-", f"restored-{source_cell.name}")[:64]
            return cell

    return OverwriteCellsWithIds


def make_config(root: Path, cell_timeout: int, notebook_timeout: int, sandbox=None):
    """nbgrader's configuration for the course folder ``root`` (limits in seconds; ``sandbox``
    a :class:`pegtutor.classroom.sandbox.Sandbox` every kernel runs in, or None)."""
    from nbconvert.preprocessors import ClearMetadataPreprocessor
    from nbgrader.preprocessors import (
        AssignLatePenalties,
        CheckCellMetadata,
        IgnorePattern,
        LimitOutput,
        SaveAutoGrades,
    )
    from traitlets.config import Config

    timed = _timed_execute_class()
    c = Config()
    c.CourseDirectory.root = str(root)
    c.CourseDirectory.course_id = ASSIGNMENT
    c.CourseDirectory.db_url = f"sqlite:///{root / 'gradebook.db'}"
    # the sources already hold the stubs the students get: nbgrader's ClearSolutions would
    # record its own generic stub instead.  (nbgrader's release/ is not handed out: it also
    # clears every output, figures included; `classroom student` keeps them.)
    from nbgrader.converters import GenerateAssignment
    from nbgrader.preprocessors import ClearSolutions

    c.GenerateAssignment.preprocessors = [
        p
        for p in GenerateAssignment.class_traits()["preprocessors"].default()
        if p is not ClearSolutions
    ]
    c.OverwriteCells.add_missing_cells = True
    from nbgrader.converters import Autograde
    from nbgrader.preprocessors import OverwriteCells

    restore = _overwrite_cells_class()
    c.Autograde.sanitize_preprocessors = [
        restore if p is OverwriteCells else p
        for p in Autograde.class_traits()["sanitize_preprocessors"].default()
    ]
    c.Execute.timeout = int(cell_timeout)
    c.Execute.interrupt_on_timeout = True
    # on a busy machine the last outputs of a cell can arrive late: wait for them, and do not
    # fail the whole notebook when they do not come (errors are recorded from the kernel's
    # reply anyway, so a failing graded cell still scores 0)
    c.Execute.iopub_timeout = 30
    c.Execute.raise_on_iopub_timeout = False
    c.TimedExecute.timeout = int(cell_timeout)
    c.TimedExecute.notebook_timeout = int(notebook_timeout)
    if sandbox is not None:  # every kernel in bubblewrap (pegtutor.classroom.sandbox)
        from pegtutor.classroom.sandbox import kernel_manager_class

        c.TimedExecute.kernel_manager_class = kernel_manager_class(sandbox)
    c.Autograde.autograde_preprocessors = [
        timed,
        _capped_output_class(MAX_OUTPUT_BYTES),
        IgnorePattern,
        ClearMetadataPreprocessor,
        LimitOutput,
        SaveAutoGrades,
        AssignLatePenalties,
        CheckCellMetadata,
    ]
    return c


def ignore_gradebook_autoflush_warning() -> None:
    """Silence SQLAlchemy's "add operation ... will not proceed" from nbgrader's gradebook.

    nbgrader 0.9's ``Gradebook.add_submission`` builds a new submission with its notebooks,
    grades and comments, reads ``submission.assignment.notebooks`` (which autoflushes the
    session) and only then calls ``db.add(submission)``.  SQLAlchemy 2 warns at that flush
    that the not-yet-added submission is not added along the assignment's and student's
    back-references; the ``db.add`` a few lines later adds it with everything attached, so no
    grade is lost (the tests read every score back from the gradebook).  The warning is about
    nbgrader's order of calls, not about the submission being graded.
    """
    from sqlalchemy.exc import SAWarning

    warnings.filterwarnings(
        "ignore",
        message=r"Object of type <Submitted\w+> not in session, add operation along .* will not proceed",
        category=SAWarning,
    )


def api_timed_class(api):
    """The :class:`TimedExecute` class the grader's configuration uses."""
    return api.config.Autograde.autograde_preprocessors[0]


def make_api(config):
    """nbgrader's API on ``config`` (a :func:`make_config`), its ``alembic`` command on PATH."""
    from nbgrader.apps import NbGraderAPI

    # nbgrader runs the `alembic` command of its environment: find it when that environment's
    # python was started without activating it
    here = str(Path(sys.executable).parent)
    if shutil.which("alembic") is None and shutil.which("alembic", path=here):
        os.environ["PATH"] = here + os.pathsep + os.environ.get("PATH", "")

    logging.getLogger("traitlets").setLevel(logging.WARNING)
    return NbGraderAPI(config=config)


def _cap(text: str, limit: int) -> str:
    data = text.encode("utf-8", "replace")
    if len(data) <= limit:
        return text
    kept = data[:limit].decode("utf-8", "ignore")
    return kept + f"\n[... {len(data) - limit} more bytes of output not kept (limit {limit})]\n"


def cap_outputs(nb: nbformat.NotebookNode, limit: int = MAX_OUTPUT_BYTES) -> int:
    """Cut every output of ``nb`` to at most ``limit`` bytes, in place; how many were cut.

    A stream's text or an error's message is cut at ``limit`` bytes (and says so); a rich
    output (a figure, HTML) of more than ``limit`` bytes is replaced by a sentence.  nbgrader's
    own limit counts lines, and one line of 10 MB is one line.
    """
    cut = 0
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            if out.get("output_type") == "stream":
                text = out.get("text", "")
                out["text"] = _cap(text, limit)
                cut += out["text"] is not text
            elif out.get("output_type") == "error":
                before = (out.get("evalue", ""), list(out.get("traceback", [])))
                out["evalue"] = _cap(str(before[0]), limit)
                lines, left = [], limit
                for line in before[1]:
                    if left <= 0:
                        lines.append("[... traceback not kept]")
                        break
                    lines.append(_cap(str(line), left))
                    left -= len(str(line).encode("utf-8", "replace"))
                out["traceback"] = lines
                cut += (out["evalue"], lines) != before
            elif "data" in out:
                for mime, value in list(out["data"].items()):
                    size = len(json.dumps(value).encode())
                    if size > limit:
                        del out["data"][mime]
                        out["data"]["text/plain"] = (
                            f"[an output of {size} bytes ({mime}) not kept: limit {limit}]"
                        )
                        cut += 1
    return cut


def _capped_output_class(limit: int):
    from nbconvert.preprocessors import Preprocessor
    from traitlets import Bool

    class CapOutputBytes(Preprocessor):
        """Cut each stored output to ``limit`` bytes (:func:`cap_outputs`)."""

        enabled = Bool(True)  # (nbconvert's preprocessors are off unless enabled)

        def preprocess(self, nb, resources):
            cap_outputs(nb, limit)
            return nb, resources

    return CapOutputBytes
