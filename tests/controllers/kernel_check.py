"""Helpers for the tests of compiled kernels (not a test module).

``run_without_jit(nodeid)`` runs one pytest node in a subprocess with ``UAM_NO_JIT=1``:
the plain-Python kernels there look their helpers up at call time, so a test can
patch a helper (e.g. a printed formula of the thesis) into the law. Compiled kernels
freeze the helpers they call when they are compiled.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def run_without_jit(nodeid: str, timeout_s: float = 600.0) -> None:
    """Run the pytest node ``nodeid`` (relative to the project root) with ``UAM_NO_JIT=1``."""
    env = {**os.environ, "UAM_NO_JIT": "1"}
    res = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", nodeid],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout_s,
    )
    assert res.returncode == 0, f"{nodeid} under UAM_NO_JIT=1:\n{res.stdout}\n{res.stderr}"
