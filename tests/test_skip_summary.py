"""pytest's summary names each skipped group of tests with the command that runs it (issue 40).

Run in a child pytest on a planted test file: one test per group skips as the real ones do
(the same reasons, from ``pytest.importorskip`` and the fixtures), one for no group, one passes.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from conftest import EVERYTHING, INSTALL_HINT

PLANTED = """
import pytest

def test_book():
    pytest.skip('the site builder is not installed: pip install -e ".[book]"')

def test_grading():
    pytest.importorskip("nbgrader_is_not_here_" + "x", reason=None)

def test_grading_real_reason():
    pytest.skip("could not import 'nbgrader': No module named 'nbgrader'")

def test_browser():
    pytest.skip("no Chromium found for the browser tests. ...")

def test_other():
    pytest.skip("the kill test forks")

def test_runs():
    pass
"""


def test_the_summary_lists_each_skipped_group_with_its_command(tmp_path):
    (tmp_path / "test_planted.py").write_text(PLANTED)
    conftest = Path(__file__).with_name("conftest.py")
    (tmp_path / "conftest.py").write_text(conftest.read_text())
    run = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "no:xdist",
         "-o", "addopts=", str(tmp_path)],
        capture_output=True, text=True, cwd=tmp_path, timeout=120,
    )  # fmt: skip
    out = run.stdout
    assert "1 passed, 5 skipped" in out, out
    summary = out[out.index("skipped tests, by group") :]
    assert (
        '1 test(s) of the web site\'s build skipped; to run them: pip install -e ".[book]"'
        in summary
    )
    assert 'of grading with nbgrader skipped; to run them: pip install -e ".[classroom]"' in summary
    assert (
        f"1 test(s) of browser tests (JupyterLab and the web site in Chromium) skipped; to run them: {INSTALL_HINT}"
        in summary
    )
    # the made-up module's skip is not nbgrader's: it is "other", with its reason
    assert "2 other test(s) skipped:" in summary and "the kill test forks" in summary
    assert f"Everything CI runs: {EVERYTHING} && pytest" in summary
