"""The runs of a reproduction, and how they are run: batches, IBVS flights, nominal set-ups.

A :class:`Run` is one simulation the claims read:

- ``batch``: a state-feedback run config (Chs. 4-5, Sec. 5.6) on the full simulator; every
  such run goes through ``sim.app.batch.run_batch``, which steps the configs that can
  share a time grid and a law in one lockstep batch;
- ``ibvs``: an IBVS scenario (Ch. 3), flown through the pipeline's flight
  (``sim.app.flights.flight_for(cfg).fly()``);
- ``nominal``: a set-up of ``sim.studies.reproduce.setups`` on the rigid plant of the
  proofs (``sim.plants.rigid.run_rigid``).

:func:`prepare` resolves a run (bad input raises here, before anything runs) and computes
its cache key (``sim.studies.reproduce.cache``). :func:`execute` runs what the cache does
not hold, in ``jobs`` worker processes or in this one, with a progress bar, and returns
one :class:`~sim.studies.reproduce.cache.RunData` per run id. Runs with equal keys (the
same resolved config and sources) run once.
"""

from __future__ import annotations

import json
import math
import os
import queue
import sys
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from multiprocessing import Manager, get_context

import numpy as np

from controllers import CONTROLLERS
from sim.app.batch import run_batch
from sim.app.flights import flight_for
from sim.app.run import resolve_config
from sim.core.status import RunStatus
from sim.references.vehicle import Figure8, Hover
from sim.scenarios.config import RunConfig
from sim.studies.reproduce import setups
from sim.studies.reproduce.cache import RunCache, RunData, run_key

__all__ = ["Run", "Prepared", "prepare", "execute", "NOMINAL_SETUPS", "BATCH_ARRAYS",
           "IBVS_ARRAYS"]  # fmt: skip

#: The arrays of a state-feedback run the report keeps (plus every ``est_*`` but J_v_hat).
BATCH_ARRAYS = (
    "t", "p_ned", "p_ref_ned", "eta", "psi_ref", "saturated", "u_cmd", "u_real",
    "tau_cmd_frd", "tau_real_frd", "truth_m", "truth_J", "truth_d_f", "truth_d_tau",
    "ee_world", "payload_world", "payload_attached", "alpha", "alpha_ref",
)  # fmt: skip
#: The arrays of an IBVS run the report keeps.
IBVS_ARRAYS = (
    "t", "p_ned", "eta", "features", "features_true", "est_e_h_hat", "est_v_h_hat",
    "est_D_h_hat", "est_e_l_hat", "est_v_l_hat", "est_D_l_hat", "v_h", "v_l", "D_h", "D_l",
    "f_T", "tau_frd", "lateral_error", "height_error", "phi_ref", "theta_ref", "psi_ref",
)  # fmt: skip
_SKIP_EST = ("est_J_v_hat", "est_phi_theta_d_dot")


@dataclass(frozen=True)
class Run:
    """One simulation of the reproduction.

    Attributes:
        id: its name in the report (e.g. ``ch4.fig8_fixed.printed``).
        kind: ``batch``, ``ibvs`` or ``nominal`` (module docstring).
        spec: batch / ibvs: ``{"scenario": name, "set": {key: value}}`` (the ``set`` values
            merge into the scenario's tables as ``uam run --set`` does); nominal:
            ``{"setup": a key of NOMINAL_SETUPS, "args": {...}}``.
        title: what it is, in words.
    """

    id: str
    kind: str
    spec: dict
    title: str = ""


@dataclass
class Prepared:
    """A run resolved: its config (a RunConfig, or the nominal set-up), key and cost."""

    run: Run
    config: dict
    config_text: str
    key: str
    modules: list[str]
    cost: float  # estimated vehicle-seconds (for the progress bar and the scheduler)
    group: tuple = field(default_factory=tuple)


# ------------------------------------------------------------------ nominal set-ups
def _nominal_errors(reference, out: dict, yaw: bool = True) -> dict[str, np.ndarray]:
    e = setups.errors(reference, out)
    if not yaw:
        e.pop("e_psi")
    return e


