"""Shared pytest hooks.

Browser tests (marked ``@pytest.mark.browser``) need a Chrome/Chromium executable.  On a
learner's machine without one they are *skipped* with a reason that says how to install it,
so the README's ``pytest`` passes there; under CI (``CI=true``, where ``.ci/run`` installs
Chromium) a missing browser is a *failure*, so nothing is hidden.

Before anything starts, numpy's and OpenBLAS's CPU code paths are pinned in the environment
that pytest's workers and every notebook kernel inherit (``pegtutor/numerics.py``), so the
stored notebook outputs reproduce on AVX-512 machines and AVX2-only ones alike.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from pegtutor.numerics import pin_numerics  # imports no numpy: the pins come first

pin_numerics()

INSTALL_HINT = (
    "On Debian/Ubuntu install it with `sudo apt-get update && sudo apt-get install -y chromium`, "
    "or point PEGTUTOR_CHROMIUM at a Chrome/Chromium executable."
)


# the flags every browser test starts Chromium with (headless, no network of its own)
CHROMIUM_FLAGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]


def find_chromium() -> str | None:
    """The Chromium the browser tests use: ``$PEGTUTOR_CHROMIUM``, else ``chromium`` on PATH.

    Returns None when neither names an existing file.  A set but wrong ``PEGTUTOR_CHROMIUM``
    is not silently replaced by another browser.
    """
    configured = os.environ.get("PEGTUTOR_CHROMIUM")
    if configured:
        return configured if Path(configured).is_file() else None
    for candidate in (shutil.which("chromium"), "/usr/bin/chromium"):
        if candidate and Path(candidate).is_file():
            return candidate
    return None


def in_ci() -> bool:
    """Whether we run under CI (``CI`` set to a true value, as CI services and .ci/run do)."""
    return os.environ.get("CI", "").strip().lower() in {"1", "true", "yes"}


def pytest_runtest_setup(item: pytest.Item) -> None:
    if item.get_closest_marker("browser") is None:
        return
    if find_chromium() is not None:
        return
    message = f"no Chromium found for the browser tests. {INSTALL_HINT}"
    if in_ci():
        pytest.fail(f"CI=true but {message}", pytrace=False)
    pytest.skip(message)


@pytest.fixture(scope="session")
def chromium_path() -> str:
    """The Chromium executable for browser tests (the setup hook above has checked it exists)."""
    path = find_chromium()
    if path is None:  # only reached by a test that uses the fixture without the marker
        pytest.skip(f"no Chromium found. {INSTALL_HINT}")
    return path


#: The tests a plain ``pip install -r environment.txt && pytest`` skips, by group: a text of
#: the skip reason that marks the group, what the group tests, and the command that runs it.
#: ``.ci/run`` installs all of them (and fails a browser or web-site test that would skip).
SKIPPED_GROUPS = (
    ("no Chromium found", "browser tests (JupyterLab and the web site in Chromium)", INSTALL_HINT),
    (
        "the site builder is not installed",
        "the web site's build",
        'pip install -e ".[book]"',
    ),
    ("could not import 'nbgrader'", "grading with nbgrader", 'pip install -e ".[classroom]"'),
    ("could not import 'dask", "seeds on a Dask cluster", 'pip install -e ".[distributed]"'),
)
#: The one command that installs what CI runs (Chromium aside): then ``pytest`` skips nothing.
EVERYTHING = 'pip install -e ".[distributed,book,classroom]"'


def skipped_groups(reports) -> list[tuple[str, str, int]]:
    """``(group, command, count)`` for each group of :data:`SKIPPED_GROUPS` with skipped tests,
    then ``("other", reasons, count)`` for skips of no group."""
    counts = dict.fromkeys(range(len(SKIPPED_GROUPS)), 0)
    other: dict[str, int] = {}
    for report in reports:
        text = str(report.longrepr)
        for k, (marker, _, _) in enumerate(SKIPPED_GROUPS):
            if marker in text:
                counts[k] += 1
                break
        else:
            reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else text
            reason = reason.removeprefix("Skipped: ")
            other[reason] = other.get(reason, 0) + 1
    rows = [(SKIPPED_GROUPS[k][1], SKIPPED_GROUPS[k][2], n) for k, n in counts.items() if n]
    if other:
        rows.append(("other", "; ".join(sorted(other)), sum(other.values())))
    return rows


def pytest_terminal_summary(terminalreporter, exitstatus, config) -> None:
    """Say once, at the end of the run, which groups of tests were skipped and the command that
    runs each (issue 40: the README's plain ``pytest`` skips the web site and grading)."""
    rows = skipped_groups(terminalreporter.stats.get("skipped", []))
    if not rows:
        return
    terminalreporter.write_sep("-", "skipped tests, by group")
    for group, command, count in rows:
        if group == "other":
            terminalreporter.write_line(f"{count} other test(s) skipped: {command}")
        else:
            terminalreporter.write_line(
                f"{count} test(s) of {group} skipped; to run them: {command}"
            )
    if any(group != "other" for group, _, _ in rows):
        terminalreporter.write_line(
            f"Everything CI runs: {EVERYTHING} && pytest (with Chromium installed)."
        )


def pytest_collection_modifyitems(config, items) -> None:
    """Keep each file's tests together under ``pytest -n`` (``--dist loadgroup``), and start
    the longest tests first.

    A notebook's cells share one kernel and must run in order on one worker, and a module's
    fixtures (the built web site, a JupyterLab server) are set up once per worker that runs
    its tests: so every test goes to the worker of its file, unless it names a group of its
    own (``@pytest.mark.xdist_group``, as the two halves of the teacher's grading do).  Tests
    marked ``schedule_first`` go to the front, then the notebooks (20-130 s each under nbval),
    then the rest, in collection order; with ``--no-loadscope-reorder`` the workers take the
    groups in this order.  So the two long gradings start one on each core instead of both at
    the end on one, and the many short test files, not a notebook collected last, fill the
    end of the run, where one worker would otherwise wait for the other.
    """

    def rank(item) -> int:
        if item.get_closest_marker("schedule_first") is not None:
            return 0
        return 1 if item.path.suffix == ".ipynb" else 2

    items.sort(key=rank)  # stable: a notebook's cells keep their order
    if not config.pluginmanager.hasplugin("xdist"):
        return
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(str(item.path)))
