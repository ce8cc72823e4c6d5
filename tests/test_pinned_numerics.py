"""The pinned CPU code paths (``pinned_numerics.py``) reach the processes that compute.

The notebook kernels that nbval starts inherit pytest's environment, so the checks run a
fresh Python, as a kernel is, and ask numpy and OpenBLAS which paths they took.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from pinned_numerics import PINNED, has_avx2, pin_numerics

AVX512 = PINNED["NPY_DISABLE_CPU_FEATURES"].split()
PROBE = f"""
import json, numpy, threadpoolctl
from numpy._core._multiarray_umath import __cpu_features__ as features
import scipy.linalg  # loads scipy's own OpenBLAS beside numpy's
blas = [i.get("architecture") for i in threadpoolctl.threadpool_info()
        if i["internal_api"] == "openblas"]
print(json.dumps({{"avx512": [k for k in {AVX512!r} if features.get(k)], "blas": blas}}))
"""

needs_avx2 = pytest.mark.skipif(not has_avx2(), reason="the pins apply to x86-64 with AVX2")


@needs_avx2
def test_pytest_and_its_kernels_run_with_the_pins():
    for name, value in PINNED.items():
        assert os.environ.get(name) == value, name


@needs_avx2
def test_a_fresh_process_takes_the_avx2_paths_of_numpy_and_both_openblas():
    out = subprocess.run(
        [sys.executable, "-c", PROBE], capture_output=True, text=True, check=True, env=os.environ
    )
    probe = json.loads(out.stdout)
    assert probe["avx512"] == [], "numpy still dispatches to AVX-512"
    assert len(probe["blas"]) == 2, probe  # numpy's OpenBLAS and scipy's
    assert set(probe["blas"]) == {"Haswell"}, probe


def test_a_variable_the_user_set_is_kept(tmp_path, monkeypatch):
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text("processor\t: 0\nflags\t\t: fpu sse2 avx fma avx2 bmi2\n")
    monkeypatch.setattr("pinned_numerics.platform.machine", lambda: "x86_64")
    env = {"OPENBLAS_CORETYPE": "SkylakeX"}
    added = pin_numerics(env, cpuinfo)
    assert added == {"NPY_DISABLE_CPU_FEATURES": PINNED["NPY_DISABLE_CPU_FEATURES"]}
    assert env["OPENBLAS_CORETYPE"] == "SkylakeX"


@pytest.mark.parametrize(
    ("machine", "flags", "expected"),
    [
        ("x86_64", "fpu sse2 avx fma avx2", True),
        ("x86_64", "fpu sse2 avx", False),  # an old x86-64: no AVX2, nothing pinned
        ("aarch64", "fp asimd", False),  # ARM: other libraries' kernels altogether
    ],
)
def test_the_pins_apply_only_where_the_avx2_paths_exist(
    tmp_path, monkeypatch, machine, flags, expected
):
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text(f"processor\t: 0\nflags\t\t: {flags}\n")
    monkeypatch.setattr("pinned_numerics.platform.machine", lambda: machine)
    assert has_avx2(cpuinfo) is expected
    assert bool(pin_numerics({}, cpuinfo)) is expected
