"""Execute notebooks top to bottom in a fresh kernel and store them with their outputs.

    python tools/run_notebook.py notebooks/00_welcome.ipynb [more.ipynb ...]

Each notebook runs in its own folder (as nbval and JupyterLab run it), is saved with outputs
and execution counts 1..n, and with widget state stripped (GitHub refuses to render
notebooks whose ``metadata.widgets`` lacks a ``state`` key; the live widgets need a kernel
anyway).  The wall time of each notebook is printed: the course aims at about a minute.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import nbformat
from nbclient import NotebookClient


def strip_widget_state(nb: nbformat.NotebookNode) -> None:
    """Remove stored widget state from the notebook's metadata (in place)."""
    nb.metadata.pop("widgets", None)
    for cell in nb.cells:
        cell.metadata.pop("execution", None)


def run(path: Path, timeout: int = 900) -> float:
    """Execute ``path`` in place; return the wall time in seconds."""
    nb = nbformat.read(path, as_version=4)
    nb.metadata["kernelspec"] = {
        "name": "python3",
        "display_name": "Python 3",
        "language": "python",
    }
    client = NotebookClient(
        nb,
        timeout=timeout,
        kernel_name="python3",
        resources={"metadata": {"path": str(path.parent)}},
        record_timing=False,
    )
    t0 = time.perf_counter()
    client.execute()
    seconds = time.perf_counter() - t0
    strip_widget_state(nb)
    nbformat.write(nb, path)
    return seconds


if __name__ == "__main__":
    paths = [Path(p) for p in sys.argv[1:]] or sorted(Path("notebooks").glob("[0-9]*.ipynb"))
    for p in paths:
        print(f"{p}: {run(p):.1f} s", flush=True)
