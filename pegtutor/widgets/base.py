"""The common base of the course's panels (see :mod:`pegtutor.widgets`)."""

from __future__ import annotations

from collections.abc import Sequence

import ipywidgets as W
import matplotlib.pyplot as plt

PLACEHOLDER = "An interactive panel ({name}): run this cell to use it."
"""What a stored notebook shows for a panel whose figure cannot be shown, before its cell runs.

A notebook saved with outputs keeps each panel only as a reference to widget state that lives
in the kernel.  Until the cell runs again, JupyterLab (which renders a stored, untrusted output
only in a safe format) and GitHub fall back to the output's ``image/png``, the figure the panel
drew (see :meth:`FigurePanel._repr_mimebundle_`), or, without one, to its ``text/plain``.
ipywidgets puts the widget's ``repr`` there (``VBox(children=...)``), which reads like a broken
install, so the panels put this sentence there instead.
"""


def _in_kernel() -> bool:
    """Whether we run inside a Jupyter kernel (where widgets can be shown)."""
    try:
        from IPython import get_ipython
    except ImportError:
        return False
    shell = get_ipython()
    return shell is not None and getattr(shell, "kernel", None) is not None


class FigurePanel:
    """Controls on top, a figure below; ``redraw`` is called whenever a control changes.

    Subclasses implement ``draw(self) -> matplotlib.figure.Figure`` from the controls'
    current values.  A ``ValueError`` raised by ``draw`` (an impossible setting) is shown to
    the learner as a message, and the previous figure is kept.

    Parameters
    ----------
    controls
        The widgets whose changes trigger a redraw (sliders, dropdowns, ...).
    buttons
        Buttons shown with the controls; their handlers are connected by the subclass.
    """

    def __init__(self, controls: Sequence[W.Widget], buttons: Sequence[W.Button] = ()):
        self.controls = list(controls)
        self.buttons = list(buttons)
        self.output = W.Output()
        self.label = W.HTML()
        self.figure = None
        self.message = ""
        self.n_draws = 0
        for control in self.controls:
            control.observe(lambda _change: self.redraw(), names="value")
        rows = [W.HBox(self.controls[i : i + 3]) for i in range(0, len(self.controls), 3)]
        if self.buttons:
            rows.append(W.HBox(self.buttons))
        self.widget = W.VBox([*rows, self.label, self.output])
        self.redraw()

    def draw(self):  # pragma: no cover - implemented by subclasses
        raise NotImplementedError

    def redraw(self) -> None:
        """Draw the figure for the current control values and show it."""
        try:
            fig = self.draw()
        except ValueError as err:
            self.message = str(err)
            self.label.value = f"<b style='color:#b00'>Not possible:</b> {err}"
            return
        self.message = ""
        self.label.value = ""
        if self.figure is not None:
            plt.close(self.figure)
        self.figure = fig
        self.n_draws += 1
        if _in_kernel():
            from IPython.display import display

            self.output.clear_output(wait=True)
            with self.output:
                display(fig)
        plt.close(fig)

    def __repr__(self) -> str:
        return PLACEHOLDER.format(name=type(self).__name__)

    def _repr_mimebundle_(self, **kwargs) -> tuple[dict, dict]:
        """The widget's own bundle, with the figure as ``image/png`` and :data:`PLACEHOLDER`.

        A live kernel's front end shows the widget; a notebook read without one (stored and
        reopened, on GitHub, on the course's web site) shows the ``image/png``: the figure the
        panel drew when its cell ran, so each panel appears once, live or as a picture.
        Returns ``(data, metadata)``, as IPython's display protocol allows.
        """
        data = self.widget._repr_mimebundle_(**kwargs)
        metadata: dict = {}
        data["text/plain"] = repr(self)
        if self.figure is not None and _in_kernel():
            from IPython import get_ipython

            # the same formatter (and so the same bytes) as displaying the figure in a cell
            fig_data, fig_meta = get_ipython().display_formatter.format(
                self.figure, include={"image/png"}
            )
            if "image/png" in fig_data:
                data["image/png"] = fig_data["image/png"]
                if "image/png" in fig_meta:
                    metadata["image/png"] = fig_meta["image/png"]
        return data, metadata

    def _ipython_display_(self) -> None:
        from IPython.display import display

        data, metadata = self._repr_mimebundle_()
        display(data, metadata=metadata, raw=True)
