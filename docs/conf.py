"""Sphinx configuration of the course's web site: ``python -m pegtutor book --out DIR``.

The site is built by ``pegtutor.book.build``, which lays the sources out in a staging folder
the way they sit in the repository (README.md, CONTRIBUTING.md, notebooks/, docs/) and runs
Sphinx with this folder as its configuration folder.  ``docs/index.md`` becomes the site's
root page and ``docs/api.md`` its API page (both written as if they sat in the repository's
root); every other Markdown page in ``docs/`` is picked up by a glob in the root page's
table of contents.

The notebooks are rendered as stored, with their outputs (myst-nb, no execution).  Nothing is
fetched from the internet when building or reading the site: MathJax is bundled
(sphinx-mathjax-offline), the theme ships its icons, and widget JavaScript from a CDN is off.
"""

from pegtutor import __version__
from pegtutor.launch import BRANCH, REPOSITORY_URL

project = "pegtutor"
author = "the pegtutor authors"
copyright = "the pegtutor authors (MIT licence)"
release = version = __version__

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax 3 served from _static/mathjax, not from a CDN
    "pegtutor.book",  # launch buttons, links to the API and between notebooks
]

root_doc = "index"
# .rst first: autosummary writes its generated API pages with the first suffix
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = ["_build", "**.ipynb_checkpoints", "**/.*"]
suppress_warnings = [
    "myst.header",  # notebooks open with "# NN · Title" then "##" sections
    # "Further reading" links point at references.md#key, an HTML anchor (<a id="key">) that
    # GitHub and the site both follow but MyST does not see; tests/test_book.py follows every
    # link of the built site, fragment included
    "myst.xref_missing",
]

# -- notebooks: shown as stored (executed), never run -------------------------------------
nb_execution_mode = "off"
nb_ipywidgets_js = {}  # no require.js / widget manager from a CDN (panels need a kernel anyway)
nb_merge_streams = True
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
myst_dmath_double_inline = True

# -- the API pages ------------------------------------------------------------------------
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "show-inheritance": False}
autodoc_typehints = "description"
autodoc_member_order = "bysource"
napoleon_numpy_docstring = True
napoleon_google_docstring = False
napoleon_use_rtype = False
napoleon_use_ivar = True  # "Attributes" as fields: autodoc documents the members themselves

# -- HTML ---------------------------------------------------------------------------------
html_theme = "sphinx_book_theme"
html_title = "pegtutor: a block, a hole, and two ways to learn"
html_static_path = ["_static"]  # docs/_static: the site's own small stylesheet
html_css_files = ["pegtutor.css"]
html_copy_source = False  # the notebooks are in the repository; no 8 MB of _sources
html_show_sourcelink = False
html_last_updated_fmt = None
html_theme_options = {
    "repository_url": REPOSITORY_URL,
    "repository_branch": BRANCH,
    "path_to_docs": "",
    "use_repository_button": True,
    "use_download_button": False,
    "show_navbar_depth": 1,
    # the sidebar opens only the section of the page being read (every other section is one
    # link), instead of carrying the 70 API pages on every page: the site builds ~30 % faster
    "collapse_navbar": True,
    "show_toc_level": 2,
    "navigation_with_keys": False,
    # launch buttons come from pegtutor.book (every page, links from pegtutor.launch)
}
html_context = {"default_mode": "light"}
