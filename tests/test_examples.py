"""The scripts of examples/ run, short, and do what they say."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from sim.core.status import RunStatus

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_load_uam_prints_symmetric_M_and_the_coupling(capsys):
    out = _load("load_uam").main([])
    M = out["M"]
    assert M.shape == (8, 8) and np.allclose(M, M.T)
    assert out["m"] == pytest.approx(1.8)
    assert np.linalg.norm(out["d_tau"]) > 0  # the moving arm acts on the vehicle
    assert "J_eta_eta" in capsys.readouterr().out


def test_run_scenario_flies_and_plots(tmp_path):
    out = _load("run_scenario").main(["--duration", "1.0", "--out", str(tmp_path)])
    assert out["status"] == RunStatus.COMPLETED and out["png"].is_file()
    assert out["error"][-1] < out["error"][0]  # 3 m off at the start, closing in


def test_run_batch_runs_every_case(capsys):
    rows = _load("run_batch").main(["--cases", "4", "--duration", "0.5"])
    assert len(rows) == 4 and all(r["status"] == RunStatus.COMPLETED for r in rows)
    assert "1 lockstep batch" in capsys.readouterr().out


def test_cem_beats_the_initial_gains_on_held_out_seeds(tmp_path):
    cem = _load("cem_gain_tuning")
    result = cem.tune(iterations=2, num_envs=32, episode_s=2.0, seed=0, log=lambda _m: None)
    before, after = result["held_out"]["before"], result["held_out"]["after"]
    assert result["tuned_gains"] != result["initial_gains"]
    assert after["return"].mean() > before["return"].mean()
    assert np.median(after["rms_error_m"]) < np.median(before["rms_error_m"])
    assert cem.plot(result, tmp_path / "curve.png").is_file()
