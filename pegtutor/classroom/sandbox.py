"""A student's kernel in a bubblewrap sandbox while ``classroom grade`` runs it.

Grading executes student code.  Without a sandbox it runs with the teacher's rights: it can
read, change and delete whatever the teacher can, and use the network.  With bubblewrap
(``bwrap``, Debian's package ``bubblewrap``) each notebook's kernel runs in a sandbox
(:func:`sandbox_command`) that has

- the whole system read-only (``--ro-bind / /``), with the grading's output folder and the
  class's submissions hidden (an empty read-only folder in their place);
- a writable working folder of its own, a size-limited ``tmpfs`` where the notebook runs
  (the student's handed-in files visible in it, read-only), and a private size-limited ``/tmp``
  (``HOME`` points there): what it writes vanishes with the kernel, and filling them ends in
  "No space left on device" for this kernel only;
- no network (``--unshare-net``: no interface but its own loopback), its own process, IPC and
  host-name namespaces, and it dies with the grader (``--die-with-parent``);
- limits (``prlimit``): at most ``max_processes`` processes (a fork bomb fails with
  ``EAGAIN``), no file larger than ``max_file_bytes``.

The kernel talks to the grader over Unix sockets (``transport = "ipc"``) in one folder shared
with the grader, ``socket_dir``, the only place on disk it can write (each file capped at
``max_file_bytes``).  When the grader runs as root, the kernel does not: bubblewrap sets up
the mounts as root and ``setpriv`` then runs the kernel as a user of its own (a uid of
nobody's, drawn for this sandbox, no groups, no capabilities), since the process limit does not
apply to root and counts every process of a uid: a fork bomb in one sandbox must not use up
another's processes; the folders of Python and the course that such a user could not reach (a
``/root`` of mode 700, say) are shown to it read-only on an empty folder.  Otherwise bubblewrap runs unprivileged in a user namespace of
its own.

:class:`SandboxedKernelManager` (from :func:`kernel_manager_class`) is the kernel manager
nbgrader's executor gets.  Described in ``docs/teaching.md`` (section "Student code and your
computer"); taught nowhere.
"""

from __future__ import annotations

import os
import secrets
import shutil
import stat
import subprocess
import sys
import uuid
from dataclasses import dataclass, field
from pathlib import Path

__all__ = [
    "Sandbox",
    "find_bwrap",
    "kernel_manager_class",
    "make_socket_dir",
    "sandbox_command",
]

UIDS = (10**6, 2**31 - 2)  # a root grader's kernels run as a uid drawn from these (no one's)


def _fresh_uid() -> int:
    return UIDS[0] + secrets.randbelow(UIDS[1] - UIDS[0])


def find_bwrap() -> str | None:
    """The ``bwrap`` executable if it is installed and can make a sandbox here, else None."""
    bwrap = shutil.which("bwrap")
    if bwrap is None or shutil.which("prlimit") is None:
        return None
    probe = [bwrap, "--ro-bind", "/", "/", "--dev", "/dev", "--proc", "/proc"]
    probe += [*_namespaces(), "true"]
    try:
        ok = subprocess.run(probe, capture_output=True, timeout=30).returncode == 0
    except (OSError, subprocess.SubprocessError):
        ok = False
    return bwrap if ok else None


def _namespaces() -> list[str]:
    spaces = ["--unshare-pid", "--unshare-net", "--unshare-ipc", "--unshare-uts"]
    return spaces + ([] if os.geteuid() == 0 else ["--unshare-user"])


@dataclass(frozen=True)
class Sandbox:
    """How a kernel is confined (see the module's docstring).

    Attributes
    ----------
    bwrap : str
        The bubblewrap executable.
    socket_dir : str
        The folder of the kernel's connection file and sockets (shared with the grader).
    hide : tuple of str
        Folders the kernel must not see (the grading's output, the submissions).
    work_bytes, tmp_bytes : int
        Sizes of the kernel's working folder and of its ``/tmp``.
    max_processes : int
        Processes (threads included) the kernel may have at once.
    max_file_bytes : int
        Largest file it may write.
    uid : int
        The user a root grader's kernel runs as (drawn afresh for each sandbox).
    show : tuple of str
        Files or folders shown read-only even where they would be hidden (the teacher's
        checker files, in ``/tmp`` or the output folder, say).  Python's own folders (the
        interpreter, ``sys.path``) are always shown.
    """

    bwrap: str
    socket_dir: str
    hide: tuple[str, ...] = ()
    work_bytes: int = 512 * 2**20
    tmp_bytes: int = 512 * 2**20
    max_processes: int = 256
    max_file_bytes: int = 256 * 2**20
    uid: int = field(default_factory=_fresh_uid)
    show: tuple[str, ...] = ()


def _unreachable_by_others(path: Path) -> Path | None:
    """The outermost folder on the way to ``path`` that others may not enter, or None."""
    for parent in [*reversed(path.parents), path]:
        try:
            mode = parent.stat().st_mode
        except OSError:
            return None
        if stat.S_ISDIR(mode) and not mode & stat.S_IXOTH:
            return parent
    return None


def _python_paths() -> list[Path]:
    found = {Path(os.path.realpath(sys.executable)).parent}
    for entry in [sys.prefix, sys.base_prefix, sys.exec_prefix, *sys.path]:
        if entry and os.path.isdir(entry):
            found.add(Path(os.path.realpath(entry)))
    return sorted(found)


