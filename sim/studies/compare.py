"""``uam compare``: several vehicle controllers on identical conditions (thesis Sec. 5.6).

Every case is the same resolved run config (scenario, arm, vehicle, initial
state, reference, disturbance, dt, seed, ...) with only ``controller`` changed.
The cases are dealt into ``jobs`` batches, each run in a worker process
(``ProcessPoolExecutor`` with the ``spawn`` context: nothing of the parent's state
leaks into a worker) by ``sim.app.run.execute_batch`` (the batch engine; each
controller is its own lockstep sub-batch, its law being its own kernel), and each case
writes an ordinary run folder ``OUT/<controller>/``, what ``sim.app.run.execute``
writes for it alone.
Then the parent writes

- ``comparison.csv`` and ``comparison.md``: one row per controller with its
  status and the summary metrics of :data:`TABLE_METRICS` (the very values of
  that case's ``summary.json``);
- ``paths_2d.png`` (all n1-n2 paths over the reference) and
  ``paths_2d_panels.png`` (one panel per controller), in the style of Fig. 5.20;
- ``error_sum.png``, in the style of Fig. 5.21.

Choices (documented in docs/compare.md):

- **Gains.** Sec. 5.6 says all approaches use "the same initial conditions and
  controller gains ... given in Table 3.3". Table 3.3 holds the IBVS gains of
  Ch. 3, which none of these controllers has; Table 5.1 (the Ch. 5 gains) is
  meant. No gain override is passed: each controller's defaults are its gains.
  For the Ch. 5 family (absc, absc-modified, akbsc, udbsc, dobsc) the defaults are
  Table 5.1, so they share k1, k2, k3, k4, k_psi1 (and the adaptive gains where
  they have them). IOABSC has a different gain structure (k_eta, k_omega of the
  inner loop) and keeps Table 4.3; ``geometric`` keeps its own.
- **Initial conditions.** The plant's initial state is that of the scenario,
  identical for all cases. Controller states start at each controller's
  documented defaults (e.g. a_hat(0) = 1/(0.7 m) in the adaptive designs).
- **Disturbance.** Sec. 5.6 compares "for a figure-8 ... with a continuously
  moving arm" under the conditions of Sec. 5.5, which adds constant external
  disturbances tau_ext,p = tau_ext,eta = 0.3 (``ch5``) to the arm coupling. The
  yaw component of 0.3 N m is more than the thesis vehicle can produce: the
  rotor drag torque is k_tau/k_u f_i with k_tau/k_u = 0.016 m
  (urdf/thesis_quadrotor.toml), so at hover the largest yaw torque is
  0.016 m * m g = 0.016 * 1.8 * 9.81 = 0.28 N m < 0.3 N m (rotors 1, 2 at
  full thrust, 3, 4 off). Under ``ch5`` every controller loses yaw and the
  vehicle spins up (measured: rms yaw error ~1.8 rad, ~100 % saturation, even
  in plain hover with ``geometric``). The thesis's Simscape model evidently
  applied tau directly. The default is therefore ``ch4``: the constant
  0.2 N / 0.2 N m of Sec. 4.4, which the same scenario uses on its own. Its
  yaw part is 71 % of the authority. ``--disturbance ch5`` gives the literal
  Sec. 5.5 value. The thesis also speaks of "a time-varying disturbance" for
  UDBSC: ``--disturbance eq4.29`` replaces the constants by the triangular d_f
  of eq. 4.29 (the arm still moving). ``--disturbance scenario`` keeps the
  scenario's own kind.
- **Fig. 5.21.** The thesis plots "the sum of the absolute values of tracking
  errors of the individual position coordinates": at each instant
  ``|e_1| + |e_2| + |e_3|`` [m] (the 1-norm of e = p - p_d, NED). The upper panel
  shows that curve over time, the lower one its running integral
  ``int_0^t (|e_1| + |e_2| + |e_3|) dt`` [m s], which orders the controllers at
  a glance.

A controller that is registered but cannot be imported yet is listed with the
status ``unavailable``; a case that raises is ``failed`` (with the reason), one
that diverges keeps the simulator's ``diverged`` status and its metrics. An
unknown controller name, an unknown scenario or any other bad input is a
``ConfigError`` before anything is written.
"""

from __future__ import annotations

