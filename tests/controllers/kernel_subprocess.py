"""Run code compiled and as plain Python (``UAM_NO_JIT=1``), to compare kernels bitwise.

Not a test module; the one subprocess runner of the kernel tests. ``uam_pin.jit``
reads ``UAM_NO_JIT`` once, at import, so the plain-Python run needs a fresh
interpreter:

- :func:`run_kernel_script` runs a script in a fresh interpreter, compiled or not. The
  script sees the dict ``INPUTS`` (the arrays given, as they were) and calls
  ``dump(name=array, ...)`` once. Arrays travel as ``.npz`` files, so every bit
  arrives; ``tests/controllers`` is on the script's ``sys.path`` (it may import the
  helpers and test modules there).
- :func:`assert_compiled_equals_python` runs a script both ways and asserts that
  every dumped array is bitwise equal (skips where numba is not installed).
- :func:`run_without_jit` runs one pytest node with ``UAM_NO_JIT=1``: the plain-Python
  kernels look their helpers up at call time, so a test can patch a helper (e.g. a
  printed formula of the thesis) into the law; compiled kernels freeze the helpers
  they call when they are compiled.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
_HERE = Path(__file__).resolve().parent

_PREAMBLE = r"""
import sys as _sys
_sys.path.insert(0, {here!r})
import numpy as _np
from uam_pin.jit import JIT_ENABLED as _JIT

with _np.load({path_in!r}) as _f:
    INPUTS = {{k: _f[k] for k in _f.files}}

def dump(**arrays):
    _np.savez({path_out!r}, _jit=_np.array(_JIT), **arrays)

"""


def _env(no_jit: bool) -> dict[str, str]:
    env = dict(os.environ)
    env.pop("UAM_NO_JIT", None)
    if no_jit:
        env["UAM_NO_JIT"] = "1"
    return env


def run_kernel_script(
    script: str, *, no_jit: bool, inputs: dict[str, np.ndarray] | None = None,
    timeout_s: float = 600.0,
) -> dict[str, np.ndarray]:
    """The arrays ``script`` dumps, run compiled (``no_jit=False``) or as plain Python.

    The entry ``"_jit"`` (0-d bool) says whether the run had numba's kernels.
    """
    with tempfile.TemporaryDirectory() as tmp:
        path_in, path_out = str(Path(tmp) / "in.npz"), str(Path(tmp) / "out.npz")
        np.savez(path_in, **(inputs or {}))
        code = _PREAMBLE.format(here=str(_HERE), path_in=path_in, path_out=path_out) + script
        out = subprocess.run(
            [sys.executable, "-c", code], env=_env(no_jit), cwd=ROOT, capture_output=True,
            text=True, check=False, timeout=timeout_s,
        )  # fmt: skip
        if out.returncode != 0:
            raise RuntimeError(f"kernel script failed (UAM_NO_JIT={no_jit}):\n{out.stderr}")
        with np.load(path_out) as f:
            return {k: f[k] for k in f.files}


def assert_compiled_equals_python(
    script: str, inputs: dict[str, np.ndarray] | None = None
) -> dict[str, np.ndarray]:
    """Run ``script`` compiled and as plain Python and assert every dumped array is
    bitwise equal (same shape, same bits: NaN payloads and the sign of zero count); the
    compiled arrays are returned for further checks. Skips when numba is missing."""
    if importlib.util.find_spec("numba") is None:
        pytest.skip("numba is not installed: nothing compiled to compare")
    compiled = run_kernel_script(script, no_jit=False, inputs=inputs)
    plain = run_kernel_script(script, no_jit=True, inputs=inputs)
    assert bool(compiled.pop("_jit")), "numba is installed but did not compile the kernels"
    assert not bool(plain.pop("_jit"))
    assert compiled.keys() == plain.keys()
    for key in compiled:
        a, b = compiled[key], plain[key]
        assert a.shape == b.shape and a.dtype == b.dtype, key
        if a.dtype.kind == "f":
            a, b = (np.ascontiguousarray(x).view(f"u{x.dtype.itemsize}") for x in (a, b))
        np.testing.assert_array_equal(a, b, err_msg=key)
    return compiled


def run_without_jit(nodeid: str, timeout_s: float = 600.0) -> None:
    """Run the pytest node ``nodeid`` (relative to the project root) with ``UAM_NO_JIT=1``."""
    res = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", nodeid],
        cwd=ROOT, env=_env(True), capture_output=True, text=True, timeout=timeout_s,
    )  # fmt: skip
    assert res.returncode == 0, f"{nodeid} under UAM_NO_JIT=1:\n{res.stdout}\n{res.stderr}"
