"""The course's web site (``python -m pegtutor book``), read in a real headless Chromium.

The site is built once per test session into pytest's tmp dir and served on 127.0.0.1.
Every page is opened in Chromium, with every request that would leave 127.0.0.1 recorded and
blocked, except most API pages: the 70 module pages are one template filled with docstrings
(no equations, the same two logo images), so two of them, and any that holds math, are opened
in Chromium, and the others are read with an HTML parser for the same checks (links, ids,
images on disk, raw TeX, launch buttons), after checking that each loads exactly the scripts
and style sheets of the pages opened (the pages step: 106 s before, 34 s after, on the
course's 2-core machine).  The test checks that

- Sphinx builds the site without a warning (every docstring renders, every link resolves);
- every page loads with no console error and no request leaving the machine (MathJax, the
  theme's icons and the search index are all bundled);
- the equations are typeset (every ``.math`` element holds MathJax output, and no raw TeX
  such as ``$$`` or ``\\(`` is left in the text);
- every image has loaded (``naturalWidth > 0``);
- every internal link resolves, to a file that exists and, given a ``#fragment``, to an element
  with that id on the target page;
- the folded solutions are still folded, and each live panel is replaced by its note;
- every page has the Binder and Colab launch buttons, for its own notebook on a notebook page;
- the search finds "moment matching" in notebook 07.

The figures (pages, links, equations, images, build time) are printed (``pytest -n 0 -s``) and
written to ``book-figures.json`` beside the site; a screenshot of notebook 07 is saved there.
"""

from __future__ import annotations

import functools
import html.parser
import http.server
import importlib.util
import json
import re
import threading
import time
from pathlib import Path
from urllib.parse import unquote, urljoin, urlsplit

import pytest
from conftest import CHROMIUM_FLAGS, in_ci

pytestmark = pytest.mark.browser

ROOT = Path(__file__).resolve().parents[1]
RAW_TEX = ["$$", "\\(", "\\)", "\\[", "\\]", "\\begin{", "\\frac", "\\mathbf", "$\\"]


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):  # no access log in the test output
        pass


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """``pegtutor.book.build`` into pytest's tmp dir, once: its ``BookResult``."""
    if importlib.util.find_spec("sphinx") is None or importlib.util.find_spec("myst_nb") is None:
        message = 'the site builder is not installed: pip install -e ".[book]"'
        if in_ci():
            pytest.fail(f"CI=true but {message}", pytrace=False)
        pytest.skip(message)
    try:
        from pegtutor.book import build

        return build(tmp_path_factory.mktemp("book") / "site")
    except RuntimeError as err:
        pytest.fail(str(err), pytrace=False)


@pytest.fixture(scope="module")
def site(built):
    """The built site, served on 127.0.0.1: yields (folder, base_url, figures dict)."""
    folder = built.index.parent
    handler = functools.partial(_Quiet, directory=str(folder))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    figures = {"build_seconds": round(built.seconds, 1), "build_warnings": len(built.warnings)}
    yield folder, f"http://127.0.0.1:{server.server_address[1]}", figures
    server.shutdown()
    (folder.parent / "book-figures.json").write_text(json.dumps(figures, indent=2))
    print(f"\nbook figures: {json.dumps(figures)}")


