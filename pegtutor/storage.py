"""The one home for saving: atomic file writes and checked reads.

Every file the package writes goes through :func:`atomic_write` (or a helper built on it):
the bytes go to a temporary name in the target's folder, are flushed and ``fsync``-ed, and
the temporary file is renamed over the target with ``os.replace``.  A reader therefore sees
the old file or the new one, never half of one, whatever instant the writer is killed at.
Nothing is saved with pickle (``.npz`` with ``allow_pickle=False``, JSON, CSV, text).  A file
that cannot be read back raises :class:`DamagedFileError`, naming it.

This module is a leaf: it imports nothing of pegtutor, so every module can save through it.
PILCO's checkpoint format, built on these writers, is :mod:`pegtutor.pilco.checkpoint`.

Used by PILCO's checkpoints, the GPs' ``save``/``load``, the arm's recorder, the demo videos
and the reproduce report.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import tempfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import numpy as np

__all__ = [
    "DamagedFileError",
    "atomic_path",
    "atomic_write",
    "npz_bytes",
    "read_json",
    "read_npz",
    "save_figure",
    "write_csv",
    "write_json",
    "write_npz",
    "write_rows_csv",
    "write_text",
]

_UMASK = os.umask(0o022)
os.umask(_UMASK)  # (reading the umask means setting it; it is put back at once)


class DamagedFileError(ValueError):
    """A file that should hold saved data cannot be used; the message names it and says why."""

    def __init__(self, path: str | Path, problem: str):
        self.path = Path(path)
        super().__init__(f"{self.path} is damaged: {problem}")


# -- atomic writes --------------------------------------------------------------------------------
def _fsync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):  # not every platform can open a directory
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path (same folder, same extension) that becomes ``path`` on success.

    For writers that need a file name (OpenCV's video writer, matplotlib).  The temporary
    file is fsync-ed and renamed over ``path``; if the block raises, it is removed.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=path.parent
    )
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        # mkstemp makes the file private (0600); give it the mode a plain open() would
        os.chmod(tmp, path.stat().st_mode & 0o777 if path.exists() else 0o666 & ~_UMASK)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    _fsync_dir(path.parent)


def atomic_write(path: str | Path, data: bytes | Callable[[io.BufferedWriter], None]) -> Path:
    """Write ``data`` (bytes, or a function that writes to a binary file) to ``path`` atomically."""
    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        if callable(data):
            data(fh)
        else:
            fh.write(data)
        fh.flush()
    return path


def write_text(path: str | Path, text: str) -> Path:
    """Write a text file (UTF-8) atomically."""
    return atomic_write(path, text.encode("utf-8"))


def _json_default(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.integer, np.floating, np.bool_)):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"cannot save a {type(value).__name__} as JSON")


def write_json(path: str | Path, obj: object, indent: int | None = None) -> Path:
    """Write ``obj`` as JSON atomically (numpy arrays and scalars become lists and numbers)."""
    return write_text(path, json.dumps(obj, indent=indent, default=_json_default))


def read_json(path: str | Path, data: bytes | None = None) -> object:
    """Read a JSON file (or parse ``data``, its bytes already read, in its name); a missing or
    unreadable one raises ``FileNotFoundError`` / :class:`DamagedFileError` naming it."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8") if data is None else data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise DamagedFileError(path, f"not UTF-8 text ({err})") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as err:
        raise DamagedFileError(path, f"not valid JSON ({err})") from None


def npz_bytes(arrays: dict[str, np.ndarray], compressed: bool) -> bytes:
    """The bytes of an ``.npz`` file holding ``arrays`` (to hash them before writing)."""
    buf = io.BytesIO()
    (np.savez_compressed if compressed else np.savez)(buf, **arrays)
    return buf.getvalue()


def write_npz(path: str | Path, compressed: bool = False, **arrays) -> Path:
    """Write arrays to an ``.npz`` file atomically (``.npz`` is appended if missing, as numpy does)."""
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    for name, a in arrays.items():
        if np.asarray(a).dtype == object:
            raise ValueError(
                f"array {name!r} holds Python objects; they cannot be saved without pickle"
            )
    return atomic_write(path, npz_bytes(arrays, compressed))


def read_npz(path: str | Path, data: bytes | None = None) -> dict[str, np.ndarray]:
    """All arrays of an ``.npz`` file (no pickle); unreadable files raise :class:`DamagedFileError`."""
    path = Path(path)
    source = io.BytesIO(data) if data is not None else path
    try:
        with np.load(source, allow_pickle=False) as f:
            return {k: f[k] for k in f.files}
    except FileNotFoundError:
        raise
    except Exception as err:  # BadZipFile, EOFError, ValueError (pickled objects), OSError
        raise DamagedFileError(
            path, f"not a readable .npz file ({type(err).__name__}: {err})"
        ) from None


def write_csv(path: str | Path, header: Sequence[str], rows: Sequence[Sequence]) -> Path:
    """Write a CSV file (a header line, then ``rows``) atomically."""
    buf = io.StringIO(newline="")
    writer = csv.writer(buf)
    writer.writerow(list(header))
    writer.writerows(rows)
    return write_text(path, buf.getvalue())


def write_rows_csv(path: str | Path, rows: Sequence[dict]) -> Path:
    """Write dicts with the same keys as CSV lines (the keys of the first are the header)."""
    if not rows:
        raise ValueError("rows is empty: there are no rows to write")
    buf = io.StringIO(newline="")
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    return write_text(path, buf.getvalue())


def save_figure(fig, path: str | Path, **kwargs) -> Path:
    """``fig.savefig(path, **kwargs)``, atomically (the format follows the extension)."""
    path = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format=path.suffix.lstrip(".") or "png", **kwargs)
    return atomic_write(path, buf.getvalue())
