"""The notebooks as a learner meets them: JupyterLab driven by a real (headless) Chromium.

The test starts JupyterLab as the README does, ``jupyter lab notebooks/00_welcome.ipynb`` from
the folder above ``notebooks/`` (so ``notebooks/`` is the server's root and nothing above it
can be opened), on a *copy* of ``notebooks/`` (so JupyterLab's autosave can never touch the
stored notebooks) and on a free localhost port with a random token; it opens the notebooks in
Debian's Chromium through Playwright, runs all cells, and checks that

- as stored, before anything runs, no output shows a widget's text repr
  (``VBox(children=...)``): every panel shows the figure it was stored with (or, without one,
  its placeholder sentence), and no display equation is wider than its cell at 1280 px;
- the notation and references links of a notebook open their pages (Markdown Preview);
- opening a notebook and saving it in JupyterLab leaves the file byte for byte unchanged
  (``tools/run_notebook.py`` stores notebooks as JupyterLab saves them);
- no cell produced an error,
- once run, the notebook's panels rendered as live widgets, not as their text fallback,
- operating the panel (a slider in 00, a teleoperation button in 05) changes what is shown.

A screenshot of each notebook is saved in pytest's tmp dir.  Chromium is not downloaded by
Playwright: set ``PEGTUTOR_CHROMIUM`` or install Debian's ``chromium`` package.  Without one
the tests are skipped (and fail under ``CI=true``): see ``tests/conftest.py``.
"""

from __future__ import annotations

import difflib
import json
import os
import re
import secrets
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
from conftest import CHROMIUM_FLAGS

pytestmark = pytest.mark.browser

ROOT = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def lab(tmp_path_factory, chromium_path):
    """JupyterLab started as the README starts it, on a copy of the notebooks.

    Yields ``(base_url, token, served)``, ``served`` being the copy of ``notebooks/``, which
    is the server's root.
    """
    try:
        import playwright  # noqa: F401
    except ImportError:
        pytest.fail("playwright is not installed: pip install -r environment.txt", pytrace=False)
    work = tmp_path_factory.mktemp("lab")
    served = work / "notebooks"
    shutil.copytree(ROOT / "notebooks", served)
    # no news or update checks: they would reach for the network and pop up over the notebook
    notification = work / "settings" / "@jupyterlab" / "apputils-extension"
    notification.mkdir(parents=True)
    (notification / "notification.jupyterlab-settings").write_text(
        '{"fetchNews": "false", "checkForUpdates": false}'
    )
    # render every cell, not only those in view, so the tests can read every output
    tracker = work / "settings" / "@jupyterlab" / "notebook-extension"
    tracker.mkdir(parents=True)
    (tracker / "tracker.jupyterlab-settings").write_text('{"windowingMode": "none"}')
    port, token = _free_port(), secrets.token_hex(16)
    env = {
        **os.environ,
        "JUPYTER_CONFIG_DIR": str(work / "config"),
        "JUPYTER_RUNTIME_DIR": str(work / "runtime"),
    }
    as_root = ["--allow-root"] if hasattr(os, "geteuid") and os.geteuid() == 0 else []
    log = open(work / "jupyterlab.log", "w")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "jupyterlab",
            "--no-browser",
            "--ServerApp.ip=127.0.0.1",
            f"--ServerApp.port={port}",
            "--ServerApp.port_retries=0",
            f"--IdentityProvider.token={token}",
            "--LabApp.expose_app_in_browser=True",
            f"--LabApp.workspaces_dir={work / 'workspaces'}",
            f"--LabApp.user_settings_dir={work / 'settings'}",
            "--LabApp.news_url=",
            *as_root,
            # the README's `jupyter lab notebooks/00_welcome.ipynb`: no root_dir, the file's
            # folder becomes the server's root
            "notebooks/00_welcome.ipynb",
        ],
        stdout=log,
        stderr=subprocess.STDOUT,
        env=env,
        cwd=work,
    )
    base = f"http://127.0.0.1:{port}"
    deadline = time.time() + 90
    while True:
        try:
            urllib.request.urlopen(f"{base}/api/status?token={token}", timeout=2)
            break
        except OSError:
            if proc.poll() is not None or time.time() > deadline:
                log.flush()
                pytest.fail(f"JupyterLab did not start:\n{(work / 'jupyterlab.log').read_text()}")
            time.sleep(0.5)
    with urllib.request.urlopen(f"{base}/api/contents?token={token}", timeout=10) as reply:
        top = {item["name"] for item in json.load(reply)["content"]}
    assert "00_welcome.ipynb" in top and "notebooks" not in top, (
        f"the server's root is not notebooks/ as for a learner: {sorted(top)}"
    )
    yield base, token, served
    proc.terminate()
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
    log.close()