@pytest.fixture(scope="module")
def browser(tmp_path_factory, chromium_path):
    """A headless Chromium that blocks (and records) every request leaving 127.0.0.1."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.fail("playwright is not installed: pip install -r environment.txt", pytrace=False)
    profile = tmp_path_factory.mktemp("chromium-book")
    outside: list[str] = []

    def guard(route):
        url = route.request.url
        host = urlsplit(url).hostname
        if url.startswith(("data:", "blob:", "about:")) or host == "127.0.0.1":
            route.continue_()
        else:
            outside.append(url)
            route.abort()

    with sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            str(profile),
            executable_path=chromium_path,
            headless=True,
            args=CHROMIUM_FLAGS,
            viewport={"width": 1280, "height": 1000},
        )
        context.route("**/*", guard)
        context.outside = outside
        yield context
        context.close()


INSPECT = """
async () => {
  if (window.MathJax && MathJax.startup && MathJax.startup.promise) {
    await MathJax.startup.promise;
  }
  const imgs = [...document.images];
  imgs.forEach(i => { i.loading = "eager"; });
  await Promise.all(imgs.map(i => (i.complete ? null : new Promise(r => {
    i.addEventListener("load", r); i.addEventListener("error", r); setTimeout(r, 10000);
  }))));
  const skip = "pre, code, script, style, mjx-container, textarea, .highlight";
  const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  const texts = [];
  while (walker.nextNode()) {
    const n = walker.currentNode;
    if (n.parentElement && !n.parentElement.closest(skip)) { texts.push(n.textContent); }
  }
  const launch = [...document.querySelectorAll(".dropdown-launch-buttons a")].map(a => a.href);
  return {
    math: document.querySelectorAll(".math").length,
    typeset: [...document.querySelectorAll(".math")].filter(m => m.querySelector("mjx-container")).length,
    mjx: document.querySelectorAll("mjx-container").length,
    images: imgs.map(i => [i.getAttribute("src"), i.naturalWidth]),
    text: texts.join(" "),
    links: [...document.querySelectorAll("a[href]")].map(a => a.href),
    ids: [...document.querySelectorAll("[id]")].map(e => e.id),
    details: [...document.querySelectorAll("article details")].map(d => {
      const body = [...d.children].filter(c => c.tagName !== "SUMMARY");
      const summary = d.querySelector("summary").getBoundingClientRect().height;
      return [d.open, body.length > 0, d.getBoundingClientRect().height > summary + 4];
    }),
    widgetNotes: document.querySelectorAll(".pegtutor-widget-note").length,
    launch: launch,
  };
}
"""


# API pages opened in Chromium whatever they hold; the others with math are opened too
API_IN_BROWSER = ("api/pegtutor.gp.html", "api/pegtutor.classroom.html")
SKIP_TEXT = {"pre", "code", "script", "style", "textarea", "mjx-container"}
VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source", "wbr"}


class _Reader(html.parser.HTMLParser):
    """What :data:`INSPECT` finds on a page, read from its HTML (no scripts run): for the API
    pages, which hold no math, so nothing on them depends on a script."""

    def __init__(self, url: str):
        super().__init__(convert_charrefs=True)
        self.url = url
        self.stack: list[tuple[str, bool]] = []  # open elements: (tag, hides its text)
        self.skip = 0  # how many open elements hide their text
        self.launch_depth = None
        self.info = {
            "math": 0,
            "typeset": 0,
            "mjx": 0,
            "images": [],
            "text": [],
            "links": [],
            "ids": [],
            "details": [],
            "widgetNotes": 0,
            "launch": [],
            "assets": set(),
        }

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        classes = (a.get("class") or "").split()
        info = self.info
        if "id" in a:
            info["ids"].append(a["id"])
        info["math"] += "math" in classes
        info["widgetNotes"] += "pegtutor-widget-note" in classes
        if tag == "a" and a.get("href") is not None:
            href = urljoin(self.url, a["href"])
            href += "#" if a["href"].endswith("#") and not href.endswith("#") else ""  # as a.href
            info["links"].append(href)
            if self.launch_depth is not None:
                info["launch"].append(href)
        if tag == "img":
            info["images"].append(a.get("src"))
        if tag in ("script", "link") and (a.get("src") or a.get("href")):
            if tag == "script" or a.get("rel") in ("stylesheet", "preload"):
                info["assets"].add((a.get("src") or a.get("href")).split("?")[0])
        if tag in VOID:
            return
        hides = tag in SKIP_TEXT or "highlight" in classes
        self.stack.append((tag, hides))
        self.skip += hides
        if "dropdown-launch-buttons" in classes and self.launch_depth is None:
            self.launch_depth = len(self.stack)

    def handle_endtag(self, tag):
        if tag in VOID:
            return
        while self.stack:  # close up to the matching start tag (tolerates unclosed <p>, <li>)
            top, hides = self.stack.pop()
            self.skip -= hides
            if self.launch_depth is not None and len(self.stack) < self.launch_depth:
                self.launch_depth = None
            if top == tag:
                break

    def handle_data(self, data):
        if not self.skip and any(tag == "body" for tag, _ in self.stack):
            self.info["text"].append(data)


def read_page(folder: Path, base: str, path: str) -> dict:
    """:data:`INSPECT`'s findings for one page, read from the file (see :class:`_Reader`)."""
    reader = _Reader(f"{base}/{path}")
    reader.feed((folder / path).read_text(encoding="utf-8"))
    info = reader.info
    page_dir = (folder / path).parent
    info["images"] = [
        [src, int(bool(src) and (page_dir / unquote(urlsplit(src).path)).is_file())]
        for src in info["images"]
    ]
    info["text"] = " ".join(info["text"])
    info.update(status=200, errors=[], read=True)
    return info


