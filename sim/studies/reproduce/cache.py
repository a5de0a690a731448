"""The cache of finished runs: keyed by the resolved config and the source of what it runs.

A run's key is the SHA-256 of its resolved config (TOML, or JSON for a nominal set-up),
the sources of the project modules the run executes, and the data files of
``uam_pin.paths.URDF_DIR``. The modules are the static import closure
(:func:`module_closure`, imports inside functions included) of the run's entry modules
within the project's packages ``uam_pin``, ``controllers`` and ``sim``: for a
state-feedback run ``sim.app.batch`` and its controller's module, for an IBVS run
``sim.app.flights``, for a nominal run ``sim.plants.rigid``, its controller's module and
the set-ups. Editing the docs, a test or another controller leaves the key unchanged;
editing anything the run imports changes it.

An entry is one ``<key>.npz`` (compressed) with the arrays the report reads and a JSON
``__meta__`` (status, reason, end time, wall time, the resolved config, the modules),
written atomically (``sim.io.run_folder.write_atomic``). Only finished runs are stored
(completed, diverged, target lost): an interrupted run is run again next time.
"""

from __future__ import annotations

import ast
import hashlib
import json
import os
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np

from sim.io.run_folder import write_atomic
from uam_pin.paths import URDF_DIR

__all__ = ["RunData", "RunCache", "SOURCE_ROOT", "module_closure", "source_digest", "run_key",
           "forget_digests", "default_cache_dir"]  # fmt: skip

_PACKAGES = ("uam_pin", "controllers", "sim")
#: The folder that holds the packages whose sources the keys read.
SOURCE_ROOT = Path(__file__).resolve().parents[3]


@dataclass
class RunData:
    """One finished run as the report reads it.

    Attributes:
        arrays: the kept time series (``t`` first; names as result.npz).
        status: ``completed``, ``diverged``, ``target_lost`` (or ``interrupted``, never cached).
        reason: why it ended early (empty when completed).
        t_end: simulated time at the end [s]; wall_time_s: of the chunk it ran in [s].
        config: the resolved config (or the set-up of a nominal run).
        info: further facts of the run: payload scene and events, IBVS t_lost, b_h, b_l.
        cached: read from the cache (not run now).
    """

    arrays: dict[str, np.ndarray]
    status: str
    reason: str = ""
    t_end: float = 0.0
    wall_time_s: float = 0.0
    config: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)  # the scene, events, IBVS parameters (JSON)
    cached: bool = False

    @property
    def finished(self) -> bool:
        return self.status != "interrupted"


def _module_file(name: str) -> Path | None:
    """The source file of project module ``name`` (None if it is not one)."""
    if name.split(".")[0] not in _PACKAGES:
        return None
    base = SOURCE_ROOT.joinpath(*name.split("."))
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


@cache
def _imports_of(name: str) -> tuple[str, ...]:
    """Project modules imported anywhere in module ``name`` (static, relative imports resolved)."""
    path = _module_file(name)
    if path is None:
        return ()
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1])
                mod = f"{base}.{node.module}" if node.module else base
            else:
                mod = node.module or ""
            found.add(mod)
            found.update(f"{mod}.{a.name}" for a in node.names)  # names may be submodules
    out = set()
    for mod in found:
        parts = mod.split(".")
        for i in range(1, len(parts) + 1):  # a module imports its packages' __init__ too
            if _module_file(".".join(parts[:i])) is not None:
                out.add(".".join(parts[:i]))
    return tuple(sorted(out))


def module_closure(entries) -> list[str]:
    """Every project module that the modules ``entries`` import, transitively (sorted)."""
    seen: set[str] = set()
    todo = [e for e in entries if _module_file(e) is not None]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        todo.extend(m for m in _imports_of(name) if m not in seen)
    return sorted(seen)


@cache
def _file_digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@cache
def _data_digest() -> str:
    digest = hashlib.sha256()
    if URDF_DIR.is_dir():
        for path in sorted(p for p in URDF_DIR.rglob("*") if p.is_file()):
            digest.update(path.relative_to(URDF_DIR).as_posix().encode())
            digest.update(_file_digest(path).encode())
    return digest.hexdigest()


def forget_digests() -> None:
    """Drop the memoised imports and file digests (the sources changed on disk)."""
    _imports_of.cache_clear()
    _file_digest.cache_clear()


def source_digest(entries, files=()) -> tuple[str, list[str]]:
    """(hash, modules): the sources of the closure of ``entries``, of the modules ``files``
    (their imports not followed) and the URDF data."""
    modules = sorted(set(module_closure(entries)) | {f for f in files if _module_file(f)})
    digest = hashlib.sha256(_data_digest().encode())
    for name in modules:
        digest.update(name.encode())
        digest.update(_file_digest(_module_file(name)).encode())
    return digest.hexdigest(), modules


def run_key(config_text: str, entries, files=()) -> tuple[str, list[str]]:
    """(key, modules) of a run: its resolved config text and the sources it executes."""
    src, modules = source_digest(tuple(entries), tuple(files))
    return hashlib.sha256(f"{src}\n{config_text}".encode()).hexdigest()[:24], modules


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/uam-pin/reproduce`` (default ``~/.cache/uam-pin/reproduce``)."""
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "uam-pin" / "reproduce"


class RunCache:
    """Finished runs on disk, one ``<key>.npz`` each (module docstring); ``None``: no cache."""

    def __init__(self, folder: Path | None):
        self.folder = None if folder is None else Path(folder)

    def path(self, key: str) -> Path | None:
        return None if self.folder is None else self.folder / f"{key}.npz"

    def load(self, key: str) -> RunData | None:
        path = self.path(key)
        if path is None or not path.is_file():
            return None
        try:
            with np.load(path, allow_pickle=False) as npz:
                meta = json.loads(str(npz["__meta__"]))
                arrays = {k: npz[k] for k in npz.files if k != "__meta__"}
        except (OSError, ValueError, KeyError):  # a damaged entry is run again
            return None
        return RunData(arrays, meta["status"], meta.get("reason", ""), meta.get("t_end", 0.0),
                       meta.get("wall_time_s", 0.0), meta.get("config", {}),
                       meta.get("info", {}), cached=True)  # fmt: skip

    def store(self, key: str, data: RunData, modules: list[str]) -> None:
        path = self.path(key)
        if path is None or not data.finished:
            return
        meta = {"status": str(data.status), "reason": data.reason, "t_end": float(data.t_end),
                "wall_time_s": float(data.wall_time_s), "config": data.config,
                "info": data.info, "modules": modules}  # fmt: skip
        payload = {k: np.asarray(v) for k, v in data.arrays.items()}
        payload["__meta__"] = np.array(json.dumps(meta, default=str))
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(path, lambda fh: np.savez_compressed(fh, **payload))