def _cascade(differentiator: str, t_final: float) -> dict:
    out = setups.ioabsc_cascade(differentiator, t_final)
    return {"status": out["status"], **_nominal_errors(Figure8(), out)}


def _outer(t_final: float) -> dict:
    out = setups.ioabsc_outer(t_final)
    a_err = np.abs(out["estimates"]["a_hat"] - setups.IOABSC_A) / setups.IOABSC_A
    return {"status": out["status"], "a_err": a_err, **_nominal_errors(Figure8(), out, False)}


def _pe(reference: str, t_final: float) -> dict:
    ref = Hover(p_ned=(0.0, 0.0, -1.0)) if reference == "hover" else Figure8(T=float(reference))
    out = setups.ioabsc_force_run(ref, t_final)
    a_err = np.abs(out["estimates"]["a_hat"] - setups.IOABSC_A) / setups.IOABSC_A
    return {"status": out["status"], "F": out["F"], "V": out["V"], "a_err": a_err,
            **_nominal_errors(ref, out, False)}  # fmt: skip


def _floor(differentiator: str) -> dict:
    out = setups.exact_model_floor(differentiator)
    return {"status": out["status"], **_nominal_errors(Figure8(), out)}


def _absc(t_final: float, gains: dict | None = None) -> dict:
    out = setups.absc_run(t_final, gains or None)
    return {"status": out["status"], **_nominal_errors(Figure8(), out)}


def _absc_modified(t_final: float) -> dict:
    out = setups.absc_modified_run(t_final)
    return {"status": out["status"], **_nominal_errors(Figure8(), out)}


#: name -> (function of the spec's args -> {"status", arrays...}, the controller modules).
NOMINAL_SETUPS: dict[str, tuple[Callable[..., dict], tuple[str, ...]]] = {
    "ioabsc_cascade": (_cascade, ("controllers.ioabsc",)),
    "ioabsc_outer": (_outer, ("controllers.ioabsc",)),
    "ioabsc_pe": (_pe, ("controllers.ioabsc",)),
    "ioabsc_floor": (_floor, ("controllers.ioabsc",)),
    "absc": (_absc, ("controllers.absc",)),
    "absc_modified": (_absc_modified, ("controllers.absc_modified",)),
}
#: Relative step cost of a nominal run per simulated second (vs a 1 kHz UAM step).
_NOMINAL_COST = {"ioabsc_cascade": 0.15, "ioabsc_outer": 0.1, "ioabsc_pe": 0.1,
                 "ioabsc_floor": 0.15, "absc": 0.3, "absc_modified": 0.3}  # fmt: skip
_IBVS_COST = 10.0  # an IBVS second (4 kHz, Python loop) against a batch vehicle-second


# ------------------------------------------------------------------ prepare
def _controller_module(name: str) -> str:
    return CONTROLLERS[name].split(":")[0] if name in CONTROLLERS else "controllers.ibvs"


def prepare(run: Run) -> Prepared:
    """Resolve ``run`` (ConfigError on bad input) and compute its key and cost."""
    here = (__name__,)  # what this module keeps of a run is part of the key
    if run.kind in ("batch", "ibvs"):
        cfg = resolve_config(run.spec["scenario"], {}, None, run.spec.get("set", {}))
        text = json.dumps(dict(cfg), sort_keys=True, default=str)
        entry = "sim.app.batch" if run.kind == "batch" else "sim.app.flights"
        key, modules = run_key(text, (entry, _controller_module(cfg["controller"])), here)
        cost = float(cfg["duration"]) * (1.0 if run.kind == "batch" else _IBVS_COST)
        group = (run.kind, float(cfg["duration"]), cfg["mode"], cfg["controller"], cfg["arm"],
                 str(cfg["controller_options"].get("differentiator", "")))  # fmt: skip
        return Prepared(run, dict(cfg), text, key, modules, cost, group)
    if run.kind == "nominal":
        name = run.spec["setup"]
        if name not in NOMINAL_SETUPS:
            raise KeyError(f"unknown nominal set-up {name!r}")
        args = dict(run.spec.get("args", {}))
        text = json.dumps({"setup": name, "args": args}, sort_keys=True)
        entries = ("sim.plants.rigid", *NOMINAL_SETUPS[name][1])
        key, modules = run_key(text, entries, (*here, setups.__name__))
        t_final = float(args.get("t_final", 30.0))
        return Prepared(run, {"setup": name, "args": args}, text, key, modules,
                        t_final * _NOMINAL_COST[name], ("nominal", run.id))  # fmt: skip
    raise ValueError(f"run {run.id}: unknown kind {run.kind!r}")


