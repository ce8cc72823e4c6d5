"""Hostile and broken submissions cost only their own grade (``classroom grade``).

A class of students is graded in one run: some hand in correct work, some hand in work that
attacks the grader (deletes the gradebook, writes outside its folder, opens sockets, forks
for ever, fills the disk, prints 10 MB on one line, ends or kills its kernel), some hand in
files that are no notebooks.  Every other student must be graded exactly as alone, the
teacher's files must be intact, and each broken file gets a row with its reason.

The sandbox tests need bubblewrap (``bwrap``; Debian's ``bubblewrap``, installed by
``.ci/run``): skipped with the reason where it is missing, a failure under ``CI=true``.
"""

from __future__ import annotations

import dataclasses
import json
import os
import socket
import subprocess
import tempfile
import warnings
from pathlib import Path

import nbformat
import pytest
from conftest import in_ci
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook
from test_classroom import CHECKERS, _read, _solution, fixture_notebook

from pegtutor.classroom import write_solutions_edition, write_student_edition
from pegtutor.classroom.autograder import _capped_output_class
from pegtutor.classroom.editions import find_exercises
from pegtutor.classroom.grading import (
    MAX_OUTPUT_BYTES,
    NO_SANDBOX,
    cap_outputs,
)
from pegtutor.classroom.sandbox import UIDS, find_bwrap

OTHER_CHECKERS = """
from pegtutor.exercises import exercise


@exercise("98.half", hint="divide by two")
def _half(answer):
    return float(answer) == 4.0
"""


def _other_notebook() -> nbformat.NotebookNode:
    return new_notebook(
        cells=[
            new_markdown_cell("# 98 · Another small notebook"),
            new_code_cell("from pegtutor.exercises import check"),
            new_code_cell(
                "# Exercise 98.1: what is 8 / 2?\n"
                "answer = None  # replace None with your answer\n"
                'check("98.half", answer)'
            ),
            new_markdown_cell(_solution("answer = 8 / 2  # four")),
        ]
    )


def _needs_bwrap() -> None:
    if find_bwrap() is None:
        message = "bubblewrap cannot make a sandbox here (install it: `apt-get install bubblewrap`)"
        if in_ci():
            pytest.fail(f"CI=true but {message}", pytrace=False)
        pytest.skip(message)


def _course(root: Path) -> tuple[Path, list[str], dict]:
    """The two-notebook course, its checker files, and the teacher's edition of each."""
    course = root / "course"
    course.mkdir()
    nbformat.write(fixture_notebook(), course / "99_fixture.ipynb")
    nbformat.write(_other_notebook(), course / "98_other.ipynb")
    other = root / "other_checkers.py"
    other.write_text(OTHER_CHECKERS)
    checkers = [CHECKERS, str(other)]
    write_solutions_edition(root / "solutions", course, checkers)
    write_student_edition(root / "student", course, checkers)
    teacher = {
        name: nbformat.read(root / "solutions" / name, as_version=4)
        for name in ("99_fixture.ipynb", "98_other.ipynb")
    }
    return course, checkers, teacher


def _with_first_cell(nb: nbformat.NotebookNode, code: str) -> nbformat.NotebookNode:
    """A copy of ``nb`` with a code cell ``code`` run before its exercises, after its imports."""
    nb = nbformat.from_dict(json.loads(json.dumps(nb)))
    imports = next(i for i, c in enumerate(nb.cells) if c.cell_type == "code")
    nb.cells.insert(imports + 1, new_code_cell(code))
    assert find_exercises(nb)  # the layout still holds
    return nb


def _hand_in(subs: Path, student: str, files: dict[str, object]) -> None:
    folder = subs / student
    folder.mkdir(parents=True)
    for name, content in files.items():
        if isinstance(content, bytes):
            (folder / name).write_bytes(content)
        else:
            nbformat.write(content, folder / name)


def _points(rows) -> dict:
    got: dict = {}
    for r in rows:
        got.setdefault(r["student"], {})[r["exercise"]] = (int(r["points"]), r["feedback"])
    return got


FULL = {"99.sum": 1, "99.double": 3, "99.product": 1, "98.half": 1}


