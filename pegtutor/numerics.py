"""Pin the CPU code paths of numpy and OpenBLAS, so that stored outputs and reports reproduce.

numpy and OpenBLAS choose their kernels by the CPU they find.  On a machine with AVX-512,
numpy computes float64 ``exp``, ``sin`` and ``cos`` with its own vectorised code, which
differs from the C library's in the last bit, and OpenBLAS multiplies matrices with kernels
that add in another order; on a machine with AVX2 only, both take other paths.  Most of the
course does not notice, but PILCO's later trials are chaotic in those bits: two CPUs, same
seed, can give different trials, and a notebook's stored output then fails its nbval check.

So the course's notebooks are executed (``tools/run_notebook.py``) and tested (pytest, through
``tests/conftest.py``), and ``python -m pegtutor reproduce`` runs its experiments (unless given
``--native-numerics``), with the AVX2 code paths on every x86-64 machine that has AVX2, which
is nearly all of them:

- ``NPY_DISABLE_CPU_FEATURES`` switches off numpy's AVX-512 dispatch targets;
- ``OPENBLAS_CORETYPE=Haswell`` makes OpenBLAS (numpy's and scipy's) use its AVX2 kernels.

Both are read when a process loads the library, so they are set in the environment of
processes not yet started: pytest's workers, every notebook kernel, ``reproduce`` itself
(which sets them before it loads numpy) and its worker processes.  On other machines
(ARM, or x86-64 without AVX2) nothing is set, and a chaotic run may differ from the stored
outputs.  A learner who wants the stored numbers exactly can start JupyterLab with the same
two variables.
"""

from __future__ import annotations

import os
import platform
from collections.abc import Mapping, MutableMapping
from pathlib import Path

PINNED = {
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR",
    "OPENBLAS_CORETYPE": "Haswell",
}


def has_avx2(cpuinfo: Path = Path("/proc/cpuinfo")) -> bool:
    """Whether this is an x86-64 Linux machine whose CPU has AVX2 and FMA (read from
    ``/proc/cpuinfo``, so without loading numpy)."""
    if platform.machine().lower() not in {"x86_64", "amd64"}:
        return False
    try:
        text = cpuinfo.read_text()
    except OSError:
        return False
    for line in text.splitlines():
        if line.startswith("flags"):
            flags = set(line.split(":", 1)[1].split())
            return {"avx2", "fma"} <= flags
    return False


def pin_numerics(
    environ: MutableMapping[str, str] = os.environ, cpuinfo: Path = Path("/proc/cpuinfo")
) -> dict[str, str]:
    """Set the variables of ``PINNED`` in ``environ`` where the machine has AVX2
    (:func:`has_avx2` of ``cpuinfo``).

    A variable the user has set already is left alone.  Returns what was set.
    """
    if not has_avx2(cpuinfo):
        return {}
    added = {k: v for k, v in PINNED.items() if k not in environ}
    environ.update(added)
    return added


def describe(environ: Mapping[str, str] = os.environ) -> str:
    """One line for a report: which code paths this process's environment asks for."""
    if all(environ.get(k) == v for k, v in PINNED.items()):
        return "numpy's and OpenBLAS's AVX2 code paths (pinned, pegtutor.numerics)"
    return "this CPU's own code paths of numpy and OpenBLAS (not pinned)"


#: The environment variable that chooses PILCO's kernels (:func:`compiled_kernels`).
KERNELS_VARIABLE = "PEGTUTOR_KERNELS"


def compiled_kernels(environ: Mapping[str, str] = os.environ) -> bool:
    """Whether long-term prediction takes its compiled kernels (numba): moment matching's
    (:mod:`pegtutor.mm_kernels`), the policies' moments (:mod:`pegtutor.policy_kernels`) and
    the angles' and costs' (:mod:`pegtutor.step_kernels`).  Only if ``PEGTUTOR_KERNELS`` is
    ``compiled``; ``numpy`` or unset: the NumPy code the notebooks teach, which the compiled
    kernels are tested against (they agree to rounding, not bit for bit).

    Raises
    ------
    ValueError
        ``PEGTUTOR_KERNELS`` is set to anything else.
    """
    choice = environ.get(KERNELS_VARIABLE, "numpy").strip().lower()
    if choice not in {"compiled", "numpy"}:
        raise ValueError(f"{KERNELS_VARIABLE} must be 'compiled' or 'numpy'; got {choice!r}")
    return choice == "compiled"
