"""The course as a static web site: ``python -m pegtutor book --out DIR``.

A thin layer over Sphinx with myst-nb and the Sphinx Book Theme (the stack Jupyter Book 1 is
built on), which reads the stored, executed notebooks without running them.  :func:`build`

1. lays the sources out in a staging folder as they sit in the repository -- ``README.md``,
   ``CONTRIBUTING.md``, ``notebooks/`` and every page in ``docs/`` -- so the relative links
   that work on GitHub work on the site; ``docs/index.md`` and ``docs/api.md`` (the root page
   and the API page, see :data:`SITE_PAGES`) go to the staging root;
2. replaces each stored widget view (a panel that needs a live kernel) by a short note; the
   static figure the notebook leaves beside every panel stays;
3. runs ``sphinx-build`` with ``docs/`` as its configuration folder, into ``DIR``
   (``DIR/index.html`` is the entry page).  Nothing is fetched from the network.

This module is also the Sphinx extension ``pegtutor.book`` (see :func:`setup`), which adds

- launch buttons on every page (Binder, Colab and, given ``--hub-url``, a JupyterHub through
  nbgitpuller; the links come from :mod:`pegtutor.launch`);
- plain text where a docstring's formula trips reStructuredText (a ``|det|`` read as a
  substitution), instead of a link to an error message that is not on the page;
- links from inline code to the API and to the notebooks: ```pegtutor.gp.GaussianProcess```
  in a notebook links to its API entry (so does a bare public name, ```GaussianProcess```,
  when one module exports it), and ```06_gaussian_processes``` in a docstring ("Taught in
  ...") links to the notebook;
- no Colab cell on the notebook pages (tagged ``remove-cell`` in the staged copy): there the
  launch buttons do its job.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

__all__ = [
    "SITE_PAGES",
    "BookResult",
    "build",
    "link_target",
    "public_names",
    "setup",
    "stage_sources",
    "widget_note",
]

ROOT = Path(__file__).resolve().parents[1]

#: Files of ``docs/`` that are not pages under ``docs/`` on the site: the configuration, and
#: the root and API pages, which are placed at the site's root.
SITE_PAGES = ("conf.py", "index.md", "api.md")

WIDGET_MIME = "application/vnd.jupyter.widget-view+json"

_NOTE = (
    '<p class="pegtutor-widget-note">An interactive panel runs here when the notebook runs '
    "in Jupyter: open it with a launch button (the rocket at the top of the page). The static "
    "figures on this page were drawn by the same code.</p>"
)


def widget_note(png: str | list[str] | None = None) -> str:
    """The HTML that stands on the site where a notebook shows a live panel.

    ``png`` is the panel's stored figure (base64, as a notebook stores ``image/png``): the
    note is followed by that figure, so the page shows what the panel drew, once.
    """
    if not png:
        return _NOTE
    png = "".join(png) if isinstance(png, list) else png
    return f'{_NOTE}<img src="data:image/png;base64,{png.strip()}" alt="the panel\'s figure"/>'


class BookResult:
    """What :func:`build` did: where the site is, how long it took, Sphinx's warnings."""

    def __init__(self, index: Path, seconds: float, warnings: list[str]):
        self.index = index
        self.seconds = seconds
        self.warnings = warnings

    def __repr__(self) -> str:
        return (
            f"BookResult(index={str(self.index)!r}, seconds={self.seconds:.1f}, "
            f"warnings={len(self.warnings)})"
        )


def _hide_colab_cell(nb: dict) -> None:
    """Tag the Colab cell ``remove-cell``: on the site the launch buttons do its job."""
    from pegtutor.launch import COLAB_CELL

    marker = COLAB_CELL.splitlines()[0]
    for cell in nb.get("cells", []):
        source = "".join(cell.get("source", ""))
        if cell.get("cell_type") == "code" and source.startswith(marker):
            tags = cell.setdefault("metadata", {}).setdefault("tags", [])
            if "remove-cell" not in tags:
                tags.append("remove-cell")


def _replace_widget_views(nb: dict) -> int:
    """Replace every widget view output by :func:`widget_note` (with the panel's stored
    figure); return how many."""
    count = 0
    for cell in nb.get("cells", []):
        for out in cell.get("outputs", []):
            data = out.get("data", {})
            if WIDGET_MIME in data:
                out["data"] = {"text/html": widget_note(data.get("image/png"))}
                out.get("metadata", {}).pop("image/png", None)
                count += 1
    return count