@pytest.fixture(scope="module")
def browser(tmp_path_factory, chromium_path):
    """A headless Chromium with a fresh, empty profile."""
    from playwright.sync_api import sync_playwright

    profile = tmp_path_factory.mktemp("chromium-profile")
    with sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            str(profile),
            executable_path=chromium_path,
            headless=True,
            args=CHROMIUM_FLAGS,
            viewport={"width": 1280, "height": 1600},
        )
        yield context
        context.close()


RUN_ALL = """
async () => {
  const app = window.jupyterapp;
  await app.restored;
  let panel = null;
  for (let i = 0; i < 200 && !panel; i++) {
    const w = app.shell.currentWidget;
    if (w && w.sessionContext && w.content && w.content.widgets) { panel = w; break; }
    await new Promise(r => setTimeout(r, 100));
  }
  if (!panel) { return "no notebook panel"; }
  await panel.context.ready;
  await panel.sessionContext.ready;
  await app.commands.execute("notebook:run-all-cells");
  return "ok";
}
"""

STATUS = """
() => {
  const panel = window.jupyterapp.shell.currentWidget;
  const cells = panel.content.widgets;
  const code = cells.filter(c => c.model.type === "code");
  const kernel = panel.sessionContext.session && panel.sessionContext.session.kernel;
  const errors = [];
  for (const c of code) {
    for (const o of c.model.outputs.toJSON()) {
      if (o.output_type === "error") { errors.push(o.ename + ": " + o.evalue); }
    }
  }
  return {
    done: code.every(c => c.model.executionCount !== null),
    idle: !!kernel && kernel.status === "idle",
    errors: errors,
  };
}
"""


def _open_and_run(page, base: str, token: str, name: str, timeout: float = 240.0) -> None:
    # a workspace of its own: a second tab on a workspace already open elsewhere would be
    # redirected by JupyterLab to a fresh one, mid-test
    workspace = name.split("_")[0]
    page.goto(f"{base}/lab/workspaces/nb{workspace}/tree/{name}?token={token}")
    page.wait_for_function("() => window.jupyterapp !== undefined", timeout=60_000)
    assert page.evaluate(RUN_ALL) == "ok"
    deadline = time.time() + timeout
    while True:
        status = page.evaluate(STATUS)
        if status["done"] and status["idle"]:
            break
        assert time.time() < deadline, f"{name}: cells did not finish within {timeout} s: {status}"
        time.sleep(0.5)
    assert not status["errors"], f"{name}: cells raised {status['errors']}"


PLACEHOLDER_TEXT = "An interactive panel ("
WIDGET_REPR = re.compile(r"\b[VH]Box\(children=|\b(Int|Float)Slider\(value=")


def _assert_live_widgets(page, name: str) -> None:
    page.wait_for_selector(".jupyter-widgets", timeout=30_000)
    assert page.locator(".jupyter-widgets").count() > 0, f"{name}: no widget rendered"
    outputs = page.locator(".jp-OutputArea-output")
    fallback = outputs.filter(has_text=WIDGET_REPR)
    assert fallback.count() == 0, f"{name}: a widget was shown as its text fallback"
    assert outputs.filter(has_text="Error displaying widget").count() == 0
    placeholders = outputs.filter(has_text=PLACEHOLDER_TEXT)
    assert placeholders.count() == 0, f"{name}: a panel still shows its placeholder after running"


OUTPUTS_TEXT = """
() => {
  const panel = window.jupyterapp.shell.currentWidget;
  return Array.from(panel.node.querySelectorAll(".jp-OutputArea-output"), n => n.innerText);
}
"""

WAIT_OPEN = """
async (kernel) => {
  const app = window.jupyterapp;
  await app.restored;
  for (let i = 0; i < 300; i++) {
    const w = app.shell.currentWidget;
    if (w && w.sessionContext && w.content && w.content.widgets) {
      await w.context.ready;
      if (!kernel && w.content.widgets.length > 0) { return "ok"; }
      await w.sessionContext.ready;
      const k = w.sessionContext.session && w.sessionContext.session.kernel;
      if (k && k.status === "idle" && w.content.widgets.length > 0) { return "ok"; }
    }
    await new Promise(r => setTimeout(r, 100));
  }
  return "notebook did not open with an idle kernel";
}
"""

SAVE = """
async () => {
  const w = window.jupyterapp.shell.currentWidget;
  await window.jupyterapp.commands.execute("docmanager:save");
  return w.context.model.dirty ? "still dirty" : "ok";
}
"""


RENDERED = f"""
(want) => {{
  const panel = window.jupyterapp.shell.currentWidget;
  const shown = Array.from(panel.node.querySelectorAll(".jp-OutputArea-output"), e => e.innerText);
  const re = new RegExp({WIDGET_REPR.pattern!r});
  const texts = shown.filter(t => t.includes({PLACEHOLDER_TEXT!r}) || re.test(t)).length;
  const images = panel.node.querySelectorAll(".jp-OutputArea-output img").length;
  const math = panel.node.querySelectorAll('.jp-MarkdownCell mjx-container[display="true"]').length;
  return texts >= want.texts && images >= want.images && math >= want.math;
}}
"""

