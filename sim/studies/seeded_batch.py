"""``uam run SCENARIO --batch N --seed S``: N seeded variations of one scenario, one batch.

Case i (0 .. N-1) is the scenario's config with

- its run seed ``seed_i = SeedSequence(S, spawn_key=(i,)).generate_state(1, uint32)[0]``
  (:func:`case_seed`), written as the case's ``seed``;
- its variations, drawn from ``numpy.random.default_rng(seed_i)`` by the one seeded
  draw of the project (``sim.scenarios.randomize.draw_episode``, in its fixed order),
  over these ranges (:data:`RANGES`), each uniform per component:

  ====================================  =============================================
  config key                            range
  ====================================  =============================================
  ``initial.p_ned``                     the scenario's start + U(-0.1, 0.1) m per axis
  ``initial.eta``                       the scenario's start + U(-5, 5) deg per angle
  ``disturbance_constants.f_ext_ned``   the scenario's constant force x U(0.8, 1.2)
                                        per axis [N] (eq. 2.5, NED)
  ``disturbance_constants.tau_ext_frd`` the scenario's constant torque x U(0.8, 1.2)
                                        per axis [N m] (FRD)
  ``controller_options.<estimate>``     the config's (or the controller's default)
                                        x U(0.8, 1.2), for the initial-estimate
                                        options of :data:`INITIAL_ESTIMATES`
  ====================================  =============================================

  The disturbance constants vary only when the scenario has some (``ch4``: 0.2, ``ch5``:
  0.3; ``hover`` has none, so its cases stay undisturbed: ``--disturbance ch4`` gives
  them one to vary), the estimates only for a controller that has such options.

A key given with ``--set`` (``initial.p_ned``, or a table such as ``initial``) is not
varied: every case keeps the set value. Every range is still drawn, so fixing one key
leaves the draws of the others as they were. Each case's ``config.toml`` holds its
values, so ``uam run --config OUT/case-001/config.toml`` flies that case alone, bitwise
(result.npz) what the batch gave it; the same S gives bitwise the same folders.

The cases fly as lockstep batches of the engine (``sim.app.run.execute_batch``: they
share every key that splits a batch, see ``sim.app.batch``) and each writes its run
folder ``OUT/case-000``, ... (no plots or replay unless asked). Then ``OUT/batch.csv``
has one row a case: ``case``, ``seed``, ``status``, the varied values (a vector as
``key.0``, ``key.1``, ``key.2`` and ``key.norm``), the metrics of :data:`CSV_METRICS`
and ``reason``. A stop request (SIGINT, SIGTERM) ends the running cases
``interrupted`` (their folders say so) and batch.csv is still written, with that status.

OUT must be new, empty or an earlier batch (batch.csv and case-* folders only), which is
then replaced whole once every case is valid: its case folders would otherwise stay
beside the new ones, with plots of other flights. Any other folder needs ``force``.
"""

from __future__ import annotations

import inspect
import math
import re
import shutil
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from controllers import controller_class
from sim.app.flights import StateFeedbackFlight, flight_for
from sim.app.run import RunOutcome, execute_batch
from sim.core.status import RunStatus
from sim.io.run_folder import prepare_out_dir
from sim.scenarios.config import RunConfig
from sim.scenarios.randomize import check_randomization, draw_episode
from sim.studies.sweep_report import flat_params, write_rows
from uam_pin.errors import ConfigError

__all__ = [
    "RANGES",
    "INITIAL_ESTIMATES",
    "CSV_METRICS",
    "SeededCase",
    "SeededBatch",
    "case_seed",
    "seeded_cases",
    "run_seeded_batch",
    "check_batch_size",
]

#: The documented ranges (module docstring): half-widths of the initial errors and the
#: relative half-width of the disturbance constants and the initial estimates.
RANGES = {
    "initial.p_ned": 0.1,  # [m]
    "initial.eta": math.radians(5.0),  # [rad]
    "disturbance_constants": 0.2,  # relative
    "controller_options": 0.2,  # relative
}