def stage_sources(root: Path, stage: Path) -> dict[str, int]:
    """Copy the site's sources from the repository ``root`` into the empty folder ``stage``.

    Returns counts of what was staged (``notebooks``, ``widgets`` replaced, ``docs`` pages).
    """
    root, stage = Path(root), Path(stage)
    docs = root / "docs"
    for name in SITE_PAGES[1:]:
        if not (docs / name).exists():
            raise ValueError(f"root must be the course's repository: {docs / name} is missing")
    stage.mkdir(parents=True, exist_ok=True)
    for name in ("README.md", "CONTRIBUTING.md"):
        if (root / name).exists():
            shutil.copy2(root / name, stage / name)
    for name in SITE_PAGES[1:]:
        shutil.copy2(docs / name, stage / name)
    ignore = shutil.ignore_patterns(
        ".ipynb_checkpoints", "__pycache__", ".*", "_static", "_templates", *SITE_PAGES
    )
    shutil.copytree(docs, stage / "docs", ignore=ignore)
    shutil.copytree(root / "notebooks", stage / "notebooks", ignore=ignore)
    counts = {"notebooks": 0, "widgets": 0, "docs": len(list((stage / "docs").rglob("*.md")))}
    if counts["docs"] == 0:  # no page in docs/ yet: drop the glob rather than warn
        index = stage / "index.md"
        index.write_text(index.read_text(encoding="utf-8").replace("\ndocs/*\n", "\n"))
    for path in sorted((stage / "notebooks").glob("*.ipynb")):
        nb = json.loads(path.read_text(encoding="utf-8"))
        counts["widgets"] += _replace_widget_views(nb)
        _hide_colab_cell(nb)
        counts["notebooks"] += 1
        path.write_text(json.dumps(nb, ensure_ascii=False), encoding="utf-8")
    return counts


def build(
    out: str | Path,
    *,
    hub_url: str | None = None,
    root: str | Path | None = None,
    quiet: bool = True,
) -> BookResult:
    """Build the course's web site into ``out`` (``out/index.html`` is the entry page).

    Parameters
    ----------
    out : str or Path
        The output folder; created if needed, its previous site replaced.
    hub_url : str, optional
        A JupyterHub with nbgitpuller (``https://hub.example.edu``): every page then also gets
        a JupyterHub launch button.
    root : str or Path, optional
        The course's repository (by default the one this package sits in).
    quiet : bool
        Show only Sphinx's warnings, not its progress.

    Returns
    -------
    BookResult
        ``.index`` (the entry page), ``.seconds`` (wall time), ``.warnings`` (Sphinx's).

    Raises
    ------
    ValueError
        If ``hub_url`` is not an http(s) address or ``root`` is not the repository.
    RuntimeError
        If Sphinx (``pip install -e ".[book]"``) is missing or the build fails.
    """
    if hub_url is not None and not str(hub_url).startswith(("https://", "http://")):
        raise ValueError(f"hub_url must be the hub's http(s) address, got {hub_url!r}")
    root = Path(root) if root is not None else ROOT
    out = Path(out).resolve()
    if out == root.resolve() or out in root.resolve().parents:
        raise ValueError(f"out must be a folder of its own, not the repository: got {out}")
    try:
        import myst_nb  # noqa: F401
        import sphinx  # noqa: F401
        import sphinx_book_theme  # noqa: F401
    except ImportError as err:
        raise RuntimeError(
            f"building the book needs its extra dependencies ({err.name} is missing): "
            'pip install -e ".[book]"'
        ) from err
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="pegtutor-book-") as tmp:
        stage = Path(tmp) / "src"
        stage_sources(root, stage)
        # Sphinx writes into the temporary folder (myst-nb puts its jupyter_execute/ beside
        # the output folder): ``out`` receives the finished site only, and only on success
        html = Path(tmp) / "html"
        cmd = [
            sys.executable,
            "-m",
            "sphinx",
            "-b",
            "html",
            "-c",
            str(root / "docs"),
            "-d",
            str(Path(tmp) / "doctrees"),
            "-w",
            str(Path(tmp) / "warnings.txt"),
        ]
        if quiet:
            cmd.append("-q")
        if hub_url:
            cmd += ["-D", f"pegtutor_hub_url={hub_url}"]
        cmd += [str(stage), str(html)]
        proc = subprocess.run(cmd, cwd=root, stderr=subprocess.PIPE, text=True)
        warnings_file = Path(tmp) / "warnings.txt"
        warnings = warnings_file.read_text().splitlines() if warnings_file.exists() else []
        # paths of the staging folder mean nothing once it is gone: show them as repo paths
        warnings = [w.replace(str(stage) + "/", "") for w in warnings if w.strip()]
        if proc.returncode != 0 or not (html / "index.html").exists():
            raise RuntimeError(
                f"sphinx-build failed (exit {proc.returncode}):\n{proc.stderr[-4000:]}"
            )
        if out.exists():
            shutil.rmtree(out)
        shutil.move(str(html), str(out))
    return BookResult(out / "index.html", time.perf_counter() - t0, warnings)


# ---------------------------------------------------------------------------------------
# the Sphinx extension

_API_NAME = re.compile(r"^(pegtutor(?:\.[A-Za-z_]\w*)*)(?:\(\))?$")
_NOTEBOOK_NAME = re.compile(r"^(?:notebooks/)?(\d\d_[a-z0-9_]+)(?:\.ipynb)?$")


_BARE_NAME = re.compile(r"^([A-Za-z_]\w*)(?:\(\))?$")