# every display equation of the notebook's Markdown: the typeset width against the width of
# its cell (MathJax 3 in JupyterLab 4 writes an mjx-container per equation)
EQUATION_WIDTHS = """
() => {
  const panel = window.jupyterapp.shell.currentWidget;
  const cells = panel.content.widgets;
  const found = [];
  cells.forEach((cell, index) => {
    for (const m of cell.node.querySelectorAll('mjx-container[display="true"]')) {
      const box = m.closest(".jp-RenderedMarkdown");
      const math = m.querySelector("mjx-math") || m;
      found.push({cell: index, width: math.getBoundingClientRect().width, room: box.clientWidth});
    }
  });
  return found;
}
"""

OPEN_IN_APP = """
async (path) => {
  const app = window.jupyterapp;
  await app.commands.execute("application:close-all");
  const w = await app.commands.execute("docmanager:open", {path: path, factory: "Notebook"});
  await w.context.ready;
  for (let i = 0; i < 300; i++) {
    if (app.shell.currentWidget === w && w.content.widgets.length > 0) { return "ok"; }
    await new Promise(r => setTimeout(r, 100));
  }
  return "notebook did not open: " + path;
}
"""


def _open(page, base: str, token: str, name: str, kernel: bool = True) -> None:
    """Open ``name`` (unrun) in a workspace of its own; with ``kernel``, wait for it idle."""
    workspace = "open" + name.split("_")[0]
    page.goto(f"{base}/lab/workspaces/{workspace}/tree/{name}?token={token}")
    page.wait_for_function("() => window.jupyterapp !== undefined", timeout=60_000)
    assert page.evaluate(WAIT_OPEN, kernel) == "ok", name


def _stored(name: str) -> dict[str, int]:
    """What the stored notebook ``name`` holds: panels with and without their figure, images,
    and display equations (``$$ ... $$`` in its Markdown)."""
    cells = json.loads((ROOT / "notebooks" / name).read_text())["cells"]
    outputs = [o.get("data", {}) for c in cells for o in c.get("outputs", [])]
    panels = [d for d in outputs if "application/vnd.jupyter.widget-view+json" in d]
    markdown = "".join("".join(c["source"]) for c in cells if c["cell_type"] == "markdown")
    return {
        "texts": sum("image/png" not in d for d in panels),
        "images": sum("image/png" in d for d in outputs),
        "math": markdown.count("$$") // 2,
        "panels": len(panels),
    }


def test_stored_notebooks_show_figures_not_widget_reprs(lab, browser, tmp_path, request):
    """Before anything runs, no output reads like a broken widget (item 1 of issue 16): each
    panel shows the figure stored in its own output (or, without one, its placeholder), and
    every display equation fits its cell at 1280 px (issue 40)."""
    base, token, _served = lab
    page = browser.new_page()
    request.addfinalizer(page.close)
    names = sorted(p.name for p in (ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))
    too_wide = []
    n_equations = 0
    for k, name in enumerate(names):
        if k == 0:  # load JupyterLab once, then open the others in it, as a learner does
            _open(page, base, token, name, kernel=False)
        else:
            assert page.evaluate(OPEN_IN_APP, name) == "ok", name
        stored = _stored(name)
        # the outputs have rendered once every stored figure shows, every panel without one
        # shows something (its placeholder, or what this test is there to catch: a repr),
        # and MathJax has typeset every display equation
        page.wait_for_function(RENDERED, arg=stored, timeout=60_000)
        texts = page.evaluate(OUTPUTS_TEXT)
        reprs = [t[:80] for t in texts if WIDGET_REPR.search(t)]
        assert not reprs, f"{name}: outputs show a widget's text repr: {reprs}"
        placeholders = sum(PLACEHOLDER_TEXT in t for t in texts)
        assert placeholders == stored["texts"], (name, placeholders, stored)
        shown = page.locator(".jp-OutputArea-output img").count()
        assert shown == stored["images"], f"{name}: {shown} of {stored['images']} figures shown"
        equations = page.evaluate(EQUATION_WIDTHS)
        n_equations += len(equations)
        too_wide += [
            f"{name} cell {e['cell']}: {e['width']:.0f} px in {e['room']} px"
            for e in equations
            if e["width"] > e["room"] + 1
        ]
        if name.startswith("00_"):  # the panel as stored: its figure, once
            heading = page.locator(".jp-RenderedMarkdown h2", has_text="Try it: move the hole")
            heading.first.scroll_into_view_if_needed()
            page.screenshot(path=str(tmp_path / "00_welcome_as_stored.png"))
    assert n_equations > 0
    assert not too_wide, f"display equations wider than their cell at 1280 px: {too_wide}"