import csv
import io
import math
import os
import signal
import time
import traceback
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, wait
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from controllers import CONTROLLERS, controller_class
from sim.app.flights import flight_for
from sim.app.run import execute, execute_batch, resolve_config
from sim.app.signals import stop_on_signals
from sim.core.disturbances import DISTURBANCE_KINDS
from sim.core.status import RunStatus
from sim.io.plots import pyplot, save_figure
from sim.io.run_folder import prepare_out_dir, write_atomic
from sim.scenarios.config import RunConfig
from sim.scenarios.ibvs import IBVS_SCENARIOS
from sim.scenarios.registry import scenario_config
from sim.studies.status import CaseStatus
from sim.studies.workers import STOP_GRACE_S, local_pool, signal_workers
from uam_pin.errors import ConfigError, UamError, UamWarning

__all__ = [
    "DEFAULT_SCENARIO",
    "DEFAULT_CONTROLLERS",
    "DEFAULT_DISTURBANCE",
    "TABLE_METRICS",
    "CaseResult",
    "Comparison",
    "run_comparison",
    "error_sum",
    "summary_lines",
]

#: Sec. 5.6: figure-8 with a continuously moving arm.
DEFAULT_SCENARIO = "figure8-moving-arm"
#: The five designs of Fig. 5.20 (ABSC as the modified variant, as Sec. 5.5 does) and
#: the geometric controller as a non-backstepping reference.
DEFAULT_CONTROLLERS = ("akbsc", "udbsc", "dobsc", "ioabsc", "absc-modified", "geometric")
#: Constant 0.2 N / 0.2 N m (Sec. 4.4). Sec. 5.5's 0.3 ("ch5") exceeds the thesis
#: vehicle's yaw authority (0.28 N m at hover); see the module docstring.
DEFAULT_DISTURBANCE = "ch4"
#: The summary metrics (summary.json "metrics") of the table, in column order.
TABLE_METRICS = (
    "rms_position_error_m",
    "max_position_error_m",
    "max_position_error_after_settle_m",
    "final_position_error_m",
    "rms_yaw_error_rad",
    "integral_abs_position_error_m_s",
    "saturation_fraction",
    "real_time_factor",
)
_SHORT = {
    "rms_position_error_m": "rms |e| [m]",
    "max_position_error_m": "max |e| [m]",
    "max_position_error_after_settle_m": "max |e| after settle [m]",
    "final_position_error_m": "final |e| [m]",
    "rms_yaw_error_rad": "rms e_psi [rad]",
    "integral_abs_position_error_m_s": "int |e| dt [m s]",
    "saturation_fraction": "saturated",
    "real_time_factor": "x real time",
}


@dataclass
class CaseResult:
    """The outcome of one controller in a comparison.

    Attributes:
        controller: registry name.
        status: the run's ``RunStatus``, or ``CaseStatus`` unavailable / failed.
        reason: why, for anything but completed (empty otherwise).
        out_dir: the case's run folder, None when nothing ran.
        metrics: the run's summary metrics (empty when nothing ran).
        wall_time_s: wall-clock time of the case, process start-up included [s].
        worker_pid: id of the worker process that ran it (None when nothing ran).
    """

    controller: str
    status: RunStatus | CaseStatus
    reason: str = ""
    out_dir: Path | None = None
    metrics: dict = field(default_factory=dict)
    wall_time_s: float = float("nan")
    worker_pid: int | None = None


@dataclass
class Comparison:
    """Where a comparison went: its folder, cases (in the requested order) and files."""

    out_dir: Path
    scenario: str
    disturbance: str
    duration: float
    cases: list[CaseResult]
    files: list[Path]
    #: the signal that stopped it (SIGINT 2, SIGTERM 15), 0 if none.
    signum: int = 0


def _split_names(controllers: str | Sequence[str] | None) -> list[str]:
    if controllers is None:
        return list(DEFAULT_CONTROLLERS)
    names = controllers.split(",") if isinstance(controllers, str) else list(controllers)
    names = [str(n).strip() for n in names if str(n).strip()]
    if not names:
        raise ConfigError("--controllers: give at least one controller name, e.g. absc,geometric")
    seen = set()
    for n in names:
        if n in seen:
            raise ConfigError(
                f"--controllers: {n!r} is listed twice; each controller runs once (every case "
                "writes OUT/<controller>/)"
            )
        seen.add(n)
    return names