def public_names() -> dict[str, str]:
    """Every name in a ``pegtutor`` module's ``__all__`` that only one module exports.

    Maps ``"GaussianProcess"`` to ``"pegtutor.gp.GaussianProcess"``, so that inline code
    naming a public function or class links to its API entry.
    """
    import importlib
    import pkgutil

    import pegtutor

    seen: dict[str, set[str]] = {}
    for info in pkgutil.walk_packages(pegtutor.__path__, "pegtutor."):
        if info.name.endswith("__main__"):
            continue
        try:
            module = importlib.import_module(info.name)
        except Exception:  # an optional dependency missing: autodoc reports it
            continue
        for name in getattr(module, "__all__", ()):
            try:
                obj = getattr(module, name, None)
            except ImportError:  # a name imported on first use, from a missing extra
                continue
            home = getattr(obj, "__module__", None) or info.name
            seen.setdefault(name, set()).add(f"{home}.{name}")
    return {name: next(iter(full)) for name, full in seen.items() if len(full) == 1}


def link_target(
    text: str, notebooks: set[str], names: dict[str, str] | None = None
) -> tuple[str, str] | None:
    """Where inline code ``text`` should link: ``("py", name)``, ``("doc", docname)`` or None.

    ``notebooks`` are the stems of the site's notebooks (``"06_gaussian_processes"``);
    ``names`` maps bare public names to their full names (:func:`public_names`).
    """
    match = _API_NAME.match(text.strip())
    if match:
        return ("py", match.group(1))
    match = _BARE_NAME.match(text.strip())
    if match and names and match.group(1) in names:
        return ("py", names[match.group(1)])
    match = _NOTEBOOK_NAME.match(text.strip())
    if match and match.group(1) in notebooks:
        return ("doc", f"/notebooks/{match.group(1)}")
    return None


def _link_inline_code(app: Any, doctree: Any) -> None:
    from docutils import nodes
    from sphinx import addnodes

    notebooks = {
        d.split("/", 1)[1] for d in app.env.found_docs if d.startswith("notebooks/") and "/" in d
    }
    if not hasattr(app, "_pegtutor_names"):
        app._pegtutor_names = public_names()
    docname = app.env.docname
    skip = (nodes.reference, nodes.title, addnodes.pending_xref, addnodes.desc_signature)
    for literal in list(doctree.findall(nodes.literal)):
        parent, inside_link = literal.parent, False
        while parent is not None:
            if isinstance(parent, skip):
                inside_link = True
                break
            parent = parent.parent
        if inside_link:
            continue
        target = link_target(literal.astext(), notebooks, app._pegtutor_names)
        if target is None or target[1] == f"/{docname}":
            continue
        domain, name = target
        xref = addnodes.pending_xref(
            "",
            refdomain="py" if domain == "py" else "std",
            reftype="obj" if domain == "py" else "doc",
            reftarget=name,
            refexplicit=True,
            refwarn=False,
            refdoc=docname,
        )
        literal.replace_self(xref)
        xref += literal


def _plain_text_for_markup_slips(app: Any, doctree: Any) -> None:
    """Show docstring text that docutils could not parse as the text it is.

    The docstrings write formulas as plain text (``|I + S W|^{-1/2}``), which reStructuredText
    reads as the start of a substitution; docutils then renders a red link to an error
    message that is not on the page.  Sphinx still reports each one as a warning.
    """
    from docutils import nodes

    for node in list(doctree.findall(nodes.problematic)):
        node.replace_self(nodes.inline(node.astext(), node.astext(), ids=node["ids"]))


def _launch_buttons(app: Any, pagename: str, templatename: str, context: dict, doctree: Any):
    from pegtutor import launch

    buttons = context.get("header_buttons")
    if buttons is None:
        return
    source = app.env.doc2path(pagename) if pagename in app.env.found_docs else ""
    is_notebook = str(source).endswith(".ipynb")
    path = f"{pagename}.ipynb" if is_notebook else "notebooks/00_welcome.ipynb"
    what = "this notebook" if is_notebook else "the course"
    links = [
        (
            "Binder",
            f"Run {what} on Binder",
            "_static/images/logo_binder.svg",
            launch.binder_url(path),
        ),
        ("Colab", f"Open {what} in Colab", "_static/images/logo_colab.png", launch.colab_url(path)),
    ]
    hub = app.config.pegtutor_hub_url
    if hub:
        links.append(
            (
                "JupyterHub",
                f"Pull the course into your JupyterHub and open {what}",
                "_static/images/logo_jupyterhub.svg",
                launch.nbgitpuller_url(hub, path),
            )
        )
    buttons.append(
        {
            "type": "group",
            "tooltip": "Run the notebooks",
            "icon": "fas fa-rocket",
            "label": "launch-buttons",
            "buttons": [
                {"type": "link", "text": t, "tooltip": tip, "icon": icon, "url": url}
                for t, tip, icon, url in links
            ],
        }
    )


def setup(app: Any) -> dict:
    """Register the extension with Sphinx (``extensions = [..., "pegtutor.book"]``)."""
    app.add_config_value("pegtutor_hub_url", "", "html", types=[str])
    app.connect("doctree-read", _link_inline_code)
    app.connect("doctree-read", _plain_text_for_markup_slips)
    app.connect("html-page-context", _launch_buttons, priority=501)
    return {"parallel_read_safe": True, "parallel_write_safe": True, "version": "1"}