@pytest.fixture(scope="module")
def pages(site, browser):
    """Every page's findings ({relative path: what INSPECT found, plus console errors}):
    opened in Chromium, or for most API pages read from the HTML (see the module docstring)."""
    folder, base, figures = site
    paths = sorted(
        p.relative_to(folder).as_posix()
        for p in folder.rglob("*.html")
        if not p.relative_to(folder).as_posix().startswith("_static/")
    )
    found = {}
    for path in paths:
        if path.startswith("api/") and path not in API_IN_BROWSER:
            info = read_page(folder, base, path)
            if info["math"] == 0:
                found[path] = info
    page = browser.new_page()
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    t0 = time.perf_counter()
    for path in paths:
        if path in found:
            continue
        errors.clear()
        response = page.goto(f"{base}/{path}", wait_until="load")
        info = page.evaluate(INSPECT)
        info["status"] = response.status if response else None
        info["errors"] = list(errors)
        info["read"] = False
        if path.startswith("api/"):
            info["assets"] = read_page(folder, base, path)["assets"]
        found[path] = info
        if path == "notebooks/07_moment_matching.html":
            page.screenshot(path=str(folder.parent / "07_moment_matching.png"), full_page=False)
    page.close()
    figures["pages"] = len(found)
    figures["pages_read_not_opened"] = sum(i["read"] for i in found.values())
    figures["pages_seconds"] = round(time.perf_counter() - t0, 1)
    return found


def test_the_site_builds_without_a_warning(built):
    """Sphinx's warnings are the API pages' docstrings that do not render (a formula read as
    markup, a section napoleon cannot parse) and links it cannot resolve: none is allowed."""
    assert built.warnings == [], f"{len(built.warnings)} warnings:\n" + "\n".join(
        built.warnings[:30]
    )


