"""One run end to end: config -> build -> simulate -> run folder (DESIGN.md § Results)."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from sim.build import build
from sim.config import RunConfig
from sim.metrics import tracking_metrics
from sim.results import manifest, prepare_out_dir, write_atomic, write_npz, write_summary

__all__ = ["RunOutcome", "default_out_dir", "resolve_config", "execute"]


@dataclass
class RunOutcome:
    """Where a run went and how it ended."""

    out_dir: Path
    status: str
    reason: str
    metrics: dict
    wall_time_s: float


def resolve_config(
    scenario: str | None, overrides: dict, config_file: str | None, sets: dict | None = None
) -> RunConfig:
    """Scenario defaults, then a config file, then command-line overrides, then ``--set``."""
    from sim.config import load_config_file
    from sim.scenarios import scenario_config

    data: dict = {}
    if config_file is not None:
        data = load_config_file(config_file)
        source = str(config_file)
        if scenario is not None and data.get("scenario") not in (None, scenario):
            data = {
                **scenario_config(scenario),
                **{k: v for k, v in data.items() if k != "scenario"},
            }
        elif "scenario" in data and scenario is None:
            pass
    else:
        source = "config"
        data = scenario_config(scenario or "hover")
    data.update({k: v for k, v in overrides.items() if v is not None})
    for key, value in (sets or {}).items():
        if isinstance(value, dict) and isinstance(data.get(key), dict):
            data[key] = {**data[key], **value}
        else:
            data[key] = value
    return RunConfig.from_dict(data, source)


def default_out_dir(cfg: RunConfig) -> Path:
    """``runs/<scenario>-<controller>-<arm>-<UTC time>``."""
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S")
    return Path("runs") / f"{cfg['scenario']}-{cfg['controller']}-{cfg['arm']}-{stamp}"


class _Progress:
    """A tqdm bar that appears only once a run has taken more than ~2 s of wall time."""

    def __init__(self, duration: float, enabled: bool):
        self.bar = None
        self.enabled = enabled
        self.duration = duration
        self.started = time.perf_counter()

    def __call__(self, fraction: float) -> None:
        if not self.enabled:
            return
        if self.bar is None:
            if time.perf_counter() - self.started < 2.0:
                return
            from tqdm import tqdm

            self.bar = tqdm(
                total=round(self.duration, 3),
                unit="sim s",
                file=sys.stderr,
                bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} sim s [{elapsed}<{remaining}]",
            )
        self.bar.update(round(fraction * self.duration, 3) - self.bar.n)  # honours mininterval

    def close(self) -> None:
        if self.bar is not None:
            self.bar.update(self.bar.total - self.bar.n)
            self.bar.close()


def execute(
    cfg: RunConfig,
    out_dir: Path | None = None,
    *,
    plots: bool = True,
    replay: bool = True,
    progress: bool = True,
    live=None,
) -> RunOutcome:
    """Build, simulate and write the run folder; never leaves a half-written file.

    Bad inputs raise before anything is written; divergence and Ctrl-C end the run
    with ``status`` "diverged" / "interrupted" and a valid folder.

    Args:
        live: optional factory ``live(setup) -> callable(t, q, extras)`` for a live
            view (``sim.live.LiveView``), called at the recording rate.
    """
    from sim.ibvs_run import execute_ibvs, is_ibvs

    if is_ibvs(cfg):
        return execute_ibvs(cfg, out_dir, plots=plots, replay=replay)
    setup = build(cfg)  # all validation happens here, before any output
    out_dir = prepare_out_dir(out_dir or default_out_dir(cfg))
    config_toml = cfg.to_toml()
    write_atomic(out_dir / "config.toml", config_toml)
    bar = _Progress(cfg["duration"], progress)
    view = live(setup) if live is not None else None
    if view is not None and hasattr(view, "url"):
        print(f"live view: {view.url}", flush=True)
    try:
        result = setup.simulator.run(setup.q0, setup.v0, cfg["duration"], progress=bar, live=view)
    finally:
        bar.close()
        if view is not None and hasattr(view, "close"):
            view.close()
    write_npz(out_dir / "result.npz", result.arrays)
    metrics = tracking_metrics(result.arrays, cfg["settle_time"], result.wall_time_s)
    summary = {
        "status": result.status,
        "reason": result.reason,
        "t_end_s": result.t_end,
        "metrics": metrics,
        "events": result.events,
        "scene": setup.scene,
        "uam": {
            "name": setup.uam.name,
            "total_mass_kg": setup.uam.total_mass,
            "n_arm": setup.uam.n_arm,
            "arm_joint_names": setup.uam.arm_joint_names,
        },
        "scenario": cfg["scenario"],
        "controller": cfg["controller"],
        "manifest": manifest(config_toml, setup.uam.urdf, cfg["seed"]),
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    summary["extras"] = _extras(result, setup, out_dir, plots, replay, summary)
    write_summary(out_dir / "summary.json", summary)  # the manifest goes last
    return RunOutcome(out_dir, result.status, result.reason, metrics, result.wall_time_s)


def _extras(result, setup, out_dir: Path, plots: bool, replay: bool, summary: dict) -> dict:
    """Plots and the replay; a failure here is recorded, the run stays valid."""
    extras: dict = {}
    title = f"{setup.uam.name}"
    if plots and result.arrays["t"].shape[0] > 1:
        from sim.plots import make_plots

        extras["plots"] = [p.name for p in make_plots(result.arrays, out_dir / "plots", title)]
    if replay and result.arrays["t"].shape[0] > 1:
        try:
            from sim.replay import write_replay_html

            path = write_replay_html(
                setup.uam, result.arrays, out_dir / "replay.html", summary=summary
            )
            extras["replay"] = Path(path).name if path else "replay.html"
        except Exception as exc:  # noqa: BLE001 - the replay must not void the run
            extras["replay_error"] = f"{type(exc).__name__}: {exc}"
    return extras