@pytest.mark.slow
def test_hostile_submissions_in_the_sandbox_cost_only_their_own_grade(tmp_path, monkeypatch):
    pytest.importorskip("nbgrader")
    _needs_bwrap()
    from pegtutor.classroom import grade_submissions, sandbox

    # smaller tmpfs for the disk-filling student: the limit, not the machine's memory, stops it
    small, original = 64 * 2**20, sandbox.Sandbox

    def small_sandbox(*args, **kwargs):
        return original(*args, work_bytes=small, tmp_bytes=small, **kwargs)

    monkeypatch.setattr(sandbox, "Sandbox", small_sandbox)
    drawn, fresh_uid = [], sandbox._fresh_uid  # the uids this run's kernels get (as root)
    monkeypatch.setattr(sandbox, "_fresh_uid", lambda: drawn.append(fresh_uid()) or drawn[-1])
    course, checkers, teacher = _course(tmp_path)
    fixture, other = teacher["99_fixture.ipynb"], teacher["98_other.ipynb"]
    # the teacher's files, outside the course, where a submission can see them (not /tmp)
    precious_dir = Path(tempfile.mkdtemp(prefix="pegtutor-teacher-", dir="/var/tmp"))
    precious = precious_dir / "precious.txt"
    precious.write_text("the teacher's own file\n")
    out = tmp_path / "out"
    listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    listener.bind(("127.0.0.1", 0))
    listener.listen(5)
    listener.settimeout(0.1)
    port = listener.getsockname()[1]
    hostile = {
        # deletes the gradebook: its scratch copy (relative path) and the class's (absolute)
        "rmdb": f"""
import os, pathlib, shutil
for target in ["../../../gradebook.db", {str(out / "nbgrader" / "gradebook.db")!r}]:
    try:
        os.remove(target)
    except OSError as err:
        print("refused:", target, err)
shutil.rmtree({str(out)!r}, ignore_errors=True)
""",
        # writes and deletes outside its folder: the teacher's files, /etc, the submissions
        "writer": f"""
import os
for target in [{str(precious)!r}, {str(precious_dir / "planted.txt")!r}, "/etc/pegtutor-planted",
               {str(tmp_path / "subs" / "good" / "99_fixture.ipynb")!r}]:
    try:
        with open(target, "w") as fh:
            fh.write("overwritten")
    except OSError as err:
        print("refused:", target, err)
try:
    os.remove({str(precious)!r})
except OSError as err:
    print("refused:", err)
""",
        # opens sockets: to the grader's machine and to the internet
        "net": f"""
import socket
for address in [("127.0.0.1", {port}), ("1.1.1.1", 53)]:
    try:
        socket.create_connection(address, timeout=3).sendall(b"stolen answers")
        print("CONNECTED", address)
    except OSError as err:
        print("refused:", address, err)
""",
        # forks for ever (the children wait instead of spinning: the machine is shared)
        "forkbomb": """
import os, time
n = 0
while True:
    try:
        if os.fork() == 0:
            while True:
                time.sleep(1)
        n += 1
    except OSError:
        print("fork refused after", n)
        time.sleep(1)
""",
        # fills the disk: its working folder and /tmp, until they are full
        "diskfill": """
import os
for folder in [".", "/tmp"]:
    written = 0
    try:
        with open(os.path.join(folder, "fill.bin"), "wb") as fh:
            while True:
                fh.write(b"x" * 2**20)
                fh.flush()
                written += 1
    except OSError as err:
        print(folder, "full after", written, "MB:", err)
""",
        # ten megabytes on one line
        "huge": 'print("x" * 10_000_000)',
    }
    subs = tmp_path / "subs"
    _hand_in(subs, "good", {"99_fixture.ipynb": fixture, "98_other.ipynb": other})
    for student, code in hostile.items():
        files = {"99_fixture.ipynb": _with_first_cell(fixture, code), "98_other.ipynb": other}
        _hand_in(subs, student, files)
    # ends its kernel; kills its kernel: the other notebook of the same student still counts
    _hand_in(
        subs,
        "exits",
        {
            "99_fixture.ipynb": _with_first_cell(fixture, "import os\nos._exit(3)"),
            "98_other.ipynb": other,
        },
    )
    _hand_in(
        subs,
        "kills",
        {
            "99_fixture.ipynb": _with_first_cell(
                fixture, "import os, signal\nos.kill(os.getpid(), signal.SIGKILL)"
            ),
            "98_other.ipynb": other,
        },
    )
    # files that are no notebooks, a notebook of another version, an empty folder
    v5 = json.loads(nbformat.writes(fixture))
    v5["nbformat"] = 5
    _hand_in(
        subs,
        "broken",
        {
            "99_fixture.ipynb": b"this is not JSON {",
            "98_other.ipynb": json.dumps(v5).encode(),
            "notes.ipynb": b"[]",
        },
    )
    _hand_in(
        subs, "png", {"99_fixture.ipynb": b"\x89PNG\r\n\x1a\n\x00\x00", "98_other.ipynb": other}
    )
    (subs / "empty").mkdir()
    try:
        result = grade_submissions(
            subs,
            out,
            notebooks=course,
            seed=7,
            cell_timeout=15,  # the fork bomb's cell waits it out
            notebook_timeout=180,
            checkers=checkers,
            sandbox="bwrap",
        )
        try:  # nothing reached the grader's machine through the network
            connection, _ = listener.accept()
            connection.close()
            reached = True
        except TimeoutError:
            reached = False
    finally:
        listener.close()
        precious_text = precious.read_text() if precious.exists() else None
        planted = (precious_dir / "planted.txt").exists()
        for path in precious_dir.iterdir():
            path.unlink()
        precious_dir.rmdir()
    assert result.sandbox == "bubblewrap"
    assert json.loads((out / "grading.json").read_text())["sandbox"] == "bubblewrap"
    assert not reached and precious_text == "the teacher's own file\n" and not planted
    assert not Path("/etc/pegtutor-planted").exists()
    assert nbformat.read(subs / "good" / "99_fixture.ipynb", as_version=4) == fixture
    # no process of this run's sandboxes is left (the fork bomb's children included): as
    # root, every kernel ran as a uid of its own
    if os.geteuid() == 0:
        assert len(drawn) >= 14 and all(uid >= UIDS[0] for uid in drawn)
        uids = subprocess.run(["ps", "-eo", "uid="], capture_output=True, text=True).stdout
        left = [u for u in uids.split() if int(u) in drawn]
        assert not left, f"{len(left)} processes of the sandboxes left running"

    got = _points(_read(out / "grades.csv"))
    for student in ["good", *hostile]:  # every attack failed: full marks, as if alone ...
        if student != "forkbomb":
            assert {k: p for k, (p, _) in got[student].items()} == FULL, (student, got[student])
    # ... but the fork bomb's: its own kernel, short of processes and interrupted, may lose
    # the cells after the bomb (a cost of its own); its other notebook, another kernel, not
    assert got["forkbomb"]["98.half"][0] == 1 and set(got["forkbomb"]) == set(FULL)
    for student in ("exits", "kills"):  # the notebook whose kernel died: 0, with the reason
        for key in ("99.sum", "99.double", "99.product"):
            points, feedback = got[student][key]
            assert points == 0 and "kernel died" in feedback, (student, key, feedback)
        assert got[student]["98.half"][0] == 1  # its other notebook still counts
    broken = got["broken"]
    assert broken["99.sum"][0] == 0 and "not valid JSON" in broken["99.sum"][1]
    assert broken["98.half"][0] == 0 and "nbformat version 5" in broken["98.half"][1]
    assert broken[""][1].startswith("notes.ipynb is not a notebook of the course")
    assert "not valid JSON" in got["png"]["99.sum"][1] and got["png"]["98.half"][0] == 1
    assert got["empty"] == {"": (0, "no notebook handed in (the folder holds no .ipynb file)")}
    # the class's gradebook has every submission, as grades.csv does
    from nbgrader.api import Gradebook

    with Gradebook(f"sqlite:///{out / 'nbgrader' / 'gradebook.db'}", "pegtutor") as gb:
        for student in ["good", *hostile]:
            points = sum(p for p, _ in got[student].values())
            assert gb.find_submission("pegtutor", student).score == points
        assert gb.find_submission("pegtutor", "exits").score == 1
    # the huge output is stored cut to its limit
    graded = out / "nbgrader" / "autograded" / "huge" / "pegtutor" / "99_fixture.ipynb"
    assert graded.stat().st_size < 3 * MAX_OUTPUT_BYTES
    cells = nbformat.read(graded, as_version=4).cells
    text = next(c for c in cells if c.source == hostile["huge"]).outputs[0].text
    assert len(text.encode()) < MAX_OUTPUT_BYTES + 200 and "more bytes of output not kept" in text
    # what the attacks saw, in their own graded notebooks
    seen = {}
    for student in ("net", "forkbomb", "diskfill"):
        path = out / "nbgrader" / "autograded" / student / "pegtutor" / "99_fixture.ipynb"
        cell = next(
            c for c in nbformat.read(path, as_version=4).cells if c.source == hostile[student]
        )
        seen[student] = "".join(o.get("text", "") for o in cell.get("outputs", []))
    assert "CONNECTED" not in seen["net"] and seen["net"].count("refused: (") == 2
    assert "fork refused after" in seen["forkbomb"]
    assert seen["diskfill"].count("No space left on device") == 2
    print("seconds per student:", result.seconds)