# ------------------------------------------------------------------ one unit of work
def _batch_data(case, cfg: dict) -> RunData:
    a = case.arrays
    keep = {k: a[k] for k in BATCH_ARRAYS if k in a}
    keep.update({k: v for k, v in a.items() if k.startswith("est_") and k not in _SKIP_EST})
    info = {"events": case.events, "scene": getattr(case.setup, "scene", {}) or {}}
    return RunData(keep, str(case.status), case.reason, float(case.t_end),
                   float(case.wall_time_s), cfg, _jsonable(info))  # fmt: skip


def _ibvs_data(flight, cfg: dict) -> RunData:
    a = flight.arrays
    keep = {k: a[k] for k in IBVS_ARRAYS if k in a}
    t = keep["t"]
    info = {"t_lost": flight.metrics.get("ibvs_t_lost"),
            "parameters": flight.summary.get("parameters", {})}  # fmt: skip
    return RunData(keep, str(flight.status), flight.reason, float(t[-1]) if len(t) else 0.0,
                   float(flight.wall_time_s), cfg, _jsonable(info))  # fmt: skip


def _jsonable(value):
    """value with NumPy scalars and arrays as plain Python (JSON), NaN as None."""
    text = json.dumps(value, default=lambda x: x.tolist() if hasattr(x, "tolist") else str(x))
    return json.loads(text, parse_constant=lambda _c: None)


def _nominal_data(prep_config: dict) -> RunData:
    fn = NOMINAL_SETUPS[prep_config["setup"]][0]
    started = time.perf_counter()
    out = fn(**prep_config["args"])
    status = str(out.pop("status"))
    t = out["t"]
    return RunData(out, status, "" if status == "completed" else status, float(t[-1]),
                   time.perf_counter() - started, prep_config)  # fmt: skip


def run_unit(items: list[tuple[str, str, dict]], cache_dir: str | None,
             progress: Callable[[float], None] | None = None) -> dict[str, RunData]:  # fmt: skip
    """Run one unit of work: [(key, kind, config)] of one kind (a batch group, one IBVS
    flight or one nominal set-up); store each finished run in the cache; return them."""
    cache = RunCache(cache_dir)
    out: dict[str, RunData] = {}
    kind = items[0][1]
    if kind == "batch":
        cfgs = [RunConfig.from_dict(c, "reproduce") for _, _, c in items]

        def sink(i, case):
            key, _, cfg = items[i]
            out[key] = data = _batch_data(case, cfg)
            cache.store(key, data, [])

        run_batch(cfgs, sink=sink, progress=progress)
        return out
    for key, kind_, cfg in items:
        if kind_ == "ibvs":
            flight = flight_for(RunConfig.from_dict(cfg, "reproduce")).fly(progress=False)
            data = _ibvs_data(flight, cfg)
        else:
            data = _nominal_data(cfg)
        out[key] = data
        cache.store(key, data, [])
        if progress is not None:
            progress(1.0)
    return out


def _worker(items, cache_dir, unit: int, messages) -> dict[str, RunData]:
    """A worker process's unit, reporting its progress as (unit, fraction) on ``messages``."""
    last = [0.0]

    def progress(fraction: float) -> None:
        now = time.perf_counter()
        if now - last[0] > 0.5:
            last[0] = now
            try:
                messages.put_nowait((unit, float(fraction)))
            except Exception:  # noqa: BLE001 - progress is best effort
                pass

    return run_unit(items, cache_dir, progress)


