"""The two kinds of flight a run can be, behind one small interface for the pipeline.

A flight is made from a validated ``RunConfig`` (every bad input raises here,
before any output) and then flown once, which gives a :class:`Flight`: the arrays
of ``result.npz``, the status, the metrics, the scenario's own summary.json
entries and how to plot it. ``sim.app.run.execute`` writes every flight into the
same run folder.

- :class:`StateFeedbackFlight`: the UAM of the config in the batch engine with
  K = 1 (``sim.plants.uam``, stepped by ``sim.core.loop``; every scenario of Chs. 4-5);
- :class:`IbvsFlight`: the bare IBVS vehicle of Table 3.2 with its camera on the same
  engine (``sim.plants.ibvs``, stepped by ``sim.core.loop``; the scenarios of Ch. 3).
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sim.app.batch import record_bytes
from sim.core.status import RunStatus
from sim.io.metrics import ibvs_metrics, tracking_metrics
from sim.io.plots import make_plots, plot_ibvs
from sim.scenarios.build import build
from sim.scenarios.config import RunConfig
from sim.scenarios.ibvs import THESIS_BOUNDS, is_ibvs, lines_near_flight, scenario_for
from sim.scenarios.ibvs_build import fly_ibvs, ibvs_case
from sim.vision.closed_loop import recording_size as ibvs_recording_size
from uam_pin import UAM
from uam_pin.errors import ConfigError
from uam_pin.frames import T_FLIP

__all__ = [
    "Flight",
    "StateFeedbackFlight",
    "IbvsFlight",
    "flight_for",
    "check_recording_memory",
    "physical_memory_bytes",
]


@dataclass
class Flight:
    """What one flown scenario gives the run folder.

    Attributes:
        uam: the plant (its URDF is hashed into the manifest, the replay draws it).
        arrays: the time series of ``result.npz``.
        status, reason: how the run ended, and why (empty when completed).
        wall_time_s: wall-clock time of the simulation [s].
        metrics: the ``metrics`` of summary.json.
        summary: further summary.json entries of this kind of flight (``scene``,
            ``events``, ``t_end_s``, ...).
        plot: writes the run's plots into a folder and returns their paths.
    """

    uam: UAM
    arrays: dict[str, np.ndarray]
    status: RunStatus
    reason: str
    wall_time_s: float
    metrics: dict
    summary: dict = field(default_factory=dict)
    plot: Callable[[Path], list[Path]] | None = None


class StateFeedbackFlight:
    """A UAM under a state-feedback controller (``sim.scenarios.build``, the engine)."""

    def __init__(self, cfg: RunConfig):
        self.cfg = cfg
        self.setup = build(cfg)  # all validation happens here, before any output
        self.uam = self.setup.uam
        timing = self.setup.timing
        n_samples = timing.n_out
        need = record_bytes([self.setup.case], timing, truth=True)
        check_recording_memory(
            cfg["duration"], cfg["output_rate"], n_samples, need, rate_option="output_rate"
        )

    def fly(self, progress: bool = True, live=None) -> Flight:
        """Simulate ``cfg['duration']`` seconds.

        Args:
            progress: a progress bar on stderr for a run longer than ~2 s.
            live: optional factory ``live(setup) -> callable(t, q, extras)`` for a live
                view (``sim.viz.live.LiveView``), called at the recording rate.
        """
        cfg, setup = self.cfg, self.setup
        bar = _Progress(cfg["duration"], progress)
        view = live(setup) if live is not None else None
        if view is not None and hasattr(view, "url"):
            print(f"live view: {view.url}", flush=True)
        try:
            result = setup.run(progress=bar, live=view)
        finally:
            bar.close()
            if view is not None and hasattr(view, "close"):
                view.close()
        return self.flight_of(result)

    def flight_of(self, result) -> Flight:
        """The flight of this config's vehicle once flown: alone (:meth:`fly`) or as one
        case of a batch (``sim.app.batch.run_batch``, a ``sim.plants.uam.CaseResult``)."""
        cfg, setup, arrays = self.cfg, self.setup, result.arrays
        if result.status == RunStatus.DIVERGED:
            arrays = _finite_prefix(arrays)
        return Flight(
            uam=setup.uam,
            arrays=arrays,
            status=result.status,
            reason=result.reason,
            wall_time_s=result.wall_time_s,
            metrics=tracking_metrics(arrays, cfg["settle_time"], result.wall_time_s),
            summary={"t_end_s": result.t_end, "events": result.events, "scene": setup.scene},
            plot=lambda out: make_plots(arrays, out, setup.uam.name),
        )


class IbvsFlight:
    """The IBVS vehicle over its line target (Ch. 3): features at 21.7 Hz, no state feedback."""

    def __init__(self, cfg: RunConfig):
        self.cfg = cfg
        self.scenario = scenario_for(cfg)  # ConfigError before any output
        self.uam = UAM.load(vehicle="ibvs", arm=None)
        n_samples, need = ibvs_recording_size(self.scenario)
        check_recording_memory(cfg["duration"], self.scenario.output_rate_hz, n_samples, need)
        # every check of the vehicle (focal length, rates, gains, torque limits) too: a
        # focal_error of nan was refused once config.toml was written, before
        self.setup = ibvs_case(self.scenario, cfg["seed"], uam=self.uam)

    def fly(self, progress: bool = True, live=None) -> Flight:
        """Simulate the scenario (a progress bar as for state feedback; no live view yet)."""
        cfg = self.cfg
        bar = _Progress(cfg["duration"], progress)
        started = time.perf_counter()
        try:
            result = fly_ibvs(self.setup, progress=bar)
        finally:
            bar.close()
        wall = time.perf_counter() - started
        arrays = _ibvs_arrays(result)
        t = arrays["t"]
        t_end = float(t[-1]) if len(t) else 0.0
        status, reason = result["status"], result["reason"]
        metrics = ibvs_metrics(result, t_settle=cfg["settle_time"])
        metrics.update(
            simulated_time_s=t_end,
            real_time_factor=float(t_end / wall) if len(t) and wall > 0 else None,
            physics_rate_hz=float(result["physics_rate_hz"]),
        )
        lines = result.get("target_lines_ned")
        summary = {
            "t_end_s": t_end,
            "events": [],
            "controller": "ibvs",
            "thesis_bounds": THESIS_BOUNDS,
            "parameters": {k: float(result[k]) for k in ("b_h", "b_l", "X3_star",
                                                          "focal_nominal_px")},  # fmt: skip
            "scene": {"ground_lines_world": lines_near_flight(lines, arrays["p_ned"])},
        }
        return Flight(self.uam, arrays, status, reason, wall, metrics, summary,
                      plot=lambda out: plot_ibvs(result, out))  # fmt: skip


def check_recording_memory(
    duration_s: float, rate_hz: float, n_samples: int, need_bytes: int, rate_option=None
) -> None:
    """Refuse a run whose preallocated recording would not fit in half the memory.

    Args:
        duration_s, rate_hz: the run's duration [s] and recording rate [Hz].
        n_samples, need_bytes: what the recording would preallocate.
        rate_option: the config key of the rate (None: the rate is fixed).

    Raises:
        ConfigError: naming duration and the rate, the memory needed, and (when the
            rate can be set) an output rate that keeps the recording under 1 GiB.
    """
    total = physical_memory_bytes()
    if total is None or need_bytes <= total / 2:
        return
    per_sample = need_bytes / max(n_samples, 1)
    rate = (1 << 30) / (per_sample * duration_s)
    if rate_option is not None and rate * duration_s >= 2:
        fix = f"lower {rate_option} (--set {rate_option}={rate:.3g} keeps it under 1 GiB)"
        fix += " or duration"
    else:
        fix = "lower duration"
    raise ConfigError(
        f"duration = {duration_s:g} s recorded at {rate_hz:g} Hz"
        f"{f' ({rate_option})' if rate_option else ''}: "
        f"the recording would hold {n_samples:.3g} samples, {_size(need_bytes)} in memory, "
        f"more than half of this machine's {_size(total)}; {fix}"
    )


def physical_memory_bytes() -> int | None:
    """This machine's physical memory [bytes] (None where the OS does not say)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):
        return None