def _merge(a: dict, b: dict) -> dict:
    """``b`` over ``a``, tables merged key by key (as ``uam run --set``)."""
    out = dict(a)
    for k, v in b.items():
        out[k] = {**out[k], **v} if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _plan(scenario: str, names: list[str], overrides: dict, sets: dict | None = None,
          per_controller: dict | None = None):  # fmt: skip
    """Validate everything before any output: (cfg or None, CaseResult or None) per name.

    ``sets`` apply to every case, ``per_controller[name]`` to that controller's (both merge
    into the scenario's tables as ``--set`` does)."""
    unknown = [n for n in names if n not in CONTROLLERS]
    if unknown:
        raise ConfigError(
            f"--controllers: unknown controller(s) {', '.join(map(repr, unknown))}; "
            f"known: {', '.join(sorted(CONTROLLERS))}"
        )
    plan = []
    for name in names:
        try:
            controller_class(name)
        except ConfigError as exc:  # registered, but its module is not there yet
            plan.append((None, CaseResult(name, CaseStatus.UNAVAILABLE, str(exc))))
            continue
        case_sets = _merge(sets or {}, (per_controller or {}).get(name, {}))
        cfg = resolve_config(scenario, {**overrides, "controller": name}, None, case_sets)
        try:
            flight_for(cfg)  # what `uam run` refuses up front is refused here, before output
        except UamError:
            raise
        except Exception as exc:  # noqa: BLE001 - a controller under construction
            plan.append((None, CaseResult(name, CaseStatus.FAILED, f"{type(exc).__name__}: {exc}")))
            continue
        plan.append((cfg, None))
    return plan


def _run_case(cfg_data: dict, out_dir: str, plots: bool, replay: bool) -> dict:
    """Worker: one case end to end (module level so that 'spawn' can pickle it)."""
    started = time.perf_counter()
    res = _run_case_inner(cfg_data, out_dir, plots, replay, started)
    res["worker_pid"] = os.getpid()
    return res


def _run_batch(cfg_data: list[dict], out_dirs: list[str], plots: bool, replay: bool) -> list:
    """Worker: cases as one ``execute_batch``; if that raises, each case alone (so that
    one failing controller is one failed row)."""
    started = time.perf_counter()
    try:
        cfgs = [RunConfig.from_dict(d, "compare") for d in cfg_data]
        with warnings.catch_warnings():  # they stay in each run's summary.json
            warnings.simplefilter("ignore", UamWarning)
            outcomes = execute_batch(cfgs, [Path(o) for o in out_dirs], plots=plots,
                                     replay=replay)  # fmt: skip
    except KeyboardInterrupt:
        return [{"status": RunStatus.INTERRUPTED, "reason": "interrupted before the run started",
                 "out_dir": None, "metrics": {}, "wall_time_s": time.perf_counter() - started,
                 "worker_pid": os.getpid()} for _ in cfg_data]  # fmt: skip
    except Exception:  # noqa: BLE001 - find which case fails: each alone
        return [_run_case(d, o, plots, replay) for d, o in zip(cfg_data, out_dirs, strict=True)]
    out = []
    for o in outcomes:
        if o is None:
            out.append({"status": RunStatus.INTERRUPTED, "reason": "the comparison was stopped",
                        "out_dir": None, "metrics": {}, "wall_time_s": float("nan")})  # fmt: skip
        else:
            out.append({"status": o.status, "reason": o.reason, "out_dir": str(o.out_dir),
                        "metrics": o.metrics, "wall_time_s": o.wall_time_s})  # fmt: skip
        out[-1]["worker_pid"] = os.getpid()
    return out


def _run_case_inner(cfg_data: dict, out_dir: str, plots: bool, replay: bool, started) -> dict:
    try:
        cfg = RunConfig.from_dict(cfg_data, "compare")
        with warnings.catch_warnings():  # they stay in each run's summary.json
            warnings.simplefilter("ignore", UamWarning)
            outcome = execute(cfg, Path(out_dir), plots=plots, replay=replay, progress=False)
    except KeyboardInterrupt:
        return {"status": RunStatus.INTERRUPTED, "reason": "interrupted before the run started",
                "out_dir": None, "metrics": {}, "wall_time_s": time.perf_counter() - started}
    except Exception as exc:  # noqa: BLE001 - recorded in the table, not fatal
        last = traceback.format_exc(limit=-1).strip().splitlines()[-1]
        done = Path(out_dir, "summary.json").is_file()
        return {"status": CaseStatus.FAILED, "reason": f"{type(exc).__name__}: {exc} [{last}]",
                "out_dir": out_dir if done else None, "metrics": {},
                "wall_time_s": time.perf_counter() - started}
    return {"status": outcome.status, "reason": outcome.reason, "out_dir": str(outcome.out_dir),
            "metrics": outcome.metrics, "wall_time_s": time.perf_counter() - started}


