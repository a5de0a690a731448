"""SIGINT and SIGTERM end a `uam run` as ``interrupted``, with a valid run folder.

Each run is a subprocess, signalled once its ``config.toml`` exists (from then on
the pipeline's handler is installed), at a few delays: early (the first steps, the
numba kernels compiling or running), and later (inside the loop, where a signal
lands inside a compiled law part of the time). The process must exit 128 + the
signal number and leave result.npz, summary.json (status ``interrupted``, no
pending outputs) and config.toml, and no temporary file.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]

#: Long runs, so that every delay lands before the end (each would take > 20 s).
RUNS = {
    "hover": ["hover", "--duration", "60"],
    "pick-and-place": ["pick-and-place"],  # IOABSC (the scenario's default), a numba kernel
    "ibvs-line": ["ibvs-line"],  # noise-free, exact focal length (the scenario's defaults)
}
#: Seconds after config.toml appears, per signal: four moments per run in all (12
#: subprocesses, about 50 s of wall and 25 s of CPU time here, mostly start-up).
DELAYS = {signal.SIGINT: (0.0, 0.6), signal.SIGTERM: (0.3, 1.1)}


def _interrupt(args: list[str], out: Path, signum: int, delay: float) -> int:
    cmd = [sys.executable, "-m", "sim.cli", "run", *args, "--out", str(out),
           "--no-plots", "--no-replay", "--quiet"]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 120.0
        while not (out / "config.toml").exists():
            assert proc.poll() is None, f"ended before config.toml: {proc.communicate()}"
            assert time.monotonic() < deadline, "no config.toml after 120 s"
            time.sleep(0.02)
        time.sleep(delay)
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert "Traceback" not in err, err
    return proc.returncode


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("run", list(RUNS))
def test_a_signal_ends_the_run_interrupted_with_a_valid_folder(run, signum, tmp_path):
    for delay in DELAYS[signum]:
        out = tmp_path / f"{run}-{delay:g}"
        assert _interrupt(RUNS[run], out, signum, delay) == 128 + signum
        assert sorted(p.name for p in out.iterdir()) == [
            "config.toml", "result.npz", "summary.json"
        ]  # fmt: skip
        summary = json.loads((out / "summary.json").read_text())
        assert summary["status"] == "interrupted"
        assert signal.Signals(signum).name in summary["reason"]
        assert "outputs_pending" not in summary and summary["schema_version"] >= 1
        with np.load(out / "result.npz") as npz:
            t = npz["t"]
            assert len(t) >= 1 and np.all(np.isfinite(npz["q"]))
        assert summary["metrics"]["simulated_time_s"] == pytest.approx(t[-1])
