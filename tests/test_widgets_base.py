"""What a panel leaves in a stored notebook: an honest placeholder, not a widget repr."""

import matplotlib
import pytest

from pegtutor.widgets.base import PLACEHOLDER, FigurePanel
from pegtutor.widgets.scene import SceneExplorer

matplotlib.use("Agg")

VIEW = "application/vnd.jupyter.widget-view+json"


def test_display_bundle_is_the_widget_view_with_a_placeholder_as_text():
    panel = SceneExplorer()
    bundle, _metadata = panel._repr_mimebundle_()
    assert "image/png" not in bundle  # outside a kernel there is no inline figure format
    # the live view is the panel's own VBox: the front end renders exactly that model
    assert bundle[VIEW]["model_id"] == panel.widget.model_id
    assert bundle["text/plain"] == PLACEHOLDER.format(name="SceneExplorer")
    # what ipywidgets itself would have stored, and what a learner must not see
    assert panel.widget._repr_mimebundle_()["text/plain"].startswith("VBox(children=")
    assert "children=" not in bundle["text/plain"]
    assert "run this cell" in bundle["text/plain"]


@pytest.mark.parametrize(
    "module, name",
    [
        ("pegtutor.widgets.mdp", "ValueIterationExplorer"),
        ("pegtutor.widgets.costs", "ConstrainedCostPanel"),
    ],
)
def test_every_panel_class_inherits_the_placeholder(module, name):
    import importlib

    cls = getattr(importlib.import_module(module), name)
    assert issubclass(cls, FigurePanel)
    assert cls.__repr__ is FigurePanel.__repr__
    assert cls._ipython_display_ is FigurePanel._ipython_display_


def test_in_a_kernel_the_bundle_carries_the_figure_a_cell_would_show():
    """A stored panel shows its figure once: the PNG in its own output, the same bytes as
    displaying ``panel.figure`` in a cell (IPython's inline formatter, run in a real shell)."""
    from IPython.core.interactiveshell import InteractiveShell
    from IPython.core.pylabtools import select_figure_formats

    from pegtutor.widgets import base

    shell = InteractiveShell.instance()
    select_figure_formats(shell, {"png"})  # what the inline backend registers in a kernel
    try:
        real, base._in_kernel = base._in_kernel, lambda: True
        panel = SceneExplorer()
        bundle, _metadata = panel._repr_mimebundle_()
    finally:
        base._in_kernel = real
    cell, _ = shell.display_formatter.format(panel.figure)
    assert bundle[VIEW]["model_id"] == panel.widget.model_id
    assert bundle["image/png"] == cell["image/png"]
    assert bundle["text/plain"] == PLACEHOLDER.format(name="SceneExplorer")