def _default_out(scenario: str, disturbance: str) -> Path:
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S")
    return Path("runs") / f"compare-{scenario}-{disturbance}-{stamp}"


def run_comparison(
    scenario: str | None = None,
    controllers: str | Sequence[str] | None = None,
    *,
    arm: str | None = None,
    duration: float | None = None,
    disturbance: str | None = None,
    overrides: dict | None = None,
    sets: dict | None = None,
    per_controller: dict[str, dict] | None = None,
    jobs: int | None = None,
    out_dir: str | Path | None = None,
    plots: bool = True,
    replay: bool = False,
    log: Callable[[str], None] | None = print,
) -> Comparison:
    """Run ``controllers`` on ``scenario`` under identical conditions and tabulate them.

    Args:
        scenario: a scenario name (default :data:`DEFAULT_SCENARIO`).
        controllers: names, as a list or "a,b,c" (default :data:`DEFAULT_CONTROLLERS`).
        arm: arm override (default: the scenario's, the thesis arm).
        duration: simulated time [s] (default: the scenario's).
        disturbance: a kind of ``sim.core.disturbances`` (default :data:`DEFAULT_DISTURBANCE`),
            or "scenario" for the scenario's own.
        overrides: further run-config keys shared by every case (never ``controller``).
        sets: config keys for every case, merged into the scenario's tables (``--set``).
        per_controller: controller name -> config keys of that case only (``--set-for``),
            e.g. the printed set-up of Sec. 5.6: ``{"ioabsc": {"controller_options":
            {"thesis_exact": True}}, "absc-modified": {"gains": {"lambda": 3.0}}}``.
        jobs: worker processes (default min(cases, os.cpu_count())).
        out_dir: the comparison folder (default runs/compare-<scenario>-<disturbance>-<UTC>).
        plots: per-case plots (the comparison plots are always written).
        replay: per-case replay.html.
        log: where progress lines go (None: silent).

    Returns:
        The :class:`Comparison` (cases in the requested order).

    Raises:
        ConfigError: unknown controller or scenario, a controller listed twice, a bad
            option or jobs < 1 -- before anything is written.
    """
    say = log or (lambda _msg: None)
    scenario = scenario or DEFAULT_SCENARIO
    names = _split_names(controllers)
    disturbance = disturbance or DEFAULT_DISTURBANCE
    if disturbance not in (*DISTURBANCE_KINDS, "scenario"):
        raise ConfigError(
            f"--disturbance: unknown kind {disturbance!r}; choose one of "
            f"{', '.join(DISTURBANCE_KINDS)} or 'scenario' (the scenario's own)"
        )
    shared = dict(overrides or {})
    if "controller" in shared:
        raise ConfigError("overrides: 'controller' is what a comparison varies; use controllers=")
    scenario_defaults = scenario_config(scenario)  # an unknown scenario raises here
    if scenario in IBVS_SCENARIOS:
        raise ConfigError(
            f"scenario: {scenario} is flown only by the image-based controller of Ch. 3; "
            "uam compare runs state-feedback controllers: pick another scenario "
            "(see `uam scenarios`)"
        )
    if disturbance == "scenario":
        disturbance = scenario_defaults.get("disturbance", "none")
    shared.update({"disturbance": disturbance})
    if arm is not None:
        shared["arm"] = arm
    if duration is not None:
        shared["duration"] = duration
    unknown = sorted(set(per_controller or {}) - set(names))
    if unknown:
        raise ConfigError(f"--set-for: {', '.join(unknown)} is not among the compared "
                          f"controllers ({', '.join(names)})")
    plan = _plan(scenario, names, shared, sets, per_controller)
    runnable = [cfg for cfg, _ in plan if cfg is not None]
    if jobs is None:
        jobs = max(1, min(len(runnable), os.cpu_count() or 1))
    if not isinstance(jobs, int) or isinstance(jobs, bool) or jobs < 1:
        raise ConfigError(f"--jobs: must be a whole number >= 1, got {jobs!r}")
    out = prepare_out_dir(Path(out_dir) if out_dir else _default_out(scenario, disturbance))
    cases: dict[str, CaseResult] = {r.controller: r for cfg, r in plan if r is not None}
    say(
        f"comparing {', '.join(names)} on {scenario} (disturbance {disturbance}, "
        f"{runnable[0]['duration'] if runnable else duration} s) with {jobs} process(es)"
    )
    for r in cases.values():
        say(f"  {r.controller}: {r.status} ({r.reason})")
    signum = _run_all(runnable, out, jobs, plots, replay, cases, say) if runnable else 0
    ordered = [cases[n] for n in names]
    dur = float(runnable[0]["duration"]) if runnable else float(duration or float("nan"))
    comparison = Comparison(out, scenario, disturbance, dur, ordered, [], signum=signum)
    write_atomic(out / "comparison.csv", _csv_text(ordered))
    comparison.files.append(out / "comparison.csv")
    plot_error = ""
    try:
        comparison.files.extend(_plots(ordered, out, scenario, disturbance, say))
    except Exception as exc:  # noqa: BLE001 - the table must survive a plotting failure
        plot_error = f"{type(exc).__name__}: {exc}"
        say(f"  comparison plots failed: {plot_error}")
    md = _markdown(comparison, runnable[0] if runnable else None, plot_error)
    write_atomic(out / "comparison.md", md)
    comparison.files.insert(1, out / "comparison.md")
    return comparison