def test_every_page_loads_without_errors_and_stays_on_the_machine(pages, browser):
    assert len(pages) > 20, f"only {len(pages)} pages: {sorted(pages)}"
    bad = {p: i["status"] for p, i in pages.items() if i["status"] != 200}
    assert not bad, f"pages that did not load: {bad}"
    errors = {p: i["errors"] for p, i in pages.items() if i["errors"]}
    assert not errors, f"console errors: {errors}"
    assert browser.outside == [], f"requests leaving the machine: {sorted(set(browser.outside))}"
    for name in ["index.html", "README.html", "api.html", "notebooks/00_welcome.html"]:
        assert name in pages, f"{name} is missing from the site"
    notebooks = [p for p in pages if re.match(r"notebooks/\d\d_", p)]
    assert len(notebooks) == len(list((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb")))
    # the API pages read, not opened, load exactly what the opened ones load, so their console
    # and their requests are those checked on the opened ones
    opened = {p: i["assets"] for p, i in pages.items() if p.startswith("api/") and not i["read"]}
    assert set(API_IN_BROWSER) <= set(opened), sorted(opened)
    assets = next(iter(opened.values()))
    assert assets and all(a == assets for a in opened.values()), "the opened API pages differ"
    odd = [p for p, i in pages.items() if i["read"] and i["assets"] != assets]
    assert not odd, f"API pages that load other scripts than the opened ones: {odd}"


def test_equations_are_typeset(pages, site):
    figures = site[2]
    untypeset = {
        p: (i["math"], i["typeset"]) for p, i in pages.items() if i["math"] != i["typeset"]
    }
    assert not untypeset, f"pages with math left untypeset (math, typeset): {untypeset}"
    raw = {
        p: [t for t in RAW_TEX if t in i["text"]]
        for p, i in pages.items()
        if any(t in i["text"] for t in RAW_TEX)
    }
    assert not raw, f"raw TeX in the text: {raw}"
    figures["equations"] = sum(i["mjx"] for i in pages.values())
    per_notebook = {p: i["mjx"] for p, i in pages.items() if p.startswith("notebooks/")}
    # every notebook from 01 on is written with equations
    assert all(n > 0 for p, n in per_notebook.items() if not p.startswith("notebooks/00")), (
        per_notebook
    )


def test_every_figure_loads(pages, site):
    figures = site[2]
    broken = {p: [s for s, w in i["images"] if not w] for p, i in pages.items()}
    broken = {p: s for p, s in broken.items() if s}
    assert not broken, f"images that did not load: {broken}"
    figures["images"] = sum(len(i["images"]) for i in pages.values())
    # the notebooks' stored figures are all on the site
    stored = 0
    for path in (ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"):
        for cell in json.loads(path.read_text())["cells"]:
            stored += sum("image/png" in o.get("data", {}) for o in cell.get("outputs", []))
    shown = sum(len(i["images"]) for p, i in pages.items() if p.startswith("notebooks/"))
    assert shown >= stored, f"{stored} figures stored in the notebooks, {shown} on their pages"


def test_every_internal_link_resolves(pages, site):
    folder, base, figures = site
    checked, broken = 0, []
    for path, info in pages.items():
        for href in info["links"]:
            if not href.startswith(base):
                continue
            parts = urlsplit(href)
            target = unquote(parts.path).lstrip("/") or "index.html"
            if target.endswith("/"):
                target += "index.html"
            checked += 1
            if not (folder / target).is_file():
                broken.append(f"{path} -> {href} (no file)")
            elif parts.fragment and target in pages:
                if unquote(parts.fragment) not in pages[target]["ids"]:
                    broken.append(f"{path} -> {href} (no #{parts.fragment})")
    assert not broken, "broken internal links:\n" + "\n".join(broken[:40])
    figures["internal_links"] = checked
    # the notebooks link to each other, and to the API
    nb = pages["notebooks/01_mdps_and_bellman.html"]["links"]
    assert any(h.endswith("notebooks/02_q_learning.html") for h in nb)
    assert any("/api/pegtutor.mdp.html" in h for h in nb), "notebook 01 links to pegtutor.mdp"
    api = pages["api/pegtutor.gp.html"]["links"]
    assert any(h.endswith("notebooks/06_gaussian_processes.html") for h in api), (
        "the GP module's 'Taught in' links to notebook 06"
    )


def test_solutions_stay_folded_and_panels_become_notes(pages):
    for path, info in pages.items():
        if not re.match(r"notebooks/\d\d_", path):
            continue
        assert info["details"], f"{path}: no folded solution"
        assert not any(opened for opened, _, _ in info["details"]), f"{path}: a solution is open"
        assert all(body for _, body, _ in info["details"]), f"{path}: a solution lost its body"
        assert not any(shown for _, _, shown in info["details"]), f"{path}: a solution is visible"
        assert info["widgetNotes"] >= 1, f"{path}: no note where the live panel was"
        assert "VBox(children" not in info["text"], f"{path}: a panel shown as its text fallback"


def test_every_page_has_launch_buttons(pages):
    from pegtutor.launch import binder_url, colab_url

    for path, info in pages.items():
        if path in ("search.html", "genindex.html", "py-modindex.html"):
            continue
        assert len(info["launch"]) >= 2, f"{path}: no launch buttons"
        notebook = re.match(r"(notebooks/\d\d_\w+)\.html$", path)
        nb_path = f"{notebook.group(1)}.ipynb" if notebook else "notebooks/00_welcome.ipynb"
        assert binder_url(nb_path) in info["launch"], f"{path}: Binder button {info['launch']}"
        assert colab_url(nb_path) in info["launch"], f"{path}: Colab button {info['launch']}"


def test_search_finds_moment_matching(site, browser):
    _, base, figures = site
    page = browser.new_page()
    page.goto(f"{base}/search.html?q=moment+matching")
    page.wait_for_selector("ul.search li", timeout=30_000)
    deadline = time.time() + 30
    while (
        page.evaluate(
            "() => !!document.querySelector('#search-progress')?.textContent?.match(/Searching/)"
        )
        and time.time() < deadline
    ):
        time.sleep(0.2)
    hits = page.eval_on_selector_all("ul.search li a", "els => els.map(a => a.href)")
    page.close()
    assert any("notebooks/07_moment_matching.html" in h for h in hits), hits
    figures["search_hits_moment_matching"] = len({h.split("#")[0] for h in hits})
