"""One run end to end, for every scenario: config -> flight -> run folder.

:func:`execute` is the one pipeline (state feedback and IBVS alike, see
``sim.app.flights``). Bad inputs raise before anything is written. Then, with
SIGINT and SIGTERM turned into a stop request (``sim.app.signals``), it writes
(DESIGN.md § Results on disk), each file atomically:

1. ``config.toml``, the fully resolved config;
2. ``result.npz`` once the flight ends: completed, diverged, target lost or interrupted;
3. ``summary.json`` with ``outputs_pending`` (the plots and the replay asked for);
4. ``plots/*.png`` and ``replay.html`` (a stop request skips what is left);
5. ``summary.json`` again, without the pending list (or with what was skipped).

So a folder with a summary.json is always a valid run, and an interrupted one says
so (``status = interrupted``); :attr:`RunOutcome.signum` tells the caller which
signal it was (``uam`` exits with 128 + signum). An old run in the target folder is
replaced whole: the new one is written into a hidden sibling and swapped in at the
end (``sim.io.run_folder.open_run_slot``), so no stale plot or replay survives and
a failure leaves the old run; a folder that holds anything else is refused unless
``force``.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import threading
import warnings
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from sim.app.batch import run_batch
from sim.app.flights import Flight, StateFeedbackFlight, flight_for
from sim.app.signals import stop_on_signals
from sim.core.status import RunStatus
from sim.io.metrics import quality_warnings
from sim.io.plots import pyplot
from sim.io.run_folder import (
    SCHEMA_VERSION,
    file_hashes,
    manifest,
    open_run_slot,
    prepare_out_dir,
    write_atomic,
    write_npz,
    write_summary,
)
from sim.scenarios.config import RunConfig, load_config_file
from sim.scenarios.registry import scenario_config
from sim.viz.replay import write_replay_html
from sim.viz.scene import visualizer_class
from uam_pin.arms import KNOWN_ARMS, KNOWN_VEHICLES
from uam_pin.errors import ConfigError, UamWarning

__all__ = ["RunOutcome", "default_out_dir", "resolve_config", "execute", "execute_batch"]


@dataclass
class RunOutcome:
    """Where a run went and how it ended.

    Attributes:
        signum: the signal that stopped the run (SIGINT 2, SIGTERM 15), 0 if none.
    """

    out_dir: Path
    status: RunStatus
    reason: str
    metrics: dict
    wall_time_s: float
    signum: int = 0


def resolve_config(
    scenario: str | None, overrides: dict, config_file: str | None, sets: dict | None = None
) -> RunConfig:
    """Scenario defaults, then a config file, then command-line overrides, then ``--set``.

    A config file that names a scenario is that scenario: giving another one too is
    refused (its keys would fly one scenario under the other's name). A file without
    ``scenario`` fills in the given scenario's defaults. Arm and vehicle URDF paths
    are stored absolute: a path in the file is read relative to the file's folder
    (else the working directory), one on the command line relative to the working
    directory, so that the config.toml of the run reruns from anywhere. The file's
    path is kept as ``cfg.origin`` (``execute`` compares its run's URDF hashes).

    Raises:
        ConfigError: the scenario mix, or any invalid key (``RunConfig.from_dict``).
    """
    data: dict = {}
    origin = None
    if config_file is not None:
        origin = Path(config_file)
        data = _absolute_paths(load_config_file(config_file), origin.parent)
        source = str(config_file)
        named = data.get("scenario")
        if scenario is not None and named is None:
            data = {**scenario_config(scenario), **data}
        elif scenario is not None and named != scenario:
            raise ConfigError(
                f"{config_file} is a {named!r} config, and the command names scenario "
                f"{scenario!r}: rerun the file with `uam run --config {config_file}`, or fly "
                f"{scenario} with `uam run {scenario}` (--set changes single keys)"
            )
    else:
        source = "config"
        data = scenario_config(scenario or "hover")
    data.update(_absolute_paths({k: v for k, v in overrides.items() if v is not None}))
    if sets and "scenario" in sets and sets["scenario"] != data.get("scenario"):
        raise ConfigError(
            f"--set scenario={sets['scenario']}: the scenario sets every other default, so it "
            f"cannot be changed by --set (this would fly {data.get('scenario')!r} under the "
            f"name {sets['scenario']!r}); name it instead: `uam run {sets['scenario']} ...`"
        )
    for key, value in _absolute_paths(sets or {}).items():
        if isinstance(value, dict) and isinstance(data.get(key), dict):
            data[key] = {**data[key], **value}
        else:
            data[key] = value
    cfg = RunConfig.from_dict(data, source)
    cfg.origin = origin
    return cfg


def _absolute_paths(data: dict, base: Path | None = None) -> dict:
    """``data`` with its ``arm`` and ``vehicle`` URDF paths made absolute (names kept).

    A relative path is looked up in ``base`` first (the config file's folder), then in
    the working directory; one found in neither is left as it is, for ``UAM.load`` to
    report.
    """
    out = dict(data)
    names = {"arm": {*KNOWN_ARMS, "none"}, "vehicle": set(KNOWN_VEHICLES)}
    for key, known in names.items():
        value = out.get(key)
        if not isinstance(value, str) or value.lower() in known:
            continue
        path = Path(value).expanduser()
        candidates = [path] if path.is_absolute() else [*([base / path] if base else []), path]
        for candidate in candidates:
            if candidate.is_file():
                out[key] = os.path.abspath(candidate)
                break
    return out


def default_out_dir(cfg: RunConfig) -> Path:
    """``runs/<scenario>-<controller>-<arm>-<UTC time>``."""
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S")
    return Path("runs") / f"{cfg['scenario']}-{cfg['controller']}-{cfg['arm']}-{stamp}"


def execute(
    cfg: RunConfig,
    out_dir: Path | None = None,
    *,
    plots: bool = True,
    replay: bool = True,
    progress: bool = True,
    live=None,
    force: bool = False,
) -> RunOutcome:
    """Validate, fly and write the run folder (module docstring); never a half-written file.

    Args:
        cfg: a validated run config.
        out_dir: the run folder (default :func:`default_out_dir`).
        plots, replay: write ``plots/`` and ``replay.html``.
        progress: a progress bar on stderr.
        live: optional factory ``live(setup) -> callable(t, q, extras)`` for a live
            view of a state-feedback run (``sim.viz.live.LiveView``).
        force: write into an existing folder that is not a run folder. An old run is
            always replaced whole (``sim.io.run_folder.open_run_slot``).

    Raises:
        UamError subclasses for bad inputs, before any output.
    """
    flight_plan = flight_for(cfg)
    notes = _source_changes(getattr(cfg, "origin", None), flight_plan.uam)
    for note in notes:
        warnings.warn(note, UamWarning, stacklevel=2)
    with stop_on_signals() as stop:
        slot = open_run_slot(out_dir or default_out_dir(cfg), force=force)
        try:
            flight = _write_run(cfg, slot, flight_plan, notes, plots, replay, progress,
                                live, stop)  # fmt: skip
        except BaseException:
            slot.abandon()  # an old run in that folder stays as it was
            raise
        out_dir = slot.commit()
        signum = stop.signum
    return RunOutcome(
        out_dir, flight.status, flight.reason, flight.metrics, flight.wall_time_s, signum
    )


def execute_batch(cfgs: list[RunConfig], out_dirs: list[Path] | None, *, plans=None,
                  plots: bool = False, replay: bool = False, progress=None,
                  write: bool = True) -> list[RunOutcome]:  # fmt: skip
    """:func:`execute` for many configs at once: the state-feedback ones fly as lockstep
    batches (``sim.app.batch.run_batch``), the others (IBVS) one by one; each run folder
    is written as the case ends, and is what :func:`execute` writes for that config
    alone, bitwise, but for the wall clock (``created_utc``, ``real_time_factor``).

    Args:
        cfgs, out_dirs: the configs and their run folders.
        plans: their validated flights (``sim.app.flights.flight_for``), if made already.
        progress: optional callable(fraction) of the batch's progress.
        write: False flies the state-feedback configs and writes nothing (``out_dirs`` may
            be None; the outcomes' ``out_dir`` is None): ``uam sweep --no-run-folders``
            keeps only the outcome, and result.npz alone cost 40 % of a batch of 30 s
            figure-8 cases (docs/sweeps.md). The status, reason and metrics are the same.

    Returns:
        The outcomes, in the order of ``cfgs`` (None for one a stop request left unrun);
        ``wall_time_s`` is that of the batch it flew in.

    Raises:
        UamError subclasses for bad inputs, before any output.
    """
    plans = [flight_for(cfg) for cfg in cfgs] if plans is None else list(plans)
    outcomes: list[RunOutcome | None] = [None] * len(cfgs)
    engine = [i for i, p in enumerate(plans) if isinstance(p, StateFeedbackFlight)]
    if not write and len(engine) < len(plans):
        raise ConfigError("execute_batch(write=False): only state-feedback configs fly "
                          "without a run folder (IBVS runs alone, by execute)")  # fmt: skip
    out_dirs = list(out_dirs) if write else [None] * len(cfgs)
    with stop_on_signals() as stop:
        texts = {}
        for i in engine if write else ():
            out_dirs[i] = prepare_out_dir(Path(out_dirs[i]))
            texts[i] = cfgs[i].to_toml()
            write_atomic(out_dirs[i] / "config.toml", texts[i])

        def take(j: int, case) -> None:
            i = engine[j]
            flight = plans[i].flight_of(case)
            if write:
                _write_flight(cfgs[i], texts[i], out_dirs[i], flight, [], plots, replay, stop)
            outcomes[i] = RunOutcome(out_dirs[i], flight.status, flight.reason, flight.metrics,
                                     flight.wall_time_s, stop.signum)  # fmt: skip

        if engine:
            run_batch([cfgs[i] for i in engine], cases=[plans[i].setup.case for i in engine],
                      sink=take, progress=progress)  # fmt: skip
        for i in range(len(plans)):
            if outcomes[i] is None and not stop:  # not on the engine (IBVS): alone
                outcomes[i] = execute(cfgs[i], out_dirs[i], plots=plots, replay=replay,
                                      progress=False, force=True)  # fmt: skip
    return outcomes


def _write_run(cfg, slot, flight_plan, notes, plots, replay, progress, live, stop) -> Flight:
    """Fly and write the run folder ``slot.work`` in the order of the module docstring."""
    config_toml = cfg.to_toml()
    write_atomic(slot.work / "config.toml", config_toml)
    loading = _prewarm(plots, replay)
    flight = flight_plan.fly(progress=progress, live=live)
    if loading is not None:
        loading.join()  # a writer that starts mid-import sees half a module (IPython)
    _write_flight(cfg, config_toml, slot.work, flight, notes, plots, replay, stop,
                  announce=slot.final if progress else None)  # fmt: skip
    return flight


def _write_flight(cfg, config_toml: str, out_dir: Path, flight: Flight, notes: list[str],
                  plots: bool, replay: bool, stop,
                  announce: Path | None = None) -> None:  # fmt: skip
    """Steps 2-5 of the module docstring for a flight that has flown; ``notes`` are the
    warnings already given (kept in summary.json), ``announce`` the folder named in the
    line that says what is being written (None: no line)."""
    write_npz(out_dir / "result.npz", flight.arrays)
    summary = _summary(cfg, config_toml, flight)
    summary["warnings"] = list(notes)
    if flight.status == RunStatus.COMPLETED:
        poor = quality_warnings(flight.metrics, flight.arrays, flight.uam.arm_joint_names)
        if poor:
            warnings.warn(
                "the run completed, but " + "; ".join(poor), UamWarning, stacklevel=3
            )
        summary["warnings"] += poor
    pending = [name for name, asked in (("plots", plots), ("replay", replay)) if asked]
    if len(flight.arrays["t"]) < 2:
        pending = []  # nothing to draw
    if pending:
        write_summary(out_dir / "summary.json", {**summary, "outputs_pending": pending})
        if announce is not None:
            what = " and ".join({"plots": "plots/", "replay": "replay.html"}[p] for p in pending)
            print(f"writing {what} into {announce} ...", file=sys.stderr, flush=True)
    left = _write_outputs(flight, out_dir, pending, summary, stop)
    if left:
        summary["outputs_pending"] = left
    write_summary(out_dir / "summary.json", summary)


def _summary(cfg: RunConfig, config_toml: str, flight: Flight) -> dict:
    """summary.json: status, metrics, the UAM, the manifest and the flight's own entries."""
    uam = flight.uam
    summary = {
        "schema_version": SCHEMA_VERSION,
        "status": flight.status,
        "reason": flight.reason,
        "metrics": flight.metrics,
        "uam": {
            "name": uam.name,
            "total_mass_kg": uam.total_mass,
            "n_arm": uam.n_arm,
            "arm_joint_names": uam.arm_joint_names,
        },
        "scenario": cfg["scenario"],
        "controller": cfg["controller"],
        "manifest": manifest(config_toml, uam.urdf, cfg["seed"], _sources(uam)),
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "extras": {},
    }
    summary.update(flight.summary)
    return summary


def _prewarm(plots: bool, replay: bool) -> threading.Thread | None:
    """Import matplotlib and the meshcat viewer in a background thread while the flight
    runs, so that writing the outputs does not start with ~1.5 s of imports (the writers
    import them again, at no cost, and report any failure).

    Returns the thread, which the caller joins before any writer starts: a plot drawn
    while the thread is still importing meshcat finds a partially initialized IPython
    in ``sys.modules`` (matplotlib looks it up) and fails; a short flight did so in 2
    runs of 3."""
    if not (plots or replay):
        return None

    def load() -> None:
        try:
            if plots:
                pyplot()
            if replay:
                visualizer_class()
        except Exception:  # noqa: BLE001, S110 - the writers will say what is wrong
            pass

    thread = threading.Thread(target=load, name="uam-prewarm", daemon=True)
    thread.start()
    return thread


def _sources(uam) -> dict:
    """The files a UAM was composed from, by role (``sim.io.run_folder.file_hashes``)."""
    return {
        "vehicle URDF": uam.vehicle_file,
        "rotor sidecar": uam.vehicle_file.with_suffix(".toml"),
        "arm URDF": uam.arm_file,
    }


def _source_changes(origin: Path | None, uam) -> list[str]:
    """What changed since the run whose config.toml is ``origin``: one line per source
    file whose SHA-256 differs from the one its summary.json recorded (or the composed
    URDF's, for a run older than the per-file hashes). Empty for a config that is not
    in a run folder."""
    if origin is None or not (origin.parent / "summary.json").is_file():
        return []
    try:
        recorded = json.loads((origin.parent / "summary.json").read_text())["manifest"]
    except (OSError, ValueError, KeyError, TypeError):
        return []
    notes = []
    before = recorded.get("source_files")
    if isinstance(before, dict) and before:
        now = file_hashes(_sources(uam))
        for role, old in before.items():
            new = now.get(role)
            if new is None or not isinstance(old, dict) or old.get("sha256") == new["sha256"]:
                continue
            notes.append(
                f"{origin}: the {role} {new['path']} changed since that run (sha256 "
                f"{str(old.get('sha256'))[:16]}... then, {str(new['sha256'])[:16]}... now): "
                "this rerun will not reproduce it"
            )
        return notes
    then, now = recorded.get("urdf_sha256"), hashlib.sha256(uam.urdf.encode()).hexdigest()
    if then and then != now:
        notes.append(
            f"{origin}: the composed URDF of {uam.vehicle_file}"
            + (f" and {uam.arm_file}" if uam.arm_file else "")
            + f" changed since that run (sha256 {then[:16]}... then, {now[:16]}... now): "
            "this rerun will not reproduce it"
        )
    return notes


#: What a user can do about an output that failed (the warning of :func:`_write_outputs`).
_AGAIN = {
    "plots": "result.npz holds every signal they draw",
    "replay": "`uam replay DIR --html FILE` writes it again",
}


def _write_outputs(flight: Flight, out_dir: Path, pending: list[str], summary: dict, stop):
    """Plots, then the replay, into ``summary['extras']``; a failure of either is recorded
    there and the run stays valid. Returns the outputs left unwritten by a stop request."""
    extras = summary["extras"]
    for k, name in enumerate(pending):
        if stop:
            return pending[k:]
        try:
            if name == "plots":
                extras["plots"] = [p.name for p in flight.plot(out_dir / "plots")]
            else:
                path = write_replay_html(
                    flight.uam, flight.arrays, out_dir / "replay.html", summary=summary
                )
                extras["replay"] = Path(path).name
        except Exception as exc:  # noqa: BLE001 - an output must not void the run
            extras[f"{name}_error"] = f"{type(exc).__name__}: {exc}"
            warnings.warn(
                f"the {name} could not be written ({extras[f'{name}_error']}); "
                f"the run is valid: {_AGAIN[name]}",
                UamWarning,
                stacklevel=2,
            )
    return []