def _size(n_bytes: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n_bytes < 1024 or unit == "PiB":
            return f"{n_bytes:.3g} {unit}"
        n_bytes /= 1024
    return f"{n_bytes:.3g} PiB"


def _finite_prefix(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The samples before the state turned non-finite (a diverged run's last sample can
    hold NaN: its metrics and plots would be NaN too). The reason keeps the time."""
    q = arrays["q"]
    bad = ~np.all(np.isfinite(q.reshape(q.shape[0], -1)), axis=1)
    if not bad.any():
        return arrays
    n = int(np.argmax(bad))
    return {k: (v[:n] if v.ndim and v.shape[0] == q.shape[0] else v) for k, v in arrays.items()}


def flight_for(cfg: RunConfig) -> StateFeedbackFlight | IbvsFlight:
    """The flight of a run config, validated (raises before any output)."""
    return IbvsFlight(cfg) if is_ibvs(cfg) else StateFeedbackFlight(cfg)


def _ibvs_arrays(result: dict) -> dict[str, np.ndarray]:
    """The time series of an IBVS result, plus the names every run folder has."""
    arrays = {k: np.asarray(v) for k, v in result.items()
              if isinstance(v, np.ndarray) and v.ndim >= 1 and v.shape[0] == len(result["t"])}
    arrays["p_world"] = arrays["p_ned"] @ T_FLIP
    return arrays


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
