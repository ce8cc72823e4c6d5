"""Interactive panels for the notebooks: a thin ipywidgets layer over pure functions.

Every panel draws with a pure function of its controls (``draw(...) -> Figure``), keeps the
last figure in ``panel.figure`` and the last error message in ``panel.message``, and shows
the figure in an ``Output`` widget when it runs inside a kernel.  So a panel is unit-tested
by setting a control's ``.value`` (or calling a button's ``.click()``) and looking at
``panel.figure`` -- no browser needed.  One module per notebook topic.
"""

from pegtutor.widgets.base import FigurePanel

__all__ = ["FigurePanel"]