#: The options of each controller that set its initial estimates: a_hat(0) = 1/(f m) and
#: J_v_hat(0) = f J_v of Sec. 4.4 (absc, absc-modified, ioabsc); the model DOBSC's
#: observers start from, m_c = (1 - e) m and J_c = (1 - e) J (Sec. 5.6).
INITIAL_ESTIMATES = {
    "absc": ("mass_factor0", "inertia_factor0"),
    "absc-modified": ("mass_factor0", "inertia_factor0"),
    "ioabsc": ("m_hat0_factor", "J_hat0_factor"),
    "dobsc": ("mass_error", "inertia_error"),
}

#: The metrics of batch.csv (none depends on the wall clock).
CSV_METRICS = (
    "rms_position_error_m",
    "final_position_error_m",
    "max_position_error_m",
    "max_position_error_after_settle_m",
    "rms_yaw_error_rad",
    "saturation_fraction",
    "simulated_time_s",
)


@dataclass
class SeededCase:
    """Case ``index`` of a seeded batch: its seed, config and varied values (key -> value)."""

    index: int
    seed: int
    cfg: RunConfig
    varied: dict

    @property
    def name(self) -> str:
        return f"case-{self.index:03d}"


@dataclass
class SeededBatch:
    """What :func:`run_seeded_batch` did."""

    out_dir: Path
    cases: list[SeededCase]
    outcomes: list[RunOutcome | None]
    statuses: list[str]
    wall_time_s: float
    cpu_time_s: float
    steps: int  # physics steps of one case
    table: Path | None = None
    signum: int = 0
    counts: dict = field(default_factory=dict)

    @property
    def engine_wall_time_s(self) -> float:
        """The wall time of the lockstep loops alone [s]: the sum over the batch's chunks
        (each case's outcome holds its chunk's), without building, compiling and writing."""
        return float(sum({o.wall_time_s for o in self.outcomes if o is not None}))

    @property
    def per_vehicle_step_us(self) -> float:
        """The process's CPU time over N cases x steps [us] (as ``uam bench`` counts a
        vehicle-step; building the cases and writing their folders included)."""
        return 1e6 * self.cpu_time_s / max(1, len(self.cases) * self.steps)

    @property
    def engine_per_vehicle_step_us(self) -> float:
        """The engine's wall time over N cases x steps [us] (the loop alone; a loaded
        machine inflates it)."""
        return 1e6 * self.engine_wall_time_s / max(1, len(self.cases) * self.steps)

    def summary_line(self) -> str:
        n = len(self.cases)
        counts = ", ".join(f"{v} {k}" for k, v in self.counts.items())
        return (
            f"{n} case{'s' if n != 1 else ''}: {counts}; wall {self.wall_time_s:.1f} s, CPU "
            f"{self.cpu_time_s:.1f} s: {self.per_vehicle_step_us:.1f} us CPU per vehicle-step"
            f" ({n} x {self.steps} steps; the loop alone {self.engine_wall_time_s:.2f} s wall,"
            f" {self.engine_per_vehicle_step_us:.1f} us) -> {self.table or self.out_dir}"
        )


#: The most cases of one ``--batch`` (each is a run folder, and every case is validated
#: before the first flies: 10^8 sat minutes in that loop without a word).
MAX_BATCH_CASES = 100_000


