"""The run folder (DESIGN.md § Results on disk): write atomically, read back.

Layout: ``config.toml`` (fully resolved, re-runnable), ``result.npz`` (time series),
``summary.json`` (metrics, manifest, status, ``schema_version``), ``plots/*.png`` and
``replay.html``. The order is config.toml, result.npz, summary.json with
``outputs_pending`` (the plots and the replay asked for), the plots and the replay,
then summary.json again without the pending list (``sim.app.run``). Every file is
written by :func:`write_atomic`, under a temporary name and renamed, so a folder
holds either a complete file or none; a folder with a summary.json is a valid run,
and ``outputs_pending`` says what it lacks.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import tomllib
import zipfile
from collections.abc import Callable
from functools import cache
from importlib import metadata
from pathlib import Path
from typing import BinaryIO

import numpy as np

from uam_pin import UAM
from uam_pin.errors import ConfigError, OutputError, RunFolderError

__all__ = [
    "SCHEMA_VERSION",
    "prepare_out_dir",
    "RUN_FILES",
    "is_run_folder",
    "RunSlot",
    "open_run_slot",
    "write_atomic",
    "check_writable_file",
    "write_npz",
    "write_summary",
    "manifest",
    "file_hashes",
    "load_run",
]

#: Version of the summary.json layout (its ``schema_version``). 1: the first versioned
#: layout, with ``outputs_pending`` while plots or the replay are still being written.
SCHEMA_VERSION = 1


def prepare_out_dir(out: Path) -> Path:
    """Create ``out`` and check that it is writable (before any simulation).

    Raises:
        ConfigError: the folder cannot be created or written.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out: {out} is a file, not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-probe"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise ConfigError(f"--out: cannot write to {out} ({exc.strerror or exc})") from exc
    return out


#: The files whose presence makes a folder a run folder (a finished, interrupted or
#: half-written one).
RUN_FILES = ("summary.json", "config.toml", "result.npz")


def is_run_folder(path: str | Path) -> bool:
    """True if ``path`` is a folder that holds any of :data:`RUN_FILES`."""
    path = Path(path)
    return path.is_dir() and any((path / name).is_file() for name in RUN_FILES)


class RunSlot:
    """Where a run writes (``work``) and the folder it ends up in (``final``).

    A new or empty folder is written in place. An old run is not overwritten file by
    file (its plots and replay.html would stay beside the new results): the new run
    is written into a hidden sibling, which :meth:`commit` swaps in for the old one;
    :meth:`abandon` removes it and leaves the old run as it was.
    """

    def __init__(self, final: Path, work: Path):
        self.final, self.work = final, work

    @property
    def replaces(self) -> bool:
        """True when an old run is being replaced."""
        return self.work != self.final

    def commit(self) -> Path:
        """Put the finished folder in place (the old run is deleted); returns it."""
        if self.replaces:
            old = self.final.with_name(f".{self.final.name}.old-{os.getpid()}")
            os.replace(self.final, old)
            os.replace(self.work, self.final)
            shutil.rmtree(old, ignore_errors=True)
            self.work = self.final
        return self.final

    def abandon(self) -> None:
        """Remove a half-written replacement (the old run stays)."""
        if self.replaces:
            shutil.rmtree(self.work, ignore_errors=True)


def open_run_slot(out: str | Path, *, force: bool = False) -> RunSlot:
    """The :class:`RunSlot` of run folder ``out``, checked before any simulation.

    Raises:
        ConfigError: ``out`` is a file, or a folder with other files than a run's and
            no ``force``, or it cannot be written.
    """
    out = Path(out)
    if is_run_folder(out):
        work = out.with_name(f".{out.name}.new-{os.getpid()}")
        shutil.rmtree(work, ignore_errors=True)
        return RunSlot(out, prepare_out_dir(work))
    if out.is_dir() and any(out.iterdir()) and not force:
        names = sorted(p.name for p in out.iterdir())
        shown = ", ".join(names[:5]) + (", ..." if len(names) > 5 else "")
        raise ConfigError(
            f"--out: {out} exists and is not a run folder (it holds {shown}); choose a new "
            "folder, or --force to write the run into it anyway"
        )
    return RunSlot(out, prepare_out_dir(out))


