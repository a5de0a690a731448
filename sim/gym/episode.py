"""An environment's episode as a run folder: ``config.toml``, ``result.npz``,
``summary.json`` and ``replay.html``, as ``uam run`` writes them (``uam show``, ``uam
replay`` read it).

The arrays are the engine's recording of the episode, one sample per env-step, at the
start of each (the command is the one applied over that step). ``config.toml`` is the
task's scenario as the env flies it (its dt, integrator, controller); the episode's
draws (initial errors, disturbance, payload mass, estimates), the env id, the action
mode and the seed are in ``summary.json``'s ``gym`` entry: the config alone does not
reproduce an episode, whose commands came from a policy.
"""

from __future__ import annotations

import dataclasses
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from sim.io.metrics import tracking_metrics
from sim.io.run_folder import (
    SCHEMA_VERSION,
    manifest,
    prepare_out_dir,
    write_atomic,
    write_npz,
    write_summary,
)
from sim.viz.replay import write_replay_html

__all__ = ["write_episode"]


def write_episode(batch, out_dir, *, env_id: str, seed=None, replay: bool = True) -> Path:
    """Write vehicle 0's recorded episode of ``batch`` (a ``GymBatch`` made with
    ``record=True``) into ``out_dir``; returns the folder."""
    out = prepare_out_dir(Path(out_dir))
    system, cfg, uam = batch.system, batch.cfg, batch.uam
    arrays = system.case_arrays(0)
    config_toml = cfg.to_toml()
    write_atomic(out / "config.toml", config_toml)
    write_npz(out / "result.npz", arrays)
    status = batch.stepper.status[0]
    ep = batch.episodes[0]
    draws = {} if ep is None else {
        k: (v.tolist() if isinstance(v, np.ndarray) else v)
        for k, v in dataclasses.asdict(ep).items()
    }  # fmt: skip
    summary = {
        "schema_version": SCHEMA_VERSION,
        "status": status,
        "reason": batch.reason(0),
        "metrics": tracking_metrics(arrays, cfg["settle_time"], batch.stepper.wall_time_s),
        "uam": {"name": uam.name, "total_mass_kg": uam.total_mass, "n_arm": uam.n_arm,
                "arm_joint_names": uam.arm_joint_names},  # fmt: skip
        "scenario": cfg["scenario"],
        "controller": cfg["controller"] if batch.residual else f"gym:{batch.action_mode}",
        "manifest": manifest(config_toml, uam.urdf, cfg["seed"]),
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "t_end_s": batch.episode_time(0),
        "events": system.events_log()[0],
        "scene": batch.setup.scene,
        "gym": {"env_id": env_id, "action_mode": batch.action_mode, "seed": seed,
                "env_dt_s": batch.env_dt, "substeps": batch.substeps,
                "episode_steps": int(batch.episode_steps[0]), "episode": draws},  # fmt: skip
        "extras": {},
    }
    if replay and len(arrays["t"]) >= 2:
        write_summary(out / "summary.json", {**summary, "outputs_pending": ["replay"]})
        try:
            path = write_replay_html(uam, arrays, out / "replay.html", summary=summary)
            summary["extras"]["replay"] = Path(path).name
        except Exception as exc:  # noqa: BLE001 - an output must not void the episode
            summary["extras"]["replay_error"] = f"{type(exc).__name__}: {exc}"
    write_summary(out / "summary.json", summary)
    return out
