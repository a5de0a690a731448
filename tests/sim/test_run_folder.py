"""`uam run` end to end: run folders, determinism, divergence, Ctrl-C, bad input."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from sim.app.run import execute
from sim.cli.uam import main
from sim.core.status import RunStatus
from sim.io.metrics import TRACKING_METRICS
from sim.io.run_folder import load_run
from sim.scenarios.config import RunConfig
from sim.scenarios.registry import SCENARIOS, scenario_config

ROOT = Path(__file__).resolve().parents[2]


def _sha(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_every_scenario_runs_end_to_end_headless(name, tmp_path):
    out = tmp_path / name
    rc = main(["run", name, "--duration", "0.3", "--out", str(out), "--quiet", "--no-replay"])
    assert rc == 0
    uam, arrays, summary, config = load_run(out)
    assert summary["status"] == "completed"
    assert config["scenario"] == name
    assert arrays["t"][-1] == pytest.approx(0.3)
    assert summary["schema_version"] == 1 and "outputs_pending" not in summary
    # one manifest for every scenario: the hash of the URDF that flew (IBVS included)
    assert summary["manifest"]["urdf_sha256"] == hashlib.sha256(uam.urdf.encode()).hexdigest()
    if name.startswith("ibvs"):
        assert summary["metrics"]["ibvs_status"] == "completed"
        assert (out / "plots" / "fig3_2a_features.png").is_file()
        return
    for key in ("rms_position_error_m", "max_position_error_m", "final_position_error_m",
                "max_position_error_after_settle_m", "rms_yaw_error_rad",
                "integral_abs_position_error_m_s", "saturation_fraction", "real_time_factor"):
        assert key in summary["metrics"]
    assert (out / "plots" / "pose.png").is_file()
    if name != "hover":  # the Ch. 4 scenarios fly the thesis's IOABSC by default (make demo)
        assert config["controller"] == "ioabsc" and "est_a_hat" in arrays
        assert (out / "plots" / "estimates_vs_truth.png").is_file()


def test_the_metrics_of_a_run_are_the_listed_ones(tmp_path):
    """sim.io.metrics.TRACKING_METRICS is what a sweep's [success] may bound: the keys
    summary.json has (with and without an arm)."""
    for arm in ("thesis", "none"):
        cfg = RunConfig.from_dict({**scenario_config("hover"), "duration": 0.2, "arm": arm})
        execute(cfg, tmp_path / arm, progress=False, plots=False, replay=False)
        _, _, summary, _ = load_run(tmp_path / arm)
        assert sorted(summary["metrics"]) == sorted(TRACKING_METRICS)


def test_same_config_and_seed_give_bitwise_identical_results(tmp_path):
    args = ["run", "figure8-moving-arm", "--duration", "0.5", "--quiet", "--no-replay",
            "--no-plots", "--seed", "7"]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    assert main([*args, "--out", str(tmp_path / "b")]) == 0
    assert _sha(tmp_path / "a" / "result.npz") == _sha(tmp_path / "b" / "result.npz")
    # and the written config.toml reproduces it
    rc = main(["run", "--config", str(tmp_path / "a" / "config.toml"), "--out",
               str(tmp_path / "c"), "--quiet", "--no-replay", "--no-plots"])
    assert rc == 0
    assert _sha(tmp_path / "a" / "result.npz") == _sha(tmp_path / "c" / "result.npz")


def test_divergence_is_data_with_a_valid_folder_and_nonzero_exit(tmp_path):
    """A controller gain of the wrong sign flips the vehicle: status 'diverged'."""
    cfg = tmp_path / "bad.toml"
    cfg.write_text('scenario = "hover"\nduration = 3.0\n[gains]\nk_R = 1e-6\nk_Omega = 1e-6\n'
                   '[initial]\neta = [0.6, 0.0, 0.0]\nomega_frd = [8.0, 0.0, 0.0]\n')
    out = tmp_path / "run"
    rc = main(["run", "--config", str(cfg), "--out", str(out), "--quiet", "--no-replay"])
    assert rc == 1
    _, arrays, summary, _ = load_run(out)
    assert summary["status"] == "diverged"
    assert "tilted" in summary["reason"] or "position" in summary["reason"]
    assert 0 < arrays["t"][-1] < 3.0
    assert np.all(np.isfinite(arrays["q"]))


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_interrupt_keeps_the_valid_prefix(signum, tmp_path):
    """A signal during the loop ends the run after the step it lands in: status
    interrupted, the arrays up to that step, and the previous handlers back."""
    cfg = RunConfig.from_dict({**scenario_config("hover"), "duration": 2.0})
    before = signal.getsignal(signum)

    def live(t, q, extras):
        if t == 0.5:
            os.kill(os.getpid(), signum)  # what Ctrl-C or `kill` sends

    outcome = execute(cfg, tmp_path / "run", progress=False, replay=False, plots=False,
                      live=lambda setup: live)
    assert outcome.status == RunStatus.INTERRUPTED and outcome.signum == signum
    assert signal.getsignal(signum) is before
    _, arrays, summary, _ = load_run(tmp_path / "run")
    assert summary["status"] == "interrupted"
    assert signal.Signals(signum).name in summary["reason"]
    assert arrays["t"][-1] == pytest.approx(0.5)


def test_a_stop_after_the_flight_leaves_the_outputs_pending(tmp_path):
    """A signal that arrives once the simulation is over skips the plots and the replay;
    summary.json stays valid and lists them in ``outputs_pending``."""
    cfg = RunConfig.from_dict({**scenario_config("hover"), "duration": 0.2})

    def live(t, q, extras):
        if t == pytest.approx(0.2):  # the last sample: the flight completes, then outputs
            os.kill(os.getpid(), signal.SIGTERM)

    outcome = execute(cfg, tmp_path / "run", progress=False, live=lambda setup: live)
    assert outcome.status == RunStatus.COMPLETED and outcome.signum == signal.SIGTERM
    _, arrays, summary, _ = load_run(tmp_path / "run")
    assert summary["status"] == "completed" and len(arrays["t"]) == 41
    assert summary["outputs_pending"] == ["plots", "replay"] and summary["extras"] == {}
    assert not (tmp_path / "run" / "plots").exists()
    assert not (tmp_path / "run" / "replay.html").exists()


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["run", "nosuch"], "scenario"),
        (["run", "hover", "--controller", "nosuch"], "controller"),
        (["run", "hover", "--controller", "ibvs"], "image-feature controller"),
        (["run", "hover", "--arm", "nosuch"], "arm"),
        (["run", "hover", "--dt", "0"], "dt"),
        (["run", "hover", "--duration", "-1"], "duration"),
        (["run", "figure8-moving-arm", "--arm", "z1"], "weighs"),
    ],
)
def test_bad_input_is_a_clear_error_before_any_output(argv, needle, tmp_path, capsys):
    out = tmp_path / "never"
    assert main([*argv, "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert needle in err and err.startswith("uam: error:")
    assert not out.exists()


@pytest.mark.parametrize(
    ("body", "needle"),
    [
        ("duratoin = 1.0\n", "duratoin"),
        ("[initial]\np_ned = [0.0, nan, 0.0]\n", "initial.p_ned"),
        ("[initial]\nv_ned = [0.0, 0.0]\n", "initial.v_ned"),
        ("mode = 'fast'\n", "mode"),
        ("[gains]\nk_x = -1.0\n", "k_x"),
    ],
)
def test_bad_config_keys_and_values_name_the_key(body, needle, tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text('scenario = "hover"\n' + body)
    assert main(["run", "--config", str(cfg), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert needle in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_unwritable_out_is_an_error_before_simulating(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["run", "hover", "--out", str(blocker / "sub"), "--quiet"]) == 2
    assert "--out" in capsys.readouterr().err


def test_other_arm_swaps_into_a_scenario(tmp_path):
    """The arm's reference stays inside its joint limits. With the geometric controller:
    IOABSC's start from 3 m off (the scenario's default) shakes SO-101's gripper 12 mrad
    past its lower limit in the first 0.3 s (the simulator does not enforce joint limits)."""
    out = tmp_path / "so101"
    rc = main(["run", "figure8-moving-arm", "--arm", "so101", "--controller", "geometric",
               "--duration", "0.3", "--out", str(out), "--quiet", "--no-replay", "--no-plots"])
    assert rc == 0
    uam, arrays, summary, _ = load_run(out)
    assert uam.n_arm == 6 and arrays["alpha"].shape[1] == 6
    assert np.all(arrays["alpha"] >= uam.arm_lower - 1e-3)
    assert np.all(arrays["alpha"] <= uam.arm_upper + 1e-3)
    config = tomllib.loads((out / "config.toml").read_text())
    assert config["arm"] == "so101"
    json.loads((out / "summary.json").read_text())


@pytest.mark.parametrize(
    "controller", ["geometric", "ioabsc", "absc", "absc-modified", "akbsc", "udbsc", "dobsc"]
)
@pytest.mark.parametrize(
    "scenario", ["hover", "figure8-fixed-arm", "figure8-moving-arm", "pick-and-place"]
)
def test_every_controller_flies_every_scenario_briefly(controller, scenario, tmp_path):
    from sim.app.run import resolve_config

    cfg = resolve_config(scenario, {"controller": controller, "duration": 0.3}, None)
    outcome = execute(cfg, tmp_path / "r", plots=False, replay=False, progress=False)
    assert outcome.status == "completed", outcome.reason
    _, arrays, _, _ = load_run(tmp_path / "r", with_uam=False)
    assert np.all(np.isfinite(arrays["q"])) and np.all(np.isfinite(arrays["u_real"]))


def test_so101_joints_stay_damped_through_the_pick_and_place_approach(tmp_path):
    """Auto-tuned joint gains for another arm (sim.arm_tuning): the first version capped
    every joint's damping by the lightest joint, the arm oscillated and the UAM flipped
    at 14.5 s. 16 s covers that. The arm is the subject, so the vehicle controller stays
    the one it was measured with (geometric; the scenario's default is IOABSC)."""
    from sim.app.run import resolve_config

    cfg = resolve_config("pick-and-place", {"arm": "so101", "duration": 16.0,
                                            "controller": "geometric"}, None)
    outcome = execute(cfg, tmp_path / "r", plots=False, replay=False, progress=False)
    assert outcome.status == "completed", outcome.reason
    _, a, _, _ = load_run(tmp_path / "r", with_uam=False)
    late = a["t"] > 3.0
    assert np.abs(a["alpha"] - a["alpha_ref"])[late].max() < 0.3  # [rad]


def _uam_process(*args: str, **env: str) -> subprocess.CompletedProcess:
    """``uam`` in a fresh interpreter: nothing imported yet, as a user's run starts."""
    return subprocess.run(
        [sys.executable, "-m", "sim.cli", *args],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT), **env},
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_a_short_flight_in_a_fresh_process_writes_all_its_plots(tmp_path):
    """matplotlib and meshcat are imported in a thread while the flight runs; a 2 s
    figure-8 ended first, and its plots failed on a half-imported IPython in 2 runs of 3
    (silently: the run said completed). The writers now wait for that thread."""
    for k in range(3):
        out = tmp_path / f"run{k}"
        args = ("run", "figure8-moving-arm", "--duration", "2", "--out", str(out), "--quiet")
        done = _uam_process(*args)
        assert done.returncode == 0, done.stderr
        assert "could not be written" not in done.stderr
        extras = json.loads((out / "summary.json").read_text())["extras"]
        assert "plots_error" not in extras and "replay_error" not in extras, extras
        assert len(extras["plots"]) == 6 and extras["replay"] == "replay.html"
        assert all((out / "plots" / name).stat().st_size > 0 for name in extras["plots"])


def test_an_output_that_fails_is_said_recorded_and_shown(tmp_path):
    """A plot writer that fails (here matplotlib refuses the backend a user set) leaves a
    valid run, a warning on stderr, the error in summary.json and a line in `uam show`."""
    out = tmp_path / "run"
    done = _uam_process("run", "hover", "--duration", "1", "--out", str(out), "--quiet",
                        MPLBACKEND="no-such-backend")  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "the plots could not be written" in done.stderr and "no-such-backend" in done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert "no-such-backend" in summary["extras"]["plots_error"]
    assert (out / "replay.html").stat().st_size > 0 and not list((out / "plots").glob("*.png"))
    shown = _uam_process("show", str(out))
    assert "failed      plots: ValueError" in shown.stdout, shown.stdout