def write_atomic(path: str | Path, data: bytes | str | Callable[[BinaryIO], None]) -> Path:
    """Write a file whole or not at all: a temporary file beside it, fsync, then a rename.

    The one writer of every output (run folders, comparison and sweep tables, plots,
    replay.html, bench.json, a composed URDF).

    Args:
        path: the file to (re)place.
        data: bytes, text (UTF-8), or a function that writes into the open binary
            file it is given (``np.savez_compressed``, ``Figure.savefig``).

    Returns:
        ``path``. A failure leaves the previous file, if any, and no temporary file.

    Raises:
        OutputError: ``path`` is a folder, or cannot be written (names it and why).
    """
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{path}: is a folder, not a file; give the path of a file")
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        with open(tmp, "wb") as fh:
            if callable(data):
                data(fh)
            else:
                fh.write(data.encode("utf-8") if isinstance(data, str) else data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        _unlink_quietly(tmp)
        raise OutputError(f"{path}: cannot write it ({exc.strerror or exc})") from exc
    except BaseException:
        _unlink_quietly(tmp)
        raise
    return path


def check_writable_file(path: str | Path) -> Path:
    """Check, before a long computation, that :func:`write_atomic` can write ``path``:
    not a folder (nor a name ending in '/', which names one), and its folder takes a
    new file (probed with the temporary name that write_atomic uses, removed again).

    Raises:
        OutputError: as :func:`write_atomic` would, naming the path and why.
    """
    if str(path).endswith(("/", os.sep)):
        raise OutputError(f"{path}: names a folder, not a file; give the path of a file")
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{path}: is a folder, not a file; give the path of a file")
    probe = path.with_name(f".{path.name}.tmp")
    try:
        with open(probe, "wb"):
            pass
    except OSError as exc:
        raise OutputError(f"{path}: cannot write it ({exc.strerror or exc})") from exc
    finally:
        _unlink_quietly(probe)
    return path


def _unlink_quietly(path: Path) -> None:
    try:
        path.unlink(missing_ok=True)
    except OSError:
        pass


def write_npz(path: Path, arrays: dict[str, np.ndarray]) -> Path:
    """Save arrays, zip-deflated with sorted keys: the same arrays give the same bytes
    (numpy writes fixed zip timestamps and zlib is deterministic)."""
    ordered = {k: arrays[k] for k in sorted(arrays)}
    return write_atomic(path, lambda fh: np.savez_compressed(fh, **ordered))


def _git_commit() -> str | None:
    """The commit of the source tree this package runs from; None for an installed copy.

    Only a checkout whose top level holds ``sim/`` itself counts: a wheel installed in a
    venv that lives inside some other git repository must not record that one's commit.
    """
    tree = Path(__file__).resolve().parents[2]  # sim/io/run_folder.py -> the tree
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--show-toplevel", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            cwd=tree,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    lines = out.stdout.split()
    if out.returncode != 0 or len(lines) != 2 or Path(lines[0]).resolve() != tree:
        return None
    return lines[1]


def file_hashes(files: dict[str, str | Path | None]) -> dict[str, dict]:
    """``{role: {"path", "sha256"}}`` of the source files a run was built from (the
    vehicle and arm URDFs, the rotor sidecar); roles whose file is None are left out."""
    out = {}
    for role, path in files.items():
        if path is None:
            continue
        path = Path(path)
        try:
            digest = hashlib.sha256(path.read_bytes()).hexdigest()
        except OSError:
            digest = None
        out[role] = {"path": str(path), "sha256": digest}
    return out


@cache
def _provenance() -> tuple[tuple[tuple[str, str | None], ...], str | None]:
    """The package versions and the git commit of this process, looked up once: the code a
    process runs is what it imported at start. A batch writes one manifest a case, and the
    lookups (7 ``importlib.metadata`` parses and a ``git`` subprocess) cost ~12 ms of CPU and
    ~30 ms of wall time each time, ~2 % of a 30 s figure-8 case in a batch (docs/sweeps.md)."""
    versions = []
    for dist in ("uam-pin", "pin", "numpy", "scipy", "yourdfpy", "meshcat", "matplotlib"):
        try:
            versions.append((dist, metadata.version(dist)))
        except metadata.PackageNotFoundError:
            versions.append((dist, None))
    return tuple(versions), _git_commit()


def manifest(config_toml: str, urdf_text: str, seed: int, sources=None) -> dict:
    """Versions, hashes and the git commit that produced a run.

    Args:
        sources: optional ``{role: path}`` of the source files (:func:`file_hashes`),
            recorded as ``source_files`` so that a rerun can say which file changed.
    """
    versions, commit = _provenance()
    return {
        "versions": dict(versions),
        "seed": seed,
        "config_sha256": hashlib.sha256(config_toml.encode()).hexdigest(),
        "urdf_sha256": hashlib.sha256(urdf_text.encode()).hexdigest(),
        "source_files": file_hashes(sources or {}),
        "git_commit": commit,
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


def _load_arrays(path: Path) -> dict[str, np.ndarray]:
    with np.load(path) as npz:
        return {k: npz[k] for k in npz.files}


def _read(path: Path, reader, kind: str):
    """``reader(path)``; a truncated or corrupt file is a RunFolderError naming it."""
    try:
        return reader(path)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, UnicodeDecodeError) as exc:
        raise RunFolderError(
            f"{path}: cannot be read as {kind} ({type(exc).__name__}: {exc}); the file is "
            "truncated or corrupt"
        ) from exc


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
    summary = _read(path / "summary.json", lambda p: json.loads(p.read_text()), "JSON")
    if not isinstance(summary, dict):
        raise RunFolderError(f"{path / 'summary.json'}: not a run summary (a JSON object)")
    config = _read(path / "config.toml", lambda p: tomllib.loads(p.read_text()), "TOML")
    arrays = _read(path / "result.npz", _load_arrays, "a NumPy .npz archive")
    uam = None
    if with_uam:
        arm = config.get("arm", "thesis")
        uam = UAM.load(
            vehicle=config.get("vehicle", "thesis"),
            arm=None if str(arm).lower() == "none" else arm,
            mount=config.get("mount") or None,
            check_thrust=False,
        )
    return uam, arrays, summary, config
