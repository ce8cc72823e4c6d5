"""The web site's sources and links (``pegtutor.book``), without building it (fast).

The built site itself is read in a browser by ``tests/test_book.py``.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pegtutor import book
from pegtutor.launch import COLAB_CELL

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))
WIDGET_MIME = "application/vnd.jupyter.widget-view+json"
# .ci/test_installed runs these tests against the wheel, outside the repository
needs_checkout = pytest.mark.skipif(
    not (ROOT / "docs" / "conf.py").is_file(), reason="needs the repository's docs/ and notebooks/"
)


@pytest.fixture(scope="module")
def staged(tmp_path_factory):
    stage = tmp_path_factory.mktemp("stage")
    return stage, book.stage_sources(ROOT, stage)


@needs_checkout
def test_staging_keeps_the_repository_layout(staged):
    stage, counts = staged
    for name in ["index.md", "api.md", "README.md", "CONTRIBUTING.md"]:
        assert (stage / name).is_file(), name
    assert not (stage / "docs" / "conf.py").exists(), "the configuration is not a page"
    assert not (stage / "docs" / "index.md").exists()
    docs_pages = [p for p in (ROOT / "docs").rglob("*.md") if p.name not in book.SITE_PAGES]
    assert counts["docs"] == len(docs_pages)
    assert counts["notebooks"] == len(NOTEBOOKS)
    # the README's links into notebooks/ still resolve from the staged README
    assert (stage / "notebooks" / NOTEBOOKS[0].name).is_file()


@needs_checkout
def test_every_live_panel_becomes_a_note_and_nothing_else_changes(staged):
    stage, counts = staged
    expected = 0
    for path in NOTEBOOKS:
        original = json.loads(path.read_text())
        copy = json.loads((stage / "notebooks" / path.name).read_text())
        assert len(copy["cells"]) == len(original["cells"])
        for a, b in zip(original["cells"], copy["cells"], strict=True):
            assert a["source"] == b["source"]
            for oa, ob in zip(a.get("outputs", []), b.get("outputs", []), strict=True):
                if WIDGET_MIME in oa.get("data", {}):
                    expected += 1
                    assert ob["data"] == {
                        "text/html": book.widget_note(oa["data"].get("image/png"))
                    }
                    if "image/png" in oa["data"]:  # the panel's figure stays on the page, once
                        assert ob["data"]["text/html"].count("data:image/png;base64,") == 1
                else:
                    assert oa == ob, f"{path.name}: an output other than a panel changed"
    assert expected > 0 and counts["widgets"] == expected


@needs_checkout
def test_the_colab_cell_is_removed_from_the_site_only(staged):
    stage, _ = staged
    for path in NOTEBOOKS:
        cells = json.loads((stage / "notebooks" / path.name).read_text())["cells"]
        tagged = [c for c in cells if "remove-cell" in c.get("metadata", {}).get("tags", [])]
        assert ["".join(c["source"]) for c in tagged] == [COLAB_CELL], path.name


def test_inline_code_links():
    notebooks = {"06_gaussian_processes", "08_pilco"}
    names = book.public_names()
    assert names["GaussianProcess"] == "pegtutor.gp.GaussianProcess"
    assert names["value_iteration"] == "pegtutor.mdp.value_iteration"
    assert book.link_target("pegtutor.gp", notebooks) == ("py", "pegtutor.gp")
    assert book.link_target("pegtutor.costs.expected_bump()", notebooks) == (
        "py",
        "pegtutor.costs.expected_bump",
    )
    assert book.link_target("GaussianProcess", notebooks, names) == (
        "py",
        "pegtutor.gp.GaussianProcess",
    )
    assert book.link_target("06_gaussian_processes", notebooks) == (
        "doc",
        "/notebooks/06_gaussian_processes",
    )
    assert book.link_target("notebooks/08_pilco.ipynb", notebooks) == ("doc", "/notebooks/08_pilco")
    assert book.link_target("99_not_a_notebook", notebooks) is None
    assert book.link_target("x = 1", notebooks, names) is None
    assert book.link_target("np.linalg.norm", notebooks, names) is None


def test_bad_arguments_are_named(tmp_path):
    with pytest.raises(ValueError, match="hub_url"):
        book.build(tmp_path / "site", hub_url="hub.example.edu")
    with pytest.raises(ValueError, match="out"):
        book.build(book.ROOT)  # the site must not replace the repository
    with pytest.raises(ValueError, match="root"):
        book.stage_sources(tmp_path, tmp_path / "stage")


def test_the_command_line_has_the_book_command(capsys):
    from pegtutor.__main__ import main

    with pytest.raises(SystemExit) as exit_info:
        main(["book", "--help"])
    assert exit_info.value.code == 0
    assert "--out" in capsys.readouterr().out


def _buttons(pagename: str, hub_url: str = "") -> dict[str, str]:
    from types import SimpleNamespace

    app = SimpleNamespace(
        config=SimpleNamespace(pegtutor_hub_url=hub_url),
        env=SimpleNamespace(
            found_docs={pagename},
            doc2path=lambda name: (
                Path(f"/stage/{name}.ipynb")
                if name.startswith("notebooks/")
                else Path(f"/stage/{name}.md")
            ),
        ),
    )
    context = {"header_buttons": []}
    book._launch_buttons(app, pagename, "page.html", context, None)
    (group,) = context["header_buttons"]
    return {b["text"]: b["url"] for b in group["buttons"]}


def test_launch_buttons_open_the_page_s_own_notebook():
    from pegtutor import launch

    nb = "notebooks/04_guided_q_learning"
    assert _buttons(nb) == {
        "Binder": launch.binder_url(f"{nb}.ipynb"),
        "Colab": launch.colab_url(f"{nb}.ipynb"),
    }
    # other pages open the course's first notebook
    assert _buttons("README")["Binder"] == launch.binder_url("notebooks/00_welcome.ipynb")
    # with a hub, a JupyterHub button (nbgitpuller) joins them
    hub = _buttons(nb, hub_url="https://hub.example.edu")
    assert hub["JupyterHub"] == launch.nbgitpuller_url("https://hub.example.edu", f"{nb}.ipynb")