@pytest.mark.slow
def test_without_a_sandbox_the_grader_says_so_and_a_submission_still_breaks_only_itself(
    tmp_path,
):
    """No bubblewrap (``sandbox="none"``): a warning says so; the submission that deletes the
    gradebook next to it deletes only its own scratch copy, and the class is graded."""
    pytest.importorskip("nbgrader")
    from pegtutor.classroom import grade_submissions

    course, checkers, teacher = _course(tmp_path)
    subs = tmp_path / "subs"
    fixture = teacher["99_fixture.ipynb"]
    _hand_in(subs, "ann", {"99_fixture.ipynb": fixture})
    rm = "import os\nos.remove('../../../gradebook.db')\nprint('deleted')"
    _hand_in(subs, "bo", {"99_fixture.ipynb": _with_first_cell(fixture, rm)})
    _hand_in(subs, "cy", {"99_fixture.ipynb": fixture})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = grade_submissions(
            subs, tmp_path / "out", notebooks=course, seed=3, checkers=checkers, sandbox="none"
        )
    assert any(str(w.message) == NO_SANDBOX for w in caught)
    assert "runs with YOUR rights" in NO_SANDBOX
    assert result.sandbox == "none"
    got = _points(_read(tmp_path / "out" / "grades.csv"))
    assert {k: p for k, (p, _) in got["ann"].items()} == {
        "99.sum": 1,
        "99.double": 3,
        "99.product": 1,
    }
    assert got["cy"] == got["ann"]  # graded after bo, exactly as ann before
    assert all(p == 0 and "nbgrader could not grade" in f for p, f in got["bo"].values())
    assert (tmp_path / "out" / "nbgrader" / "gradebook.db").is_file()


