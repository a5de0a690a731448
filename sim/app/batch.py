"""``run_batch(configs) -> BatchResult``: many runs, stepped in lockstep where they can be.

Each ``RunConfig`` is built into one vehicle (``sim.scenarios.build``). Configs that
cannot step in lockstep go into separate sub-batches, each one run of the loop
(``sim.plants.uam.run_cases``). The keys that split a batch:

- the time grid: ``dt``, ``control_dt``, ``output_rate``, ``duration``;
- the execution: ``mode`` (sampled | continuous), ``integrator`` (rk4 | euler);
- the controller: its name (and, for compiled laws, ``batch_key()``: the kernels and
  the sizes of its state and parameters);
- the model structure: nq and nv (the arm), the number of rotors (the vehicle).

Everything else varies freely inside a sub-batch: gains and controller options,
initial states, references, disturbances, seeds, payloads, motor lag, divergence
bounds, even the arm (same nq) or the vehicle (same rotor count), which go into
different model groups of the plant.

Memory: a sub-batch records (n_out, K, width) float64, 0.7-1.1 kB per vehicle and
sample (a 90 s run at 200 Hz: 13-20 MB). It is cut into chunks of at most
``max_record_bytes`` (default 2 GB) of recording, run one after another. With
``sink``, every finished case is handed to ``sink(index, case)`` and not kept, so a
batch of any size stays within one chunk's recording plus one case; without it the
``BatchResult`` holds every case's arrays.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from controllers.base import KernelController
from sim.core.recorder import Recorder
from sim.core.status import RunStatus
from sim.plants.uam import CaseResult, UamCase, result_fields, run_cases
from sim.scenarios.build import build, timing_of

__all__ = ["BatchResult", "run_batch", "build_case", "split_key", "MAX_RECORD_BYTES"]

#: Default bound on the recording of one chunk [bytes].
MAX_RECORD_BYTES = 2_000_000_000


@dataclass
class BatchResult:
    """The cases of ``run_batch``, in the order of the configs (None if sent to a sink)."""

    cases: list[CaseResult | None]
    wall_time_s: float
    sub_batches: list[list[int]] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.cases)

    def __getitem__(self, i: int) -> CaseResult | None:
        return self.cases[i]

    @property
    def status(self) -> list[RunStatus | None]:
        return [None if c is None else c.status for c in self.cases]


def build_case(cfg) -> UamCase:
    """The vehicle of one RunConfig (all validation happens here; ``sim.scenarios.build``)."""
    return build(cfg).case


def split_key(cfg, case: UamCase) -> tuple:
    """Configs with equal keys can step in lockstep (module docstring)."""
    ctl = case.controller
    law = ctl.batch_key() if isinstance(ctl, KernelController) else type(ctl).__name__
    return (
        float(cfg["dt"]), float(cfg["control_dt"]), float(cfg["output_rate"]),
        float(cfg["duration"]), cfg["mode"], cfg["integrator"], cfg["controller"], law,
        case.uam.model.nq, case.uam.model.nv, case.mixer.B.shape[1],
        len(np.asarray(ctl.x0())),
    )  # fmt: skip


def record_bytes(cases: list[UamCase], timing, truth: bool) -> int:
    """The recording of one vehicle of these cases over ``timing`` [bytes] (at most)."""
    c = cases[0]
    fields = result_fields(
        c.uam.model.nq, c.uam.model.nv, c.mixer.B.shape[1], len(np.asarray(c.controller.x0())),
        truth=truth, ee=True, payload=any(x.payload is not None for x in cases),
    )  # fmt: skip
    return timing.n_out * Recorder.bytes_per_sample(fields)


def run_batch(
    configs,
    *,
    record_truth: bool = True,
    n_threads: int = 1,
    max_record_bytes: int = MAX_RECORD_BYTES,
    sink: Callable[[int, CaseResult], None] | None = None,
    progress=None,
    live=None,
    cases: list[UamCase] | None = None,
) -> BatchResult:
    """Run RunConfigs as batches of lockstep vehicles (module docstring).

    Args:
        configs: a list of ``sim.scenarios.config.RunConfig``.
        record_truth: record truth_m, truth_J, truth_d_f, truth_d_tau and lyapunov
            (an oracle controller gets its truth either way).
        n_threads: threads of Pinocchio's ABA/RNEA pools.
        max_record_bytes: recording memory of one chunk.
        sink: optional callable(index, CaseResult) for each finished case, which is
            then not kept in the result.
        progress, live: as ``sim.core.loop.run_loop`` (for single-case runs).
        cases: the configs' vehicles if already built (``build_case``), else built here.

    Raises:
        ConfigError and the other UamError subclasses for bad configs, before any run.
    """
    started = time.perf_counter()
    cases = [build_case(cfg) for cfg in configs] if cases is None else list(cases)
    groups: dict[tuple, list[int]] = {}
    for i, (cfg, case) in enumerate(zip(configs, cases, strict=True)):
        groups.setdefault(split_key(cfg, case), []).append(i)
    out: list[CaseResult | None] = [None] * len(cases)
    for idx in groups.values():
        cfg0 = configs[idx[0]]
        timing = timing_of(cfg0)
        per_vehicle = max(1, record_bytes([cases[i] for i in idx], timing, record_truth))
        chunk = max(1, int(max_record_bytes // per_vehicle))
        for a in range(0, len(idx), chunk):
            part = idx[a : a + chunk]

            def take(j, case, part=part):
                case.index = part[j]
                if sink is not None:
                    sink(part[j], case)
                else:
                    out[part[j]] = case

            run_cases(
                [cases[i] for i in part], timing, mode=cfg0["mode"],
                integrator=cfg0["integrator"], control_dt=float(cfg0["control_dt"]),
                record_truth=record_truth, n_threads=n_threads, progress=progress, live=live,
                sink=take,
            )  # fmt: skip
    return BatchResult(out, time.perf_counter() - started, list(groups.values()))