def check_batch_size(n) -> int:
    """``--batch N``: a whole number in [1, :data:`MAX_BATCH_CASES`].

    Raises:
        ConfigError: naming ``--batch``.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ConfigError(f"--batch: the number of cases is a whole number >= 1, got {n!r}")
    if n > MAX_BATCH_CASES:
        raise ConfigError(
            f"--batch: {n} cases, more than {MAX_BATCH_CASES} (each one a run folder); fly "
            "fewer, or a sweep (`uam sweep`, docs/sweeps.md) with --no-run-folders"
        )
    return int(n)


def case_seed(batch_seed: int, i: int) -> int:
    """The run seed of case i of a batch seeded ``batch_seed`` (module docstring)."""
    ss = np.random.SeedSequence(int(batch_seed), spawn_key=(int(i),))
    return int(ss.generate_state(1, np.uint32)[0])


def _estimate_nominal(cfg: RunConfig, name: str, controller) -> float:
    """The initial-estimate option ``name``: the config's, else the controller's default
    (its keyword default, or the value the built controller keeps)."""
    if name in cfg["controller_options"]:
        return float(cfg["controller_options"][name])
    param = inspect.signature(controller_class(cfg["controller"]).__init__).parameters.get(name)
    if param is not None and param.default is not inspect.Parameter.empty:
        return float(param.default)
    return float(getattr(controller, name))


def _relative(values, h: float) -> list[list[float]]:
    """Per-component ranges value x [1 - h, 1 + h] (ordered for a negative value)."""
    return [sorted((float(v) * (1.0 - h), float(v) * (1.0 + h))) for v in values]


def _fixed(sets: dict, prefix: str = "") -> set[str]:
    """The dotted keys a ``--set`` dict gives, tables and their entries."""
    out: set[str] = set()
    for key, value in sets.items():
        dotted = f"{prefix}{key}"
        out.add(dotted)
        if isinstance(value, dict):
            out |= _fixed(value, f"{dotted}.")
    return out


def seeded_cases(base: RunConfig, n: int, seed: int, sets: dict | None = None,
                 plan: StateFeedbackFlight | None = None) -> list[SeededCase]:  # fmt: skip
    """The N cases of a batch seeded ``seed`` over ``base`` (module docstring).

    Args:
        base: the resolved scenario config (its ``seed`` is replaced per case).
        sets: the ``--set`` overrides (their keys are not varied).
        plan: ``flight_for(base)`` if made already.

    Raises:
        ConfigError: bad N or seed, or an IBVS scenario (not on the batch engine yet).
    """
    n = check_batch_size(n)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"--seed: the batch seed is a whole number >= 0, got {seed!r}")
    plan = flight_for(base) if plan is None else plan
    if not isinstance(plan, StateFeedbackFlight):
        raise ConfigError(
            f"--batch: scenario {base['scenario']!r} is an IBVS scenario, which does not fly "
            "on the batch engine yet; run its cases one by one"
        )
    case0 = plan.setup.case
    fixed = _fixed(sets or {})
    h = RANGES["disturbance_constants"]
    dist = case0.disturbance
    spec = {"p_ned_m": RANGES["initial.p_ned"], "eta_rad": RANGES["initial.eta"],
            "f_ext_ned_n": _relative(dist.f_ext_ned, h),
            "tau_ext_frd_n_m": _relative(dist.tau_ext_frd, h),
            "estimates": {name: _relative([_estimate_nominal(base, name, case0.controller)],
                                          RANGES["controller_options"])[0]
                          for name in INITIAL_ESTIMATES.get(base["controller"], ())}}  # fmt: skip
    spec = check_randomization(spec, case0.uam.n_arm, "--batch")
    p0, eta0 = np.array(base["initial"]["p_ned"], float), np.array(base["initial"]["eta"], float)
    cases = []
    for i in range(n):
        s = case_seed(seed, i)
        draw = draw_episode(np.random.default_rng(s), spec)
        values = {
            "initial.p_ned": (p0 + draw.p_ned_m).tolist(),
            "initial.eta": (eta0 + draw.eta_rad).tolist(),
        }
        if np.any(dist.f_ext_ned != 0):
            values["disturbance_constants.f_ext_ned"] = draw.f_ext_ned_n.tolist()
        if np.any(dist.tau_ext_frd != 0):
            values["disturbance_constants.tau_ext_frd"] = draw.tau_ext_frd_n_m.tolist()
        for name, value in draw.estimates.items():
            values[f"controller_options.{name}"] = value
        varied = {k: v for k, v in values.items() if k not in fixed}
        data = {**base, "seed": s}
        for key, value in varied.items():
            head, tail = key.split(".")
            data[head] = {**data[head], tail: value}
        cases.append(SeededCase(i, s, RunConfig.from_dict(data, f"--batch case {i}"), varied))
    return cases


def _bar(duration: float, n: int, enabled: bool):
    """A tqdm bar over the simulated time of the lockstep batch (a new chunk of the batch
    restarts it); returns (on_fraction, close)."""
    from tqdm import tqdm

    bar = tqdm(total=round(duration, 3), unit="sim s", file=sys.stderr, disable=not enabled,
               bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} sim s [{elapsed}<{remaining}]",
               desc=f"batch of {n}")  # fmt: skip

    def on_fraction(fraction: float) -> None:
        value = round(fraction * duration, 3)
        if value < bar.n:
            bar.reset()
        bar.update(value - bar.n)

    def close() -> None:
        bar.update(bar.total - bar.n)
        bar.close()

    return on_fraction, close


def run_seeded_batch(base: RunConfig, n: int, seed: int, out_dir: Path, *,
                     sets: dict | None = None, plots: bool = False, replay: bool = False,
                     progress=True, force: bool = False) -> SeededBatch:  # fmt: skip
    """Fly the N seeded cases of ``base`` and write ``OUT/case-*`` and ``OUT/batch.csv``.

    Args:
        progress: a progress bar on stderr (bool), or a callable(fraction) instead.
        force: write into ``out_dir`` even if it holds other files than a batch's.

    Raises:
        ConfigError (and other UamError) for bad input, before anything is written.
    """
    cases = seeded_cases(base, n, seed, sets)
    plans = [flight_for(c.cfg) for c in cases]  # every case validated before any output
    old_batch = _check_batch_folder(Path(out_dir), force)
    for name in old_batch:
        path = Path(out_dir) / name
        if path.is_dir():
            shutil.rmtree(path)
        else:
            path.unlink()
    out_dir = prepare_out_dir(Path(out_dir))
    if callable(progress):
        on_fraction, close = progress, (lambda: None)
    else:
        on_fraction, close = _bar(float(base["duration"]), len(cases), bool(progress))
    started, cpu0 = time.perf_counter(), time.process_time()
    try:
        outcomes = execute_batch([c.cfg for c in cases], [out_dir / c.name for c in cases],
                                 plans=plans, plots=plots, replay=replay,
                                 progress=on_fraction)  # fmt: skip
    finally:
        close()
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu0
    statuses = [str(RunStatus.INTERRUPTED) if o is None else str(o.status) for o in outcomes]
    counts: dict[str, int] = {}
    for st in statuses:
        counts[st] = counts.get(st, 0) + 1
    steps = int(round(float(base["duration"]) / float(base["dt"])))
    signum = max((o.signum for o in outcomes if o is not None), default=0)
    result = SeededBatch(out_dir, cases, outcomes, statuses, wall, cpu, steps, counts=counts,
                         signum=signum)  # fmt: skip
    result.table = write_rows(_rows(cases, outcomes, statuses), out_dir / "batch.csv")
    return result


def _check_batch_folder(out_dir: Path, force: bool) -> list[str]:
    """What of an earlier batch in ``out_dir`` to remove (module docstring).

    Raises:
        ConfigError: ``out_dir`` holds other files and ``force`` is not given.
    """
    if not out_dir.is_dir():
        return []
    names = sorted(p.name for p in out_dir.iterdir())
    ours = [n for n in names if n == "batch.csv" or re.fullmatch(r"case-\d{3,}", n)]
    if "batch.csv" in names and len(ours) == len(names):
        return ours
    if names and not force:
        shown = ", ".join(names[:5]) + (", ..." if len(names) > 5 else "")
        raise ConfigError(
            f"--out: {out_dir} exists and is not a batch folder (it holds {shown}); choose "
            "a new folder, or --force to write the batch into it anyway"
        )
    return []


def _rows(cases: list[SeededCase], outcomes, statuses: list[str]) -> list[dict]:
    keys = list(cases[0].varied) if cases else []
    rows = []
    for case, outcome, status in zip(cases, outcomes, statuses, strict=True):
        metrics = {} if outcome is None else outcome.metrics
        row = {"case": case.name, "seed": case.seed, "status": status}
        row.update(flat_params(case.varied, keys))
        row.update({k: metrics.get(k) for k in CSV_METRICS})
        row["reason"] = "not run: stopped" if outcome is None else outcome.reason
        rows.append(row)
    return rows