def _run_all(runnable, out: Path, jobs: int, plots: bool, replay: bool, cases: dict, say):
    """Run the cases as ``jobs`` batches in as many spawned processes; fill ``cases`` as
    the batches finish.

    On SIGINT or SIGTERM (``sim.app.signals``) the running batches are asked to stop
    (their runs end "interrupted" with valid folders) and collected; the workers end
    with the driver (``sim.studies.workers``).

    Returns:
        The signal that stopped the comparison, 0 if none.
    """
    total = len(runnable)
    finished: list[str] = []

    def record(fut, names: list[str]) -> None:
        try:
            results = fut.result()
        except Exception as exc:  # noqa: BLE001 - e.g. a worker killed by the OS
            results = [{"status": CaseStatus.FAILED, "reason": f"{type(exc).__name__}: {exc}",
                        "out_dir": None, "metrics": {}, "wall_time_s": float("nan")}
                       for _ in names]  # fmt: skip
        for name, res in zip(names, results, strict=True):
            cases[name] = CaseResult(
                name, res["status"], res["reason"] or "",
                Path(res["out_dir"]) if res["out_dir"] else None,
                dict(res["metrics"]), float(res["wall_time_s"]), res.get("worker_pid"),
            )
            finished.append(name)
            say(f"  [{len(finished)}/{total}] {name}: {res['status']} "
                f"(batch of {len(names)}, {res['wall_time_s']:.1f} s)")  # fmt: skip

    batches = [b for b in (list(runnable)[i::jobs] for i in range(jobs)) if b]
    with stop_on_signals() as stop:
        pool, pids = local_pool(len(batches), method="spawn")
        futures: dict = {}
        try:
            for batch in batches:
                fut = pool.submit(_run_batch, [dict(c) for c in batch],
                                  [str(out / c["controller"]) for c in batch], plots, replay)
                futures[fut] = [c["controller"] for c in batch]
            running = set(futures)
            while running and not stop:
                done, running = wait(running, timeout=0.25, return_when=FIRST_COMPLETED)
                for fut in done:
                    record(fut, futures[fut])
            if stop:
                say("  interrupted: collecting the running batches")
                signal_workers(pids, signal.SIGINT)  # their runs end "interrupted"
                done, late = wait(running, timeout=STOP_GRACE_S)
                for fut in done:
                    record(fut, futures[fut])
                if late:
                    signal_workers(pids, signal.SIGTERM)
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        signum = stop.signum
    for cfg in runnable:
        name = cfg["controller"]
        if name not in cases:
            cases[name] = CaseResult(
                name, RunStatus.INTERRUPTED, "the comparison was interrupted"
            )
    return signum


