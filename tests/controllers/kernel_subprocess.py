"""Run a kernel script compiled and with ``UAM_NO_JIT=1``, to compare them bitwise.

Not a test module. ``uam_pin.jit`` reads ``UAM_NO_JIT`` once, at import, so the
plain-Python run needs a fresh interpreter. The script calls ``dump(name=array, ...)``
(defined by the preamble below) once; the arrays travel as ``float.hex`` strings,
so the comparison sees every bit.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

_ROOT = Path(__file__).resolve().parents[2]

_PREAMBLE = r"""
import json as _json
import numpy as _np
from uam_pin.jit import JIT_ENABLED as _JIT

def dump(**arrays):
    arrays["_jit"] = _np.array([1.0 if _JIT else 0.0])
    print(_json.dumps({k: [[float(x).hex() for x in _np.ravel(row)] for row in _np.atleast_2d(a)]
                       for k, a in arrays.items()}))
"""


def run_kernel_script(script: str, *, no_jit: bool) -> dict[str, np.ndarray]:
    """The arrays ``script`` dumps, run compiled (``no_jit=False``) or as plain Python."""
    env = dict(os.environ)
    env.pop("UAM_NO_JIT", None)
    if no_jit:
        env["UAM_NO_JIT"] = "1"
    out = subprocess.run(
        [sys.executable, "-c", _PREAMBLE + script],
        env=env, cwd=_ROOT, capture_output=True, text=True, check=False,
    )  # fmt: skip
    if out.returncode != 0:
        raise RuntimeError(f"kernel script failed (UAM_NO_JIT={no_jit}):\n{out.stderr}")
    data = json.loads(out.stdout)
    return {k: np.array([[float.fromhex(x) for x in row] for row in v]) for k, v in data.items()}


def assert_compiled_equals_python(script: str) -> dict[str, np.ndarray]:
    """Run ``script`` both ways and assert every dumped array is bitwise equal; the
    compiled arrays are returned for further checks."""
    compiled = run_kernel_script(script, no_jit=False)
    plain = run_kernel_script(script, no_jit=True)
    assert compiled.pop("_jit")[0, 0] == 1.0, "numba did not compile the kernels"
    assert plain.pop("_jit")[0, 0] == 0.0
    assert compiled.keys() == plain.keys()
    for key in compiled:
        assert compiled[key].shape == plain[key].shape, key
        np.testing.assert_array_equal(compiled[key], plain[key], err_msg=key)
    return compiled