# ------------------------------------------------------------------ execute
class _Bar:
    """A tqdm bar in estimated vehicle-seconds, fed per unit (fractions may restart)."""

    def __init__(self, total: float, enabled: bool, n_runs: int):
        self.bar = None
        self.done: dict[int, float] = {}
        self.costs: dict[int, float] = {}
        if enabled and total > 0:
            from tqdm import tqdm

            self.bar = tqdm(total=round(total, 1), unit="vs", file=sys.stderr, mininterval=1.0,
                            desc=f"reproduce: {n_runs} run(s)",
                            bar_format="{desc} {percentage:3.0f}%|{bar}| [{elapsed}<{remaining}]")

    def set(self, unit: int, fraction: float) -> None:
        if self.bar is None:
            return
        self.done[unit] = max(self.done.get(unit, 0.0), min(1.0, float(fraction)))
        value = round(sum(f * self.costs.get(u, 0.0) for u, f in self.done.items()), 1)
        self.bar.update(value - self.bar.n)  # honours tqdm's mininterval

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _units(missing: list[Prepared]) -> list[list[Prepared]]:
    groups: dict[tuple, list[Prepared]] = {}
    for p in missing:
        groups.setdefault(p.group if p.run.kind == "batch" else (p.key,), []).append(p)
    return sorted(groups.values(), key=lambda u: -sum(p.cost for p in u))  # largest first


def execute(prepared: list[Prepared], cache: RunCache, *, jobs: int = 1, progress: bool = True,
            log: Callable[[str], None] | None = None) -> dict[str, RunData]:  # fmt: skip
    """RunData per run id: from the cache, else run (module docstring)."""
    say = log or (lambda _m: None)
    by_key: dict[str, RunData] = {}
    for p in prepared:
        if p.key not in by_key and (hit := cache.load(p.key)) is not None:
            by_key[p.key] = hit
    seen: set[str] = set()
    missing = []
    for p in prepared:
        if p.key not in by_key and p.key not in seen:
            seen.add(p.key)
            missing.append(p)
    n_hit = len({p.key for p in prepared}) - len(missing)
    say(f"{len(missing)} run(s) to simulate, {n_hit} from the cache"
        + (f" ({cache.folder})" if cache.folder else ""))
    units = _units(missing)
    bar = _Bar(sum(p.cost for p in missing), progress and bool(missing), len(missing))
    for i, unit in enumerate(units):
        bar.costs[i] = sum(p.cost for p in unit)
    folder = None if cache.folder is None else str(cache.folder)
    payload = [[(p.key, p.run.kind, p.config) for p in unit] for unit in units]
    try:
        if jobs <= 1 or len(units) <= 1:
            for i, items in enumerate(payload):
                by_key.update(run_unit(items, folder, lambda f, i=i: bar.set(i, f)))
                bar.set(i, 1.0)
        else:
            _in_pool(payload, folder, jobs, bar, by_key)
    finally:
        bar.close()
    return {p.run.id: by_key[p.key] for p in prepared if p.key in by_key}


def _in_pool(payload, folder, jobs: int, bar: _Bar, by_key: dict) -> None:
    """The units in ``jobs`` spawned processes, largest first, at most ``jobs`` at a time."""
    ctx = get_context("spawn")
    with Manager() as manager, ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
        messages = manager.Queue()
        todo = list(enumerate(payload))
        running: dict = {}
        while todo or running:
            while todo and len(running) < jobs:
                i, items = todo.pop(0)
                running[pool.submit(_worker, items, folder, i, messages)] = i
            done, _ = wait(list(running), timeout=0.5, return_when=FIRST_COMPLETED)
            while True:
                try:
                    unit, fraction = messages.get_nowait()
                except (queue.Empty, EOFError, OSError):
                    break
                bar.set(unit, fraction)
            for fut in done:
                i = running.pop(fut)
                by_key.update(fut.result())
                bar.set(i, 1.0)


def default_jobs() -> int:
    """Worker processes: the cores, at most 2 (the runs of one chapter rarely fill more)."""
    return max(1, min(2, os.cpu_count() or 1))


def interrupted(data: dict[str, RunData]) -> list[str]:
    """Ids of runs that ended interrupted (a signal): they are not cached."""
    return [k for k, d in data.items() if d.status == RunStatus.INTERRUPTED]


def finite_or_nan(x) -> float:
    """``float(x)`` if finite, else NaN (for JSON)."""
    try:
        v = float(x)
    except (TypeError, ValueError):
        return math.nan
    return v if math.isfinite(v) else math.nan