def _fmt(value) -> str:
    """A metric for the markdown table (4 significant digits, '-' for NaN/None)."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:.4g}"


def _csv_text(cases: list[CaseResult]) -> str:
    """comparison.csv: full-precision floats (repr), empty cells where a value is NaN/missing."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["controller", "status", *TABLE_METRICS, "wall_time_s", "run_dir", "reason"])
    for c in cases:
        row = [c.controller, c.status]
        for key in (*TABLE_METRICS, None):
            v = c.metrics.get(key) if key else c.wall_time_s
            ok = isinstance(v, (int, float)) and math.isfinite(v)
            row.append(repr(float(v)) if ok else "")
        row += [c.out_dir.name if c.out_dir else "", c.reason]
        w.writerow(row)
    return buf.getvalue()


def _markdown(cmp: Comparison, cfg, plot_error: str = "") -> str:
    lines = [
        f"# Controller comparison: {cmp.scenario}",
        "",
        f"Disturbance `{cmp.disturbance}`, {cmp.duration:g} s simulated"
        + (
            f", arm `{cfg['arm']}`, vehicle `{cfg['vehicle']}`, dt {cfg['dt']} s, "
            f"control_dt {cfg['control_dt']} s ({cfg['mode']}), seed {cfg['seed']}, "
            f"after-settle window from {cfg['settle_time']:g} s."
            if cfg
            else "."
        ),
        "Identical run configs except `controller`; each controller with its default gains "
        "(Table 5.1 for the Ch. 5 family; see docs/compare.md).",
        "",
        "| controller | status | "
        + " | ".join(_SHORT[k].replace("|", "\\|") for k in TABLE_METRICS)
        + " |",
        "|---|---|" + "---:|" * len(TABLE_METRICS),
    ]
    for c in cmp.cases:
        cells = [_fmt(c.metrics.get(k)) for k in TABLE_METRICS]
        lines.append(f"| {c.controller} | {c.status} | " + " | ".join(cells) + " |")
    notes = [c for c in cmp.cases if c.reason]
    if notes:
        lines += ["", "Notes:", ""]
        lines += [f"- {c.controller} ({c.status}): {c.reason}" for c in notes]
    lines += [
        "",
        "Run folders: " + ", ".join(
            f"[{c.controller}]({c.out_dir.name}/)" for c in cmp.cases if c.out_dir
        ),
        "",
        f"Plots failed: {plot_error}"
        if plot_error
        else "Plots: `paths_2d.png`, `paths_2d_panels.png` (Fig. 5.20), `error_sum.png` "
        "(Fig. 5.21)."
        if any(p.suffix == ".png" for p in cmp.files)
        else "Plots: none (no case logged a position reference).",
        "",
    ]
    return "\n".join(lines)


def error_sum(arrays: dict) -> tuple[np.ndarray, np.ndarray]:
    """Fig. 5.21: |e_1| + |e_2| + |e_3| [m] at each sample and its running integral [m s].

    Args:
        arrays: run arrays with ``t`` (N,), ``p_ned`` and ``p_ref_ned`` (N, 3).

    Returns:
        (s (N,), cumulative (N,)) with the trapezoidal integral, cumulative[0] = 0.
    """
    s = np.sum(np.abs(arrays["p_ned"] - arrays["p_ref_ned"]), axis=1)
    t = arrays["t"]
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (s[1:] + s[:-1]) * np.diff(t))])
    return s, cum


def _load_arrays(case: CaseResult) -> dict | None:
    if case.out_dir is None or not (case.out_dir / "result.npz").is_file():
        return None
    with np.load(case.out_dir / "result.npz") as npz:
        if not {"t", "p_ned", "p_ref_ned"} <= set(npz.files):  # e.g. the IBVS loop's arrays
            return None
        arrays = {k: npz[k] for k in ("t", "p_ned", "p_ref_ned")}
    return arrays if arrays["t"].shape[0] > 1 else None