def _matplotlib_cache() -> Path:
    """The grader's matplotlib cache folder (as ``matplotlib.get_cachedir`` finds it)."""
    if os.environ.get("MPLCONFIGDIR"):
        return Path(os.environ["MPLCONFIGDIR"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "matplotlib"


def sandbox_command(sandbox: Sandbox, cmd: list[str], cwd: str) -> list[str]:
    """``cmd`` (a kernel's command line) wrapped to run in the sandbox, in folder ``cwd``."""
    root = os.geteuid() == 0
    args = [
        "prlimit",
        f"--nproc={sandbox.max_processes}",
        f"--fsize={sandbox.max_file_bytes}",
        "--core=0",
        "--",
        sandbox.bwrap,
        "--ro-bind", "/", "/",
        "--dev", "/dev",
        "--proc", "/proc",
        *_namespaces(),
        "--die-with-parent",
        "--perms", "01777", "--size", str(sandbox.tmp_bytes), "--tmpfs", "/tmp",
        "--perms", "01777", "--size", str(sandbox.tmp_bytes), "--tmpfs", "/dev/shm",
    ]  # fmt: skip
    for folder in sandbox.hide:
        if os.path.isdir(folder):
            args += ["--perms", "0555", "--size", "65536", "--tmpfs", os.path.realpath(folder)]
    covered = [Path("/tmp"), Path("/dev/shm")]  # folders replaced by an empty tmpfs
    covered += [Path(os.path.realpath(f)) for f in sandbox.hide if os.path.isdir(f)]
    if root:  # the folders of Python the kernel's user could not reach: empty, then shown
        blocked = {b for p in _python_paths() if (b := _unreachable_by_others(p)) is not None}
        for folder in sorted(blocked, key=lambda p: len(p.parts)):
            if not any(folder != other and other in folder.parents for other in blocked):
                args += ["--perms", "0755", "--size", "65536", "--tmpfs", str(folder)]
                covered.append(folder)
    made: set[Path] = set()
    for path in [*_python_paths(), *(Path(os.path.realpath(p)) for p in sandbox.show)]:
        top = next((c for c in covered if c == path or c in path.parents), None)
        if top is None or not path.exists():
            continue  # visible as it is
        # the folders on the way, made by hand: bubblewrap would make them mode 700
        for folder in [p for p in reversed(path.parents) if top in p.parents]:
            if folder not in made:
                made.add(folder)
                args += ["--perms", "0755", "--dir", str(folder)]
        args += ["--ro-bind", str(path), str(path)]
    work = os.path.realpath(cwd)
    args += ["--perms", "01777", "--size", str(sandbox.work_bytes), "--tmpfs", work]
    for entry in sorted(os.listdir(work)):  # the handed-in files, read-only
        args += ["--ro-bind", os.path.join(work, entry), os.path.join(work, entry)]
    # matplotlib's font list, read-only in a writable cache folder: without it every kernel
    # would spend seconds rebuilding it
    mpl = "/tmp/.cache/matplotlib"
    args += ["--perms", "01777", "--dir", "/tmp/.cache", "--perms", "01777", "--dir", mpl]
    args += ["--setenv", "MPLCONFIGDIR", mpl]
    for font_list in sorted(_matplotlib_cache().glob("fontlist-*.json")):
        args += ["--ro-bind", str(font_list), f"{mpl}/{font_list.name}"]
    socket_dir = os.path.realpath(sandbox.socket_dir)
    args += ["--bind", socket_dir, socket_dir, "--chdir", work, "--setenv", "HOME", "/tmp"]
    # (ipykernel exits when its parent is pid 1, as bubblewrap is in its pid namespace;
    # --die-with-parent ends the kernel with the grader instead)
    args += ["--unsetenv", "JPY_PARENT_PID", "--"]
    if root:
        args += [
            "setpriv",
            f"--reuid={sandbox.uid}",
            f"--regid={sandbox.uid}",
            "--clear-groups",
            "--bounding-set=-all",
            "--no-new-privs",
        ]
    return args + list(cmd)


def kernel_manager_class(sandbox: Sandbox):
    """The kernel manager class whose kernels start in ``sandbox`` (jupyter_client's async one)."""
    from jupyter_client.manager import AsyncKernelManager

    class SandboxedKernelManager(AsyncKernelManager):
        """Kernels over Unix sockets in ``sandbox.socket_dir``, started in the sandbox."""

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.transport = "ipc"
            name = f"k-{uuid.uuid4().hex[:8]}"
            self.connection_file = os.path.join(sandbox.socket_dir, f"{name}.json")
            self.ip = os.path.join(sandbox.socket_dir, name)

        @property
        def kernel_spec(self):
            # an interrupt is a message, not SIGINT: the signal would reach bubblewrap (and
            # end the sandbox), not the kernel inside it
            spec = super().kernel_spec
            if spec is not None:
                spec.interrupt_mode = "message"
            return spec

        def write_connection_file(self, **kwargs):
            super().write_connection_file(**kwargs)
            if os.geteuid() == 0:  # the kernel runs as sandbox.uid: let it read this file
                os.chown(self.connection_file, sandbox.uid, sandbox.uid)

        def format_kernel_cmd(self, extra_arguments=None):
            cmd = super().format_kernel_cmd(extra_arguments)
            cwd = self._launch_args.get("cwd") or os.getcwd()
            return sandbox_command(sandbox, cmd, cwd)

    return SandboxedKernelManager


def make_socket_dir(parent: str | os.PathLike, uid: int) -> str:
    """A fresh folder for a kernel's sockets under ``parent``, writable by the kernel (whose
    user, when the grader is root, is ``uid``)."""
    path = Path(parent) / "sockets"
    path.mkdir(parents=True, exist_ok=True)
    if os.geteuid() == 0:
        os.chown(path, uid, uid)
    return str(path)
