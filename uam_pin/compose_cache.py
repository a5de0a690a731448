"""An on-disk cache of composed URDFs, so a warm ``UAM.load`` never imports yourdfpy.

Composing a vehicle and an arm (``uam_pin.compose.compose``) needs yourdfpy, whose
import (trimesh, scipy.spatial, networkx) costs ~2.4 s, longer than a short run.
The result is a pure function of the input files and options, so it is stored as
JSON under ``$UAM_CACHE_DIR`` (default ``$XDG_CACHE_HOME/uam-pin`` or
``~/.cache/uam-pin``), keyed by a SHA-256 of: the vehicle and arm URDF bytes, the
arm spec, the mount, the mesh search path, and the source of ``compose.py`` and
``validate.py`` (a code change invalidates every entry). An entry is used only if
every absolute mesh path it names still exists; otherwise, or if the cache cannot
be read or written, the URDFs are composed again. Only URDFs that ship with the
project or with example-robot-data are cached (user files and test fixtures are
composed every time). ``UAM_NO_CACHE=1`` disables it.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import warnings
from dataclasses import asdict, fields
from pathlib import Path

__all__ = ["compose_cached", "cache_dir", "cache_key"]

_VERSION = "2"  # 2: ComposedUrdf.unlimited_joints
_HERE = Path(__file__).resolve().parent
_MESH_RE = re.compile(r'filename="([^"]+)"')


def cache_dir() -> Path:
    """Where composed URDFs are cached."""
    if os.environ.get("UAM_CACHE_DIR"):
        return Path(os.environ["UAM_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "uam-pin"


def _arm_fields(arm) -> dict | None:
    if arm is None:
        return None
    out = {f.name: getattr(arm, f.name) for f in fields(arm)}
    out["path"] = str(out["path"])
    out["mass_overrides"] = sorted((k, float(v)) for k, v in out["mass_overrides"].items())
    return out


def cache_key(vehicle_path: Path, arm, mount_xyz, mount_rpy, package_dirs) -> str:
    """SHA-256 (hex) of everything the composition depends on."""
    h = hashlib.sha256()
    h.update(_VERSION.encode())
    for src in (_HERE / "compose.py", _HERE / "validate.py"):
        h.update(src.read_bytes())
    h.update(Path(vehicle_path).read_bytes())
    if arm is not None:
        h.update(Path(arm.path).read_bytes())
    meta = {
        "vehicle": str(Path(vehicle_path).resolve()),
        "arm": _arm_fields(arm),
        "mount_xyz": None if mount_xyz is None else [float(x) for x in mount_xyz],
        "mount_rpy": None if mount_rpy is None else [float(x) for x in mount_rpy],
        "package_dirs": list(package_dirs),
    }
    h.update(json.dumps(meta, sort_keys=True, default=str).encode())
    return h.hexdigest()


def _cacheable(path, package_dirs) -> bool:
    """True for URDFs under the project's ``urdf/`` or the mesh search path."""
    from uam_pin.paths import URDF_DIR

    resolved = Path(path).resolve()
    roots = [URDF_DIR.resolve(), *(Path(d).resolve() for d in package_dirs)]
    return any(resolved.is_relative_to(root) for root in roots)


def _meshes_exist(text: str) -> bool:
    for name in _MESH_RE.findall(text):
        if name.startswith("/") and not Path(name).exists():
            return False
    return True


def compose_cached(vehicle_path: Path, arm, mount_xyz=None, mount_rpy=None):
    """``uam_pin.compose.compose`` with the on-disk cache of the module docstring."""
    from uam_pin.paths import example_robot_data_share

    share = example_robot_data_share()
    package_dirs = (str(share),) if share is not None else ()
    use_cache = os.environ.get("UAM_NO_CACHE", "") not in ("1", "true", "yes")
    use_cache = use_cache and _cacheable(vehicle_path, package_dirs)
    use_cache = use_cache and (arm is None or _cacheable(arm.path, package_dirs))
    if not use_cache:
        from uam_pin.compose import compose

        return compose(vehicle_path, arm, mount_xyz, mount_rpy)
    path = None
    try:
        key = cache_key(vehicle_path, arm, mount_xyz, mount_rpy, package_dirs)
        path = cache_dir() / f"composed-{key}.json"
        data = json.loads(path.read_text())
        if _meshes_exist(data["text"]):
            return _from_json(data)
    except (OSError, ValueError, KeyError, TypeError):
        pass  # no entry (or unreadable): compose below
    from uam_pin.compose import compose

    composed = compose(vehicle_path, arm, mount_xyz, mount_rpy)
    if path is not None:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
            tmp.write_text(json.dumps(asdict(composed)))
            tmp.replace(path)
        except OSError:
            pass  # a read-only cache only costs time
    return composed


def _from_json(data: dict):
    from uam_pin.compose import ComposedUrdf
    from uam_pin.errors import UamWarning

    composed = ComposedUrdf(
        text=data["text"],
        root_link=data["root_link"],
        arm_root=data["arm_root"],
        ee_frame=data["ee_frame"],
        package_dirs=tuple(data["package_dirs"]),
        missing_meshes=tuple(data["missing_meshes"]),
        vehicle_mass=float(data["vehicle_mass"]),
        unlimited_joints=tuple((str(n), str(r)) for n, r in data["unlimited_joints"]),
    )
    if composed.missing_meshes:  # the same warning as a fresh composition
        warnings.warn(
            "missing meshes, replaced by primitives in views (dynamics unaffected):\n  "
            + "\n  ".join(composed.missing_meshes),
            UamWarning,
            stacklevel=4,
        )
    return composed