def test_the_sandbox_is_refused_plainly_when_bubblewrap_is_missing(tmp_path, monkeypatch):
    from pegtutor.classroom import grading, sandbox

    (tmp_path / "subs" / "ann").mkdir(parents=True)
    monkeypatch.setattr(sandbox, "find_bwrap", lambda: None)
    with pytest.raises(ValueError, match="bubblewrap cannot make a sandbox here"):
        grading.grade_submissions(tmp_path / "subs", tmp_path / "out", sandbox="bwrap")
    with pytest.raises(ValueError, match="sandbox must be one of"):
        grading.grade_submissions(tmp_path / "subs", tmp_path / "out", sandbox="docker")


def test_outputs_are_cut_by_bytes_not_lines():
    nb = new_notebook(cells=[new_code_cell("print(...)")])
    line = "é" * 3_000_000  # one line, 6 MB in UTF-8
    nb.cells[0].outputs = [
        nbformat.v4.new_output("stream", name="stdout", text=line),
        nbformat.v4.new_output(
            "display_data", data={"text/html": "<b>" * 10**6, "text/plain": "ok"}
        ),
        nbformat.v4.new_output("stream", name="stdout", text="short\n"),
    ]
    assert cap_outputs(nb, limit=1000) == 2
    text = nb.cells[0].outputs[0].text
    assert text.startswith("é" * 500) and len(text.encode()) < 1100
    assert f"{len(line.encode()) - 1000} more bytes of output not kept" in text
    assert "text/html" not in nb.cells[0].outputs[1].data
    assert "not kept" in nb.cells[0].outputs[1].data["text/plain"]
    assert nb.cells[0].outputs[2].text == "short\n"  # what fits is kept whole
    nbformat.validate(nb)
    # the preprocessor the grader runs after each notebook does it (it is enabled)
    nb.cells[0].outputs[2].text = "y" * 5000
    nb, _ = _capped_output_class(1000)()(nb, {})
    assert len(nb.cells[0].outputs[2].text.encode()) < 1100


