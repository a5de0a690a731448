"""The run folder (DESIGN.md § Results on disk): write atomically, read back.

Layout: ``result.npz`` (time series), ``config.toml`` (fully resolved, re-runnable),
``plots/*.png``, ``replay.html`` and, written last, ``summary.json`` (metrics,
manifest, status). Every file is written under a temporary name and renamed, so
a folder holds either a complete file or none; a folder without ``summary.json``
is not a finished run.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import tomllib
from importlib import metadata
from pathlib import Path

import numpy as np

from uam_pin.errors import ConfigError, UamError

__all__ = [
    "RunFolderError",
    "prepare_out_dir",
    "write_atomic",
    "write_npz",
    "write_summary",
    "manifest",
    "load_run",
    "is_run_dir",
]


class RunFolderError(UamError, ValueError):
    """A folder is not a uam run folder, or cannot be written."""


def prepare_out_dir(out: Path) -> Path:
    """Create ``out`` and check that it is writable (before any simulation).

    Raises:
        ConfigError: the folder cannot be created or written.
    """
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-probe"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise ConfigError(f"--out: cannot write to {out} ({exc.strerror or exc})") from exc
    return out


def write_atomic(path: Path, data: bytes | str) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    mode = "wb" if isinstance(data, bytes) else "w"
    with open(tmp, mode) as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def write_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Save arrays, zip-deflated with sorted keys: the same arrays give the same bytes
    (numpy writes fixed zip timestamps and zlib is deterministic)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp.npz")
    np.savez_compressed(tmp, **{k: arrays[k] for k in sorted(arrays)})
    os.replace(tmp, path)


def _git_commit() -> str | None:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            cwd=Path(__file__).resolve().parent,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


def manifest(config_toml: str, urdf_text: str, seed: int) -> dict:
    """Versions, hashes and the git commit that produced a run."""
    versions = {}
    for dist in ("uam-pin", "pin", "numpy", "scipy", "yourdfpy", "meshcat", "matplotlib"):
        try:
            versions[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            versions[dist] = None
    return {
        "versions": versions,
        "seed": seed,
        "config_sha256": hashlib.sha256(config_toml.encode()).hexdigest(),
        "urdf_sha256": hashlib.sha256(urdf_text.encode()).hexdigest(),
        "git_commit": _git_commit(),
    }


def write_summary(path: Path, summary: dict) -> None:
    """Write summary.json (NaN written as null so that any JSON reader can read it)."""
    write_atomic(Path(path), json.dumps(_jsonable(summary), indent=2, sort_keys=True) + "\n")


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    return value


def is_run_dir(path: Path) -> bool:
    """True if ``path`` holds a finished run (summary.json, result.npz, config.toml)."""
    path = Path(path)
    return all((path / name).is_file() for name in ("summary.json", "result.npz", "config.toml"))


def load_run(path: str | Path, *, with_uam: bool = True):
    """Read a run folder: (uam or None, arrays, summary, config).

    Raises:
        RunFolderError: ``path`` is not a run folder (names what is missing).
    """
    path = Path(path)
    if not path.is_dir():
        raise RunFolderError(f"{path}: not a folder; give the folder a `uam run` wrote")
    missing = [n for n in ("summary.json", "result.npz", "config.toml") if not (path / n).is_file()]
    if missing:
        raise RunFolderError(
            f"{path}: not a uam run folder (missing {', '.join(missing)}); "
            "give the folder a `uam run` wrote"
        )
    summary = json.loads((path / "summary.json").read_text())
    with open(path / "config.toml", "rb") as fh:
        config = tomllib.load(fh)
    with np.load(path / "result.npz") as npz:
        arrays = {k: npz[k] for k in npz.files}
    uam = None
    if with_uam:
        from uam_pin import UAM

        arm = config.get("arm", "thesis")
        uam = UAM.load(
            vehicle=config.get("vehicle", "thesis"),
            arm=None if str(arm).lower() == "none" else arm,
            mount=config.get("mount") or None,
            check_thrust=False,
        )
    return uam, arrays, summary, config
