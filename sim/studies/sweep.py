"""Monte Carlo and grid sweeps over run configs: ``uam sweep SPEC.toml``.

A spec (TOML) names a base scenario and one or more controllers, then axes:

.. code-block:: toml

    [sweep]
    name = "hover-robustness"
    scenario = "hover"                       # any `uam scenarios` name
    controller = ["geometric", "dobsc"]      # one name or a list
    seed = 2026                              # spec seed (integer >= 0)
    samples = 6                              # random draws per grid point

    [base]                                   # RunConfig keys over the scenario's
    duration = 4.0

    [grid]                                   # full factorial
    disturbance = ["none", "ch5", "eq4.29+4.30"]
    "gains.k_x" = [8.0, 16.0]

    [random]                                 # drawn per sample
    "initial.p_ned_offset" = { uniform = [-0.5, 0.5] }   # 3 components
    arm = { choice = ["thesis", "none"] }

    [success]                                # upper bounds on metrics
    final_position_error_m = 0.1

    [controllers.dobsc]                      # per-controller base, grid, random
    random = { "controller_options.mass_error" = { uniform = [-0.3, 0.3] } }

Axis keys are RunConfig keys (``disturbance``, ``arm``, ``duration``, ...), dotted
entries of its tables (``gains.k_x``, ``controller_options.mass_factor0``,
``initial.p_ned``, ``reference.T``, ``payload.<key>``), or the offsets
``initial.{p_ned,v_ned,eta,omega_frd}_offset`` added to the scenario's initial
state (a scalar offset means the same value on the 3 components).
Distributions: ``uniform = [lo, hi]``, ``loguniform = [lo, hi]``,
``normal = [mean, std]``, ``choice = [v, ...]``.

Cases: for each controller, the product of the common and the controller's grid
(in spec order), times ``samples``. Seeds (numpy ``SeedSequence`` spawn keys):
the draws of random axis ``k`` for sample ``s`` come from
``SeedSequence(seed, spawn_key=(0, s, crc32(k)))``, so every grid point and every
controller sees the same draws for a given sample (paired comparison, common
random numbers); the run seed of a case is drawn from
``SeedSequence(seed, spawn_key=(1, s, crc32(grid point)))``, so each case has
its own. Expansion is therefore deterministic and independent of the machine.

Cases run as batches of the engine: the driver packs the cases to run into batches
of at most ``batch_size`` (:func:`pack_cases`: one batch shares the controller, the
vehicle, the arm and the time grid, so its vehicles share a model group and a
controller ``batch_key()`` and step in lockstep), and each batch is one
``sim.app.run.execute_batch`` (no plots, no replay) writing every case's run folder
``OUT/cases/<case_id>/``, bitwise what ``execute`` writes for the case alone but for
the wall clock (``created_utc``, ``real_time_factor``). The driver writes
``case.json`` (parameters, status, metrics) when the batch returns, and a rerun skips
every case with a ``case.json``. A record's ``wall_time_s`` and ``cpu_time_s`` are its
batch's divided by the batch's cases (``batch_size``). A bad input (``ConfigError``:
e.g. an option a controller rejects) becomes an ``error`` row, an exception inside a
run a ``failed`` row, divergence a ``diverged`` row; none of them stops the sweep. At
the end it writes ``cases.csv`` (one row a case), ``plots/`` and ``report.md``
(``sim.studies.sweep_report``).

Runs on a local process pool (``forkserver``, imports preloaded) or, with
``scheduler``, on a Dask distributed cluster (one task a batch; workers need only
the installed package).
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import os
import re
import signal
import socket
import sys
import tempfile
import time
import traceback
import warnings
import zlib
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, wait
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from controllers import CONTROLLERS
from sim.app.flights import StateFeedbackFlight, flight_for
from sim.app.run import execute, execute_batch
from sim.app.signals import stop_on_signals
from sim.core.status import RunStatus
from sim.io.metrics import TRACKING_METRICS
from sim.io.run_folder import prepare_out_dir, write_atomic
from sim.scenarios.config import DEFAULTS, RunConfig, read_toml_file
from sim.scenarios.registry import SCENARIOS, scenario_config
from sim.studies.status import ERROR_STATUSES, CaseStatus
from sim.studies.sweep_report import write_outputs
from sim.studies.workers import STOP_GRACE_S, local_pool, signal_workers
from uam_pin.errors import SweepSpecError, UamError, UamWarning

__all__ = [
    "SweepSpec",
    "Case",
    "SweepResult",
    "load_spec",
    "parse_spec",
    "expand_cases",
    "iter_cases",
    "run_case",
    "run_cases_batch",
    "pack_cases",
    "run_sweep",
    "connect_scheduler",
    "MAX_CASES",
    "DEFAULT_BATCH_SIZE",
]

#: Cases per batch by default: measured in docs/sweeps.md § Throughput (the cost per
#: vehicle-step flattens out beyond a few dozen vehicles, and smaller batches keep both
#: workers busy to the end and a lost worker cheap).
DEFAULT_BATCH_SIZE = 32

#: Metrics that depend on the wall clock (excluded from reproducibility checks).
WALL_CLOCK_METRICS = ("real_time_factor",)
_VECTOR_INITIAL = ("p_ned", "v_ned", "eta", "omega_frd")
_TABLE_KEYS = (
    "gains",
    "controller_options",
    "arm_gains",
    "initial",
    "reference",
    "mount",
    "payload",
    "disturbance_constants",
)
_DISTRIBUTIONS = ("uniform", "loguniform", "normal", "choice")
_SPEC_SECTIONS = ("sweep", "base", "grid", "random", "success", "controllers")
_SWEEP_KEYS = ("name", "scenario", "controller", "seed", "samples")


@dataclass(frozen=True)
class Case:
    """One run of a sweep.

    Attributes:
        index: position in the expansion (0-based).
        case_id: ``<controller>-<sha256 of config_data, 10 hex>``: the folder name.
        controller: the vehicle controller.
        sample: random-draw index in [0, samples).
        seed: the run's seed (RunConfig ``seed``).
        params: axis key -> value (what the table shows; vectors as lists).
        config_data: the partial run config (scenario + base + axes), resolved
            by ``RunConfig.from_dict`` in the worker.
    """

    index: int
    case_id: str
    controller: str
    sample: int
    seed: int
    params: dict
    config_data: dict


@dataclass
class SweepSpec:
    """A parsed sweep spec (see the module docstring)."""

    name: str
    scenario: str
    controllers: list[str]
    seed: int
    samples: int
    base: dict
    grid: dict
    random: dict
    success: dict
    per_controller: dict
    source: str = "spec"

    def axis_keys(self) -> list[str]:
        """Every axis key, common first, in spec order (without duplicates)."""
        keys = list(self.grid) + list(self.random)
        for pc in self.per_controller.values():
            keys += list(pc["grid"]) + list(pc["random"])
        return list(dict.fromkeys(keys))


@dataclass
class SweepResult:
    """What ``run_sweep`` did."""

    out_dir: Path
    records: list[dict]
    ran: int
    skipped: int
    wall_time_s: float
    first_result_s: float = float("nan")
    table: Path | None = None
    report: Path | None = None
    plots: list[Path] = field(default_factory=list)
    #: the signal that stopped the sweep (0: none); its report is then not written.
    signum: int = 0

    @property
    def throughput_cases_per_min(self) -> float:
        """Cases run (not skipped) per minute of wall time (worker start-up included)."""
        return 60.0 * self.ran / self.wall_time_s if self.wall_time_s > 0 else float("nan")

    @property
    def steady_cases_per_min(self) -> float:
        """Cases per minute after the first result (without the worker start-up)."""
        span = self.wall_time_s - self.first_result_s
        if self.ran < 2 or not span > 0:
            return float("nan")
        return 60.0 * (self.ran - 1) / span


# ----------------------------------------------------------------------------- spec


#: The most cases a spec may expand to.
MAX_CASES = 1_000_000
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")


def load_spec(path: str | Path, base_overrides: dict | None = None) -> SweepSpec:
    """Read and validate a sweep spec file.

    Args:
        path: the TOML spec.
        base_overrides: RunConfig keys applied over ``[base]`` (e.g. a shorter
            ``duration`` for a smoke test).

    Raises:
        SweepSpecError: missing file, bad TOML, or a bad key (named in the message).
    """
    path = Path(path)
    data = read_toml_file(path, "sweep spec", SweepSpecError)
    if base_overrides:
        data.setdefault("base", {})
        if isinstance(data["base"], dict):
            data["base"].update(base_overrides)
    return parse_spec(data, str(path))


def parse_spec(data: dict, source: str = "spec") -> SweepSpec:
    """Validate a spec given as a dict (the parsed TOML).

    Raises:
        SweepSpecError: naming ``source`` and the offending key.
    """

    def err(msg: str) -> SweepSpecError:
        return SweepSpecError(f"{source}: {msg}")

    unknown = sorted(set(data) - set(_SPEC_SECTIONS))
    if unknown:
        raise err(f"unknown section(s) {unknown}; known: {', '.join(_SPEC_SECTIONS)}")
    if "sweep" not in data:
        raise err("sweep: the [sweep] table (scenario, controller) is required")
    sweep = _table(data, "sweep", err)
    unknown = sorted(set(sweep) - set(_SWEEP_KEYS))
    if unknown:
        raise err(f"sweep: unknown key(s) {unknown}; known: {', '.join(_SWEEP_KEYS)}")
    scenario = sweep.get("scenario")
    if scenario not in SCENARIOS:
        raise err(f"sweep.scenario: {scenario!r} is not a scenario; known: {', '.join(SCENARIOS)}")
    ctrl = sweep.get("controller")
    controllers = [ctrl] if isinstance(ctrl, str) else ctrl
    if not isinstance(controllers, list) or not controllers:
        raise err("sweep.controller: give a controller name or a non-empty list of names")
    for name in controllers:
        if name not in CONTROLLERS:
            raise err(
                f"sweep.controller: unknown controller {name!r}; known: {', '.join(CONTROLLERS)}"
            )
    if len(set(controllers)) != len(controllers):
        raise err(f"sweep.controller: duplicate names in {controllers}")
    seed = sweep.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise err(f"sweep.seed: expected an integer >= 0, got {seed!r}")
    samples = sweep.get("samples", 1)
    if not isinstance(samples, int) or isinstance(samples, bool) or samples < 1:
        raise err(f"sweep.samples: expected an integer >= 1, got {samples!r}")
    name = sweep.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise err(f"sweep.name: expected a string, got {name!r}")
    if not _NAME.fullmatch(name) or ".." in name:
        raise err(
            f"sweep.name: {name!r} names the folder runs/sweep-<name>: use letters, digits, "
            "'.', '_' and '-' only (no '/', no '..')"
        )

    base = _check_base(_table(data, "base", err), "base", err)
    grid = _check_grid(_table(data, "grid", err), "grid", err)
    rand = _check_random(_table(data, "random", err), "random", err)
    success = _table(data, "success", err)
    for key, bound in success.items():
        if key not in TRACKING_METRICS:  # before: every case quietly failed the criterion
            raise err(f"success.{key}: not a metric of a run; known: {', '.join(TRACKING_METRICS)}")
        if isinstance(bound, bool) or not isinstance(bound, (int, float)) or not bound >= 0:
            raise err(f"success.{key}: expected an upper bound >= 0 on the metric, got {bound!r}")
    per_controller = {}
    pcs = _table(data, "controllers", err)
    for cname, entry in pcs.items():
        where = f"controllers.{cname}"
        if cname not in controllers:
            raise err(f"{where}: {cname!r} is not in sweep.controller {controllers}")
        if not isinstance(entry, dict):
            raise err(f"{where}: expected a table with base, grid, random")
        bad = sorted(set(entry) - {"base", "grid", "random"})
        if bad:
            raise err(f"{where}: unknown key(s) {bad}; expected base, grid, random")
        per_controller[cname] = {
            "base": _check_base(_table(entry, "base", err, where), f"{where}.base", err),
            "grid": _check_grid(_table(entry, "grid", err, where), f"{where}.grid", err),
            "random": _check_random(_table(entry, "random", err, where), f"{where}.random", err),
        }
        clash = set(per_controller[cname]["grid"]) | set(per_controller[cname]["random"])
        clash &= set(grid) | set(rand)
        if clash:
            raise err(f"{where}: axis {sorted(clash)} is already a common axis")
    both = set(grid) & set(rand)
    if both:
        raise err(f"{sorted(both)}: an axis is either in [grid] or in [random], not both")
    for cname in controllers:  # the base of each controller is a valid flight: one
        # build (~0.02 s) catches what only the UAM knows (a recording too large for the
        # memory, an arm too heavy) before the sweep folder is written
        pc = per_controller.get(cname, {"base": {}})
        data = _deep_merge(_deep_merge(scenario_config(scenario), base), pc["base"])
        try:
            flight_for(RunConfig.from_dict({**data, "controller": cname}, f"[base] of {cname}"))
        except UamError as exc:
            raise err(str(exc)) from exc
    n_cases = sum(
        math.prod(len(v) for v in {**grid, **per_controller.get(c, {}).get("grid", {})}.values())
        * samples
        for c in controllers
    )
    if n_cases > MAX_CASES:
        raise err(
            f"{n_cases} cases ({len(controllers)} controller(s), {samples} sample(s) per grid "
            f"point) is more than {MAX_CASES}; lower sweep.samples or the grid"
        )
    return SweepSpec(
        name,
        scenario,
        list(controllers),
        seed,
        samples,
        base,
        grid,
        rand,
        dict(success),
        per_controller,
        source,
    )


def _table(data: dict, key: str, err, where: str = "") -> dict:
    value = data.get(key, {})
    if not isinstance(value, dict):
        label = f"{where}.{key}" if where else key
        raise err(f"{label}: expected a table, got {value!r}")
    return value


def _check_key(key: str, where: str, err) -> None:
    """An axis/base key must name a RunConfig key or a dotted entry of one of its tables."""

    head, _, tail = key.partition(".")
    if head not in DEFAULTS:
        raise err(f"{where}.{key!r}: unknown config key {head!r}; known: {', '.join(DEFAULTS)}")
    if head in ("controller", "scenario", "seed"):
        raise err(
            f"{where}.{key!r}: {head} is set by the sweep itself "
            "(use sweep.controller / sweep.scenario / sweep.seed)"
        )
    if tail:
        if head not in _TABLE_KEYS:
            raise err(
                f"{where}.{key!r}: {head!r} is not a table; only "
                f"{', '.join(_TABLE_KEYS)} take a dotted key"
            )
        if "." in tail:
            raise err(f"{where}.{key!r}: only one level of dotted keys is supported")
        if head == "initial":
            allowed = (*_VECTOR_INITIAL, "alpha", *(f"{k}_offset" for k in _VECTOR_INITIAL))
            if tail not in allowed:
                raise err(
                    f"{where}.{key!r}: initial has no {tail!r}; use one of {', '.join(allowed)}"
                )


def _check_base(base: dict, where: str, err) -> dict:
    for key in base:
        _check_key(key, where, err)
        if "." in key:
            raise err(f"{where}.{key!r}: write tables in [base] as tables, not dotted keys")
    return copy.deepcopy(base)


def _check_grid(grid: dict, where: str, err) -> dict:
    for key, values in grid.items():
        _check_key(key, where, err)
        if not isinstance(values, list) or not values:
            raise err(f"{where}.{key!r}: expected a non-empty list of values, got {values!r}")
        if key.endswith("_offset"):
            for v in values:
                _offset_vector(v, f"{where}.{key!r}", err)
    return copy.deepcopy(grid)


def _check_random(rand: dict, where: str, err) -> dict:
    for key, dist in rand.items():
        _check_key(key, where, err)
        label = f"{where}.{key!r}"
        if not isinstance(dist, dict) or len(dist) != 1 or next(iter(dist)) not in _DISTRIBUTIONS:
            raise err(
                f"{label}: expected one of {{ uniform = [lo, hi] }}, "
                f"{{ loguniform = [lo, hi] }}, {{ normal = [mean, std] }}, "
                f"{{ choice = [...] }}; got {dist!r}"
            )
        kind, args = next(iter(dist.items()))
        if not isinstance(args, list) or not args:
            raise err(f"{label}: {kind} needs a list, got {args!r}")
        if kind == "choice":
            continue
        if len(args) != 2 or not all(_is_number(a) for a in args):
            raise err(f"{label}: {kind} needs two numbers, got {args!r}")
        lo, hi = (float(a) for a in args)
        if kind in ("uniform", "loguniform") and not lo < hi:
            raise err(f"{label}: {kind} needs lo < hi, got {args!r}")
        if kind == "loguniform" and lo <= 0:
            raise err(f"{label}: loguniform needs lo > 0, got {args!r}")
        if kind == "normal" and not hi >= 0:
            raise err(f"{label}: normal needs std >= 0, got {args!r}")
    return copy.deepcopy(rand)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _offset_vector(value, label: str, err=None) -> list[float]:
    if _is_number(value):
        return [float(value)] * 3
    if isinstance(value, list) and len(value) == 3 and all(_is_number(v) for v in value):
        return [float(v) for v in value]
    msg = f"{label}: an offset is a number or 3 numbers, got {value!r}"
    raise (err(msg) if err else SweepSpecError(msg))


# ----------------------------------------------------------------------------- cases


def _crc(text: str) -> int:
    return zlib.crc32(text.encode())


def _draw(dist: dict, key: str, rng: np.random.Generator):
    kind, args = next(iter(dist.items()))
    size = 3 if key.endswith("_offset") else None
    if kind == "choice":
        return copy.deepcopy(args[int(rng.integers(len(args)))])
    lo, hi = float(args[0]), float(args[1])
    if kind == "uniform":
        x = rng.uniform(lo, hi, size)
    elif kind == "loguniform":
        x = np.exp(rng.uniform(math.log(lo), math.log(hi), size))
    else:
        x = rng.normal(lo, hi, size)
    return x.tolist() if size else float(x)


def _deep_merge(dst: dict, src: dict) -> dict:
    for key, value in src.items():
        if isinstance(value, dict) and isinstance(dst.get(key), dict):
            _deep_merge(dst[key], value)
        else:
            dst[key] = copy.deepcopy(value)
    return dst


def _apply(config: dict, key: str, value) -> None:
    """Set axis ``key`` in a partial run config (offsets add to the resolved initial state)."""

    head, _, tail = key.partition(".")
    if not tail:
        config[head] = copy.deepcopy(value)
        return
    table = config.setdefault(head, {})
    if head == "initial" and tail.endswith("_offset"):
        name = tail[: -len("_offset")]
        start = table.get(name, DEFAULTS["initial"][name])
        offset = _offset_vector(value, key)
        table[name] = [float(a) + b for a, b in zip(start, offset, strict=True)]
        return
    table[tail] = copy.deepcopy(value)


def _case_id(controller: str, config_data: dict) -> str:
    text = json.dumps(config_data, sort_keys=True, default=str)
    return f"{controller}-{hashlib.sha256(text.encode()).hexdigest()[:10]}"


def expand_cases(spec: SweepSpec) -> list[Case]:
    """Every case of ``spec``, in a deterministic order (see the module docstring)."""
    return list(iter_cases(spec))


def iter_cases(spec: SweepSpec) -> Iterator[Case]:
    """The cases of :func:`expand_cases`, one at a time (``--dry-run`` prints as it goes)."""
    index = 0
    for controller in spec.controllers:
        pc = spec.per_controller.get(controller, {"base": {}, "grid": {}, "random": {}})
        grid = {**spec.grid, **pc["grid"]}
        rand = {**spec.random, **pc["random"]}
        base = _deep_merge(scenario_config(spec.scenario), spec.base)
        _deep_merge(base, pc["base"])
        base["controller"] = controller
        keys = list(grid)
        for point in itertools.product(*(grid[k] for k in keys)):
            grid_params = dict(zip(keys, point, strict=True))
            point_text = json.dumps({"controller": controller, **grid_params}, sort_keys=True)
            for sample in range(spec.samples):
                params = dict(grid_params)
                for key, dist in rand.items():
                    ss = np.random.SeedSequence(spec.seed, spawn_key=(0, sample, _crc(key)))
                    params[key] = _draw(dist, key, np.random.default_rng(ss))
                ss = np.random.SeedSequence(spec.seed, spawn_key=(1, sample, _crc(point_text)))
                seed = int(ss.generate_state(1, np.uint32)[0])
                config_data = copy.deepcopy(base)
                for key, value in params.items():
                    _apply(config_data, key, value)
                config_data["seed"] = seed
                yield Case(
                    index,
                    _case_id(controller, config_data),
                    controller,
                    sample,
                    seed,
                    params,
                    config_data,
                )
                index += 1


# ----------------------------------------------------------------------------- one case


def run_case(case: Case, cases_dir: str, keep_runs: bool = True) -> dict:
    """Run one case; never raises for a bad config or a failing run.

    Args:
        case: the case.
        cases_dir: folder of the case folders (``OUT/cases``).
        keep_runs: write the run folder to ``cases_dir/<case_id>``; if False the
            run goes to a temporary folder that is removed (for workers without a
            shared file system).

    Returns:
        The case record: index, case_id, controller, sample, seed, params,
        status (completed | diverged | interrupted | error | failed), reason,
        metrics, wall_time_s, cpu_time_s (of this process), host, pid.
    """

    started = time.perf_counter()
    cpu_started = time.process_time()
    record = _record(case, CaseStatus.FAILED, "", socket.gethostname(), os.getpid())
    tmp = None
    try:

        cfg = RunConfig.from_dict(case.config_data, f"case {case.case_id}")
        if keep_runs:
            out = Path(cases_dir) / case.case_id
        else:
            tmp = tempfile.TemporaryDirectory(prefix="uam-case-")
            out = Path(tmp.name)
        # force: the case folder is the sweep's own (a retried error case holds case.json);
        # a case's warnings stay in its summary.json, not one stderr line per case
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UamWarning)
            outcome = execute(cfg, out, plots=False, replay=False, progress=False, force=True)
        record.update(
            status=outcome.status, reason=outcome.reason, metrics=_clean_metrics(outcome.metrics)
        )
    except UamError as exc:
        record.update(status=CaseStatus.ERROR, reason=f"{type(exc).__name__}: {exc}")
    except Exception as exc:  # noqa: BLE001 - a failing case is a row, not the end of a sweep
        tb = traceback.extract_tb(exc.__traceback__)
        where = f" at {Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else ""
        record.update(status=CaseStatus.FAILED, reason=f"{type(exc).__name__}: {exc}{where}")
    finally:
        if tmp is not None:
            tmp.cleanup()
    record["wall_time_s"] = time.perf_counter() - started
    record["cpu_time_s"] = time.process_time() - cpu_started
    return record


def run_cases_batch(cases: list[Case], cases_dir: str, keep_runs: bool = True) -> list[dict]:
    """Run cases as one batch of the engine (``sim.app.run.execute_batch``); never raises
    for a bad config or a failing run. Returns one record each, in order, as
    :func:`run_case` gives (``wall_time_s``, ``cpu_time_s``: the batch's divided by its
    cases; ``batch_size``). A case whose config is bad is an ``error`` row and does not
    stop the others; an exception inside the batch reruns its cases one by one, so that
    one case cannot fail the rest."""
    started, cpu_started = time.perf_counter(), time.process_time()
    host, pid = socket.gethostname(), os.getpid()
    records = [_record(case, CaseStatus.FAILED, "", host, pid) for case in cases]
    tmp = None if keep_runs else tempfile.TemporaryDirectory(prefix="uam-batch-")
    root = Path(cases_dir) if keep_runs else Path(tmp.name)
    todo, cfgs, plans, outs = [], [], [], []
    try:
        for j, case in enumerate(cases):
            try:
                cfg = RunConfig.from_dict(case.config_data, f"case {case.case_id}")
                plan = flight_for(cfg)
            except UamError as exc:
                records[j].update(status=CaseStatus.ERROR, reason=f"{type(exc).__name__}: {exc}")
                continue
            except Exception as exc:  # noqa: BLE001 - a failing case is a row
                records[j].update(status=CaseStatus.FAILED, reason=_where(exc))
                continue
            todo.append(j)
            cfgs.append(cfg)
            plans.append(plan)
            outs.append(root / case.case_id)
        if todo:
            try:
                # --no-run-folders: the engine's flights write nothing at all (IBVS
                # ones still run alone into the temporary folder)
                write = keep_runs or not all(isinstance(p, StateFeedbackFlight) for p in plans)
                with warnings.catch_warnings():  # they stay in each run's summary.json
                    warnings.simplefilter("ignore", UamWarning)
                    outcomes = execute_batch(cfgs, outs, plans=plans, write=write)
            except Exception:  # noqa: BLE001 - find the case that fails: each alone
                outcomes = None
            for n, j in enumerate(todo):
                if outcomes is None:
                    records[j] = run_case(cases[j], cases_dir, keep_runs)
                elif outcomes[n] is None:  # a stop request came before it ran
                    records[j].update(status=RunStatus.INTERRUPTED, reason="not run: stopped")
                else:
                    o = outcomes[n]
                    records[j].update(status=o.status, reason=o.reason,
                                      metrics=_clean_metrics(o.metrics))  # fmt: skip
    finally:
        if tmp is not None:
            tmp.cleanup()
    n = max(1, len(cases))
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu_started
    for rec in records:
        rec.update(wall_time_s=wall / n, cpu_time_s=cpu / n, batch_size=len(cases))
    return records


def _where(exc: BaseException) -> str:
    tb = traceback.extract_tb(exc.__traceback__)
    where = f" at {Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else ""
    return f"{type(exc).__name__}: {exc}{where}"


def pack_cases(todo: list[Case], batch_size: int) -> list[list[Case]]:
    """The cases in batches of at most ``batch_size`` that can step in lockstep: grouped
    by controller, vehicle, arm, mount and time grid (dt, control_dt, output_rate,
    duration, mode, integrator), in the order of ``todo`` within a group, the largest
    batches first. A case whose config does not resolve is a batch of its own (its row
    says why)."""
    groups: dict = {}
    for case in todo:
        try:
            cfg = RunConfig.from_dict(case.config_data, f"case {case.case_id}")
            key = tuple(json.dumps(cfg[k], sort_keys=True, default=str)
                        for k in ("controller", "vehicle", "arm", "mount", "dt", "control_dt",
                                  "output_rate", "duration", "mode", "integrator"))  # fmt: skip
        except UamError:
            key = ("unresolved", case.index)
        groups.setdefault(key, []).append(case)
    batches = [members[a : a + batch_size] for members in groups.values()
               for a in range(0, len(members), batch_size)]  # fmt: skip
    return sorted(batches, key=len, reverse=True)


def _clean_metrics(metrics: dict) -> dict:
    out = {}
    for key, value in metrics.items():
        if isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool):
            value = float(value)
            out[key] = value if math.isfinite(value) else None
    return out


def is_success(record: dict, success: dict) -> bool:
    """Completed, and every ``success`` bound holds (a missing or NaN metric fails)."""
    if record["status"] != RunStatus.COMPLETED:
        return False
    for key, bound in success.items():
        value = record["metrics"].get(key)
        if value is None or not value <= bound:
            return False
    return True


# ----------------------------------------------------------------------------- driver


def _record_path(out_dir: Path, case: Case) -> Path:
    return out_dir / "cases" / case.case_id / "case.json"


def _load_record(path: Path, case: Case) -> dict | None:
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if record.get("case_id") != case.case_id:
        return None
    record["index"] = case.index  # the same config may sit elsewhere in an edited spec
    return record


def _save_record(out_dir: Path, record: dict) -> None:

    path = out_dir / "cases" / record["case_id"] / "case.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, json.dumps(record, indent=1, sort_keys=True, default=float) + "\n")


def _local_executor(workers: int):
    """(pool, worker pids) of the local forkserver workers (``sim.studies.workers``)."""
    return local_pool(
        workers, ["sim.studies.sweep", "sim.app.run", "sim.scenarios.build", "controllers"]
    )


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path,
    *,
    workers: int = 2,
    scheduler=None,
    progress: bool = True,
    retry_failed: bool = False,
    keep_runs: bool = True,
    report: bool = True,
    batch_size: int = DEFAULT_BATCH_SIZE,
) -> SweepResult:
    """Run every case of ``spec`` not already recorded in ``out_dir``.

    Args:
        spec: a parsed spec.
        out_dir: the sweep folder (``cases/``, ``cases.csv``, ``plots/``, ``report.md``).
        workers: local worker processes; 0 runs the cases in this process.
            Ignored with ``scheduler``.
        scheduler: a Dask scheduler address (``tcp://host:8786``) or a
            ``distributed.Client``; None for the local pool.
        progress: a tqdm bar on stderr.
        retry_failed: rerun recorded ``error`` / ``failed`` cases too.
        keep_runs: keep every run folder (see :func:`run_case`).
        report: write ``cases.csv``, plots and ``report.md`` at the end.
        batch_size: cases per batch of the engine (:func:`pack_cases`); each local worker
            or Dask task runs one batch at a time.

    Returns:
        A :class:`SweepResult` with one record per case, in expansion order.

    Raises:
        SweepSpecError: batch_size < 1.
    """
    if isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1:
        raise SweepSpecError(f"--batch-size: a whole number >= 1, got {batch_size!r}")

    client = connect_scheduler(scheduler) if isinstance(scheduler, str) else scheduler
    try:
        return _run_sweep(spec, Path(out_dir), workers, client, progress, retry_failed,
                          keep_runs, report, batch_size)  # fmt: skip
    finally:
        if isinstance(scheduler, str):
            client.close()


def _run_sweep(spec, out_dir, workers, client, progress, retry_failed, keep_runs, report,
               batch_size):  # fmt: skip
    out_dir = prepare_out_dir(out_dir)
    cases = expand_cases(spec)
    (out_dir / "cases").mkdir(exist_ok=True)
    _write_spec_copy(spec, out_dir, len(cases))
    records: dict[int, dict] = {}
    todo: list[Case] = []
    for case in cases:
        rec = _load_record(_record_path(out_dir, case), case)
        if rec is not None and rec["status"] == RunStatus.INTERRUPTED:
            rec = None  # recorded by an older version: it did not run to its end
        if rec is not None and not (retry_failed and rec["status"] in ERROR_STATUSES):
            records[case.index] = rec
        else:
            todo.append(case)
    skipped = len(records)
    from tqdm import tqdm

    bar = tqdm(
        total=len(cases),
        initial=skipped,
        unit="case",
        file=sys.stderr,
        disable=not progress,
        desc=spec.name,
        dynamic_ncols=True,
    )
    started = time.perf_counter()
    first: list[float] = []
    cases_dir = str(out_dir / "cases")

    def done(rec: dict, persist: bool = True) -> None:
        if not first:
            first.append(time.perf_counter() - started)
        rec["success"] = is_success(rec, spec.success)
        if persist:
            _save_record(out_dir, rec)
        records[rec["index"]] = rec
        bar.update(1)
        failures = sum(1 for r in records.values() if not r["success"])
        bar.set_postfix(fail=failures, refresh=False)

    with stop_on_signals() as stop:
        try:
            batches = pack_cases(todo, batch_size)
            if not todo:
                pass  # everything already recorded
            elif client is not None:
                _run_dask(batches, cases_dir, keep_runs, client, done, stop)
            elif workers == 0:
                for batch in batches:
                    if stop:
                        break
                    for rec in run_cases_batch(batch, cases_dir, keep_runs):
                        done(rec, persist=rec["status"] != RunStatus.INTERRUPTED)
            else:
                _run_pool(batches, cases_dir, keep_runs, workers, done, stop)
        finally:
            bar.close()
        signum = stop.signum
    wall = time.perf_counter() - started
    ordered = [records[c.index] for c in cases if c.index in records]
    result = SweepResult(
        out_dir, ordered, len(todo), skipped, wall, first[0] if first else float("nan")
    )
    result.signum = signum
    if report and not signum:

        result.table, result.plots, result.report = write_outputs(spec, ordered, out_dir, result)
    return result


def _record(case: Case, status, reason: str, host: str, pid: int) -> dict:
    """A case record with the case's identity and no metrics yet (see :func:`run_case`)."""
    return {
        "index": case.index,
        "case_id": case.case_id,
        "controller": case.controller,
        "sample": case.sample,
        "seed": case.seed,
        "params": case.params,
        "status": status,
        "reason": reason,
        "metrics": {},
        "host": host,
        "pid": pid,
    }


def _lost(case: Case, exc: BaseException) -> dict:
    record = _record(case, CaseStatus.LOST, f"worker lost: {type(exc).__name__}: {exc}", "", 0)
    record.update(wall_time_s=float("nan"), cpu_time_s=float("nan"))
    return record


#: How long ``uam sweep --scheduler`` waits for the scheduler to answer [s].
SCHEDULER_TIMEOUT_S = 10.0


def _run_pool(batches: list[list[Case]], cases_dir: str, keep_runs: bool, workers: int, done,
              stop) -> None:  # fmt: skip
    """The batches on a local pool. On a stop request: queued batches are cancelled, the
    running ones are asked to stop (SIGINT, which an idle worker ignores) and their
    records collected, the completed ones recorded."""
    pool, pids = _local_executor(workers)
    futures = {pool.submit(run_cases_batch, batch, cases_dir, keep_runs): batch
               for batch in batches}  # fmt: skip
    pending = set(futures)
    try:
        while pending and not stop:
            finished, pending = wait(pending, timeout=0.25, return_when=FIRST_COMPLETED)
            for fut in finished:
                _collect(fut, futures[fut], done)
        if pending:  # stopped: cancel the queue, stop the running batches, collect them
            running = {fut for fut in pending if not fut.cancel()}
            signal_workers(pids, signal.SIGINT)
            finished, late = wait(running, timeout=STOP_GRACE_S)
            for fut in finished:
                _collect(fut, futures[fut], done)
            if late:
                signal_workers(pids, signal.SIGTERM)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _collect(fut, batch: list[Case], done) -> None:
    """Record a finished batch: an interrupted case is not persisted (rerun next time)."""
    try:
        records = fut.result()
    except Exception as exc:  # noqa: BLE001 - a dead worker: not recorded, rerun
        for case in batch:
            done(_lost(case, exc), persist=False)
        return
    for rec in records:
        done(rec, persist=rec["status"] != RunStatus.INTERRUPTED)


def connect_scheduler(address: str, timeout_s: float = SCHEDULER_TIMEOUT_S):
    """A ``distributed.Client`` of ``address``, or one clear error after ``timeout_s``.

    Raises:
        SweepSpecError: no scheduler answered (names the address and the wait).
    """
    from distributed import Client

    try:
        return Client(address, timeout=timeout_s)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise SweepSpecError(
            f"--scheduler {address}: no Dask scheduler answered within {timeout_s:g} s "
            f"({exc}); check the address and that `dask scheduler` runs there"
        ) from exc


def _run_dask(batches: list[list[Case]], cases_dir: str, keep_runs: bool, client, done,
              stop) -> None:  # fmt: skip
    """The batches as Dask tasks. On a stop request the tasks left are cancelled."""
    from distributed import wait as dask_wait

    futures = {}
    for batch in batches:
        fut = client.submit(
            run_cases_batch,
            batch,
            cases_dir,
            keep_runs,
            pure=False,
            key=f"uam-batch-{batch[0].case_id}-{len(batch)}-{time.time_ns()}",
        )
        futures[fut.key] = (fut, batch)
    pending = [f for f, _ in futures.values()]
    try:
        while pending and not stop:
            try:
                result = dask_wait(pending, timeout=0.25, return_when="FIRST_COMPLETED")
            except TimeoutError:
                continue
            for fut in result.done:
                _collect(fut, futures[fut.key][1], done)
            pending = list(result.not_done)
    finally:
        if pending:
            client.cancel(pending)


def _write_spec_copy(spec: SweepSpec, out_dir: Path, n_cases: int) -> None:

    info = {
        "name": spec.name,
        "source": spec.source,
        "scenario": spec.scenario,
        "controllers": spec.controllers,
        "seed": spec.seed,
        "samples": spec.samples,
        "base": spec.base,
        "grid": spec.grid,
        "random": spec.random,
        "success": spec.success,
        "controllers_overrides": spec.per_controller,
        "cases": n_cases,
    }
    write_atomic(out_dir / "sweep.json", json.dumps(info, indent=1, default=str) + "\n")