def _plots(cases: list[CaseResult], out: Path, scenario: str, disturbance: str, say) -> list[Path]:
    """Fig. 5.20 (overlay and panels) and Fig. 5.21; matplotlib imported here only."""
    data = [(c, a) for c in cases if (a := _load_arrays(c)) is not None]
    if not data:
        say("  no case logged a position reference: no comparison plots")
        return []
    plt = pyplot()
    title = f"{scenario}, disturbance {disturbance}"
    ref = max((a for _, a in data), key=lambda a: a["t"].shape[0])["p_ref_ned"]
    written = []

    # Fig. 5.20, overlay: window = reference and start points, padded; wilder paths are clipped
    pts = np.vstack([ref[:, :2]] + [a["p_ned"][:1, :2] for _, a in data])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = np.maximum(0.5, 0.25 * (hi - lo))
    lo, hi = lo - pad, hi + pad
    fig, ax = plt.subplots(figsize=(8, 6.5))
    ax.plot(ref[:, 0], ref[:, 1], "k--", lw=1.2, label="desired")
    clipped = []
    for c, a in data:
        p = a["p_ned"]
        ax.plot(p[:, 0], p[:, 1], lw=1.1, label=f"{c.controller} ({c.status})")
        if np.any(p[:, :2] < lo) or np.any(p[:, :2] > hi):
            clipped.append(c.controller)
    ax.plot(*data[0][1]["p_ned"][0, :2], "ko", ms=4, label="start")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_xlabel("n1 (north) [m]")
    ax.set_ylabel("n2 (east) [m]")
    ax.set_aspect("equal", adjustable="box")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize="small")
    extra = f"\n(leaves this window: {', '.join(clipped)})" if clipped else ""
    ax.set_title(f"2D position, {title}{extra}")
    fig.tight_layout()
    written.append(save_figure(fig, out / "paths_2d.png"))

    # Fig. 5.20, one panel per controller (each with its own scale, like (a)-(e))
    n = len(data)
    cols = min(3, n)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.8 * rows), squeeze=False)
    for ax, (c, a) in zip(axes.flat, data, strict=False):
        ax.plot(ref[:, 0], ref[:, 1], "k--", lw=1, label="desired")  # the whole reference
        ax.plot(a["p_ned"][:, 0], a["p_ned"][:, 1], lw=1.1, label="actual")
        ax.set_title(f"{c.controller} ({c.status})", fontsize="medium")
        ax.set_xlabel("n1 [m]")
        ax.set_ylabel("n2 [m]")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    axes.flat[0].legend(loc="upper right", fontsize="small")
    fig.suptitle(f"2D position per controller, {title}")
    fig.tight_layout()
    written.append(save_figure(fig, out / "paths_2d_panels.png"))

    # Fig. 5.21
    fig, (ax0, ax1) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    positive = False
    for c, a in data:
        s, cum = error_sum(a)
        positive |= bool(np.any(s > 0))
        ax0.plot(a["t"], s, lw=1.1, label=c.controller)
        ax1.plot(a["t"], cum, lw=1.1, label=c.controller)
    ax0.set_ylabel("|e1| + |e2| + |e3| [m]")
    if positive:  # log scale: a diverging and a converged case fit on the same axes
        ax0.set_yscale("log")
    ax1.set_ylabel("running integral [m s]")
    ax1.set_xlabel("time [s]")
    ax0.grid(alpha=0.3, which="both")
    ax1.grid(alpha=0.3)
    ax0.legend(loc="upper right", fontsize="small")
    ax0.set_title(f"Sum of absolute position errors, {title}")
    fig.tight_layout()
    written.append(save_figure(fig, out / "error_sum.png"))
    return written


def summary_lines(cmp: Comparison) -> str:
    """The table printed at the end: one line per controller, then the folder."""
    width = max(len(c.controller) for c in cmp.cases)
    head = (
        f"{'controller':<{width}}  {'status':<11}  {'rms |e| m':>9}  {'max after':>9}  "
        f"{'final |e|':>9}  {'rms e_psi':>9}  {'int|e|dt':>9}  {'sat':>5}"
    )
    out = [head]
    for c in cmp.cases:
        m = c.metrics

        def cell(key, w=9, m=m):
            v = m.get(key)
            return f"{v:>{w}.4f}" if isinstance(v, float) and math.isfinite(v) else f"{'-':>{w}}"

        out.append(
            f"{c.controller:<{width}}  {c.status:<11}  {cell('rms_position_error_m')}  "
            f"{cell('max_position_error_after_settle_m')}  {cell('final_position_error_m')}  "
            f"{cell('rms_yaw_error_rad')}  {cell('integral_abs_position_error_m_s')}  "
            f"{cell('saturation_fraction', 5)}"
        )
    out.append(f"-> {cmp.out_dir} (comparison.md, comparison.csv, plots)")
    return "\n".join(out)