def test_notation_and_references_links_open_their_pages(lab, browser, tmp_path, request):
    """A notebook's links to the notation and references pages open them (issue 40), with
    JupyterLab serving ``notebooks/`` as the README starts it."""
    base, token, _served = lab
    page = browser.new_page()
    request.addfinalizer(page.close)
    name = "04_guided_q_learning.ipynb"
    _open(page, base, token, name, kernel=False)
    for text, target, heading in (
        ("notation", "notation.md", "Notation"),
        ("sections 2-3", "references.md", "References"),  # references.md#ng1999
    ):
        assert page.evaluate(OPEN_IN_APP, name) == "ok", name
        link = page.locator(".jp-RenderedMarkdown a", has_text=re.compile(f"^{text}$")).first
        link.scroll_into_view_if_needed()
        link.click()
        page.wait_for_function(
            """(path) => { const w = window.jupyterapp.shell.currentWidget;
                 return !!w && !!w.context && w.context.path === path
                   && !!w.node.querySelector(".jp-RenderedMarkdown h1"); }""",
            arg=target,
            timeout=30_000,
        )
        shown = page.evaluate(
            "() => window.jupyterapp.shell.currentWidget.node"
            ".querySelector('.jp-RenderedMarkdown h1').innerText"
        )
        assert heading in shown, (target, shown)
        assert page.locator(".jp-Dialog", has_text="Could not find path").count() == 0
        page.screenshot(path=str(tmp_path / f"link_{target}.png"))


def test_opening_and_saving_a_notebook_leaves_it_unchanged(lab, browser, request):
    """JupyterLab's own save path writes the stored bytes back (item 6 of issue 16)."""
    base, token, served = lab
    page = browser.new_page()
    request.addfinalizer(page.close)
    name = "00_welcome.ipynb"
    _open(page, base, token, name)
    page.wait_for_timeout(2000)  # kernel info arrives and may update the metadata
    assert page.evaluate(SAVE) == "ok"
    saved = (served / name).read_bytes()
    stored = (ROOT / "notebooks" / name).read_bytes()
    if saved != stored:
        diff = difflib.unified_diff(
            stored.decode().splitlines(),
            saved.decode().splitlines(),
            "stored",
            "saved",
            lineterm="",
        )
        pytest.fail(f"JupyterLab rewrote {name} on save:\n" + "\n".join(list(diff)[:60]))


def _wait_for_change(page, read: str, before: str) -> str:
    """Wait until the JavaScript expression ``read`` (an element's state) differs from ``before``."""
    page.wait_for_function(
        f"(old) => {{ const v = {read}; return v !== null && v !== undefined && v !== old; }}",
        arg=before,
        timeout=30_000,
    )
    return page.evaluate(f"() => {read}")


def test_welcome_notebook_runs_and_its_slider_redraws(lab, browser, tmp_path, request):
    base, token, _served = lab
    page = browser.new_page()
    request.addfinalizer(page.close)
    _open_and_run(page, base, token, "00_welcome.ipynb")
    _assert_live_widgets(page, "00_welcome")
    image = page.locator(".widget-output img").first
    image.wait_for(timeout=30_000)
    before = image.get_attribute("src")
    handle = page.locator(".widget-slider .noUi-handle").first
    handle.scroll_into_view_if_needed()
    handle.focus()
    for _ in range(5):
        page.keyboard.press("ArrowRight")
    after = _wait_for_change(
        page, "document.querySelector('.widget-output img')?.getAttribute('src')", before
    )
    assert after != before
    page.wait_for_timeout(1000)  # let the new image finish loading before the screenshot
    page.screenshot(path=str(tmp_path / "00_welcome.png"), full_page=True)


@pytest.mark.skipif(
    not (ROOT / "notebooks" / "05_arm_sandbox.ipynb").exists(),
    reason="notebook 05 is not in the course yet",
)
def test_arm_sandbox_teleoperation_moves_the_block(lab, browser, tmp_path, request):
    base, token, _served = lab
    page = browser.new_page()
    request.addfinalizer(page.close)
    _open_and_run(page, base, token, "05_arm_sandbox.ipynb")
    _assert_live_widgets(page, "05_arm_sandbox")
    state = page.locator(".pegtutor-teleop-state").first
    state.wait_for(timeout=30_000)
    before = state.inner_text()
    button = page.locator(".pegtutor-teleop-right").first
    button.scroll_into_view_if_needed()
    button.click()
    after = _wait_for_change(
        page, "document.querySelector('.pegtutor-teleop-state')?.innerText", before
    )
    assert after != before
    page.screenshot(path=str(tmp_path / "05_arm_sandbox.png"), full_page=True)