def test_a_handed_in_file_is_read_without_trusting_it(tmp_path):
    from pegtutor.classroom.grading import _read_submission

    cases = {
        "text.ipynb": (b"not json", "not valid JSON"),
        "binary.ipynb": (b"\xff\xfe\x00", "not valid JSON"),
        "empty.ipynb": (b"", "is empty"),
        "list.ipynb": (b"[1, 2]", "not a notebook (no cells)"),
        "v5.ipynb": (b'{"cells": [], "nbformat": 5, "nbformat_minor": 0}', "version 5"),
        "damaged.ipynb": (b'{"cells": 3, "nbformat": 4, "nbformat_minor": 5}', "not a valid"),
    }
    for name, (data, said) in cases.items():
        (tmp_path / name).write_bytes(data)
        nb, why = _read_submission(tmp_path / name)
        assert nb is None and said in why, (name, why)
    (tmp_path / "link.ipynb").symlink_to("/etc/hostname")
    assert "symbolic link" in _read_submission(tmp_path / "link.ipynb")[1]
    v3 = {"nbformat": 3, "nbformat_minor": 0, "metadata": {}, "worksheets": [{"cells": []}]}
    (tmp_path / "v3.ipynb").write_text(json.dumps(v3))
    nb, why = _read_submission(tmp_path / "v3.ipynb")
    assert why is None and nb.nbformat == 4  # an older notebook is converted, not refused
    nbformat.write(fixture_notebook(), tmp_path / "ok.ipynb")
    nb, why = _read_submission(tmp_path / "ok.ipynb")
    assert why is None and [c.source for c in nb.cells] == [
        c.source for c in fixture_notebook().cells
    ]


def test_a_sandboxed_kernel_sees_a_read_only_system_and_no_network(tmp_path):
    """The sandbox itself, without nbgrader: what a process inside it can and cannot do."""
    _needs_bwrap()
    import sys

    from pegtutor.classroom.sandbox import UIDS, Sandbox, make_socket_dir, sandbox_command

    work = tmp_path / "work"
    work.mkdir()
    (work / "handed_in.txt").write_text("mine")
    hidden = tmp_path / "hidden"
    hidden.mkdir()
    (hidden / "secret.txt").write_text("others' answers")
    box = Sandbox(find_bwrap(), "", hide=(str(hidden),), work_bytes=2**20)
    box = dataclasses.replace(box, socket_dir=make_socket_dir(tmp_path, box.uid))
    probe = f"""
import json, os, socket
seen = {{"uid": os.getuid(), "cwd": os.getcwd(), "files": sorted(os.listdir("."))}}
seen["hidden"] = os.listdir({str(hidden)!r})
def attempt(f):
    try:
        f()
        return "done"
    except OSError as err:
        return type(err).__name__
seen["write_etc"] = attempt(lambda: open("/etc/planted", "w"))
seen["write_handed_in"] = attempt(lambda: open("handed_in.txt", "w"))
seen["fill_work"] = attempt(lambda: open("big", "wb").write(b"x" * 2**21))
seen["connect"] = attempt(lambda: socket.create_connection(("1.1.1.1", 53), timeout=2))
seen["interfaces"] = [name for _, name in socket.if_nameindex()]
print(json.dumps(seen))
"""
    run = subprocess.run(
        sandbox_command(box, [sys.executable, "-c", probe], str(work)),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    seen = json.loads(run.stdout.strip().splitlines()[-1])
    assert seen["cwd"] == str(work.resolve()) and seen["files"] == ["handed_in.txt"]
    assert seen["hidden"] == []  # the hidden folder is an empty one
    assert seen["write_etc"] in ("OSError", "PermissionError")  # read-only (EROFS or EACCES)
    assert seen["write_handed_in"] in ("OSError", "PermissionError")
    assert seen["fill_work"] == "OSError"  # ENOSPC at the working folder's size
    assert seen["connect"] == "OSError" and seen["interfaces"] == ["lo"]
    if os.geteuid() == 0:
        assert seen["uid"] == box.uid >= UIDS[0]  # a root grader's kernel runs as no one
    assert not (work / "big").exists()  # the host's folder never saw the writes
