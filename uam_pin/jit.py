"""``njit``: numba's ahead-of-use compiler with an on-disk cache, or the plain function.

Hot numerical kernels (control laws, small-matrix algebra) are written once, as
plain Python on scalars, tuples and NumPy arrays, and decorated with
``@njit(cache=True)``. With numba installed they are compiled on first use and
cached on disk; without numba, or with the environment variable ``UAM_NO_JIT=1``,
the very same function runs in Python (the kernel rules of DESIGN.md make both
give the same bits). There is no second implementation.

The cache is keyed by the source of every module of the project that has
kernels. Numba checks only the timestamp of the file that defines a function, so
a kernel whose helper in another file changed would silently keep the old
compiled helper. Here the cache lives in ``<base>/<hash>``, where ``<hash>``
covers all kernel sources and numba's version: any edit compiles afresh. The
base is ``$NUMBA_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/uam-pin/numba`` (by
default ``~/.cache/uam-pin/numba``); older hash folders beyond the newest few
are removed.
"""

from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

__all__ = ["njit", "JIT_ENABLED", "kernel_cache_dir", "kernel_source_hash", "bound"]

JIT_ENABLED = os.environ.get("UAM_NO_JIT", "") not in ("1", "true", "yes")

#: The packages whose modules may hold kernels (siblings of this package's folder).
_PACKAGES = ("uam_pin", "controllers", "sim")
#: How many cache folders of earlier sources to keep.
_KEEP = 8

if JIT_ENABLED:
    try:
        import numba
        from numba import njit as _numba_njit
    except ImportError:  # numba is optional
        JIT_ENABLED = False


def kernel_source_hash(root: Path | None = None, version: str = "") -> str:
    """A hash of every project module under ``root`` that holds kernels (mentions njit)."""
    root = Path(__file__).resolve().parent.parent if root is None else Path(root)
    digest = hashlib.sha256(version.encode())
    for package in _PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            data = path.read_bytes()
            if b"njit" in data:
                digest.update(path.relative_to(root).as_posix().encode())
                digest.update(data)
    return digest.hexdigest()[:16]


def kernel_cache_dir() -> Path | None:
    """The folder of the compiled kernels of these sources (None without numba)."""
    if not JIT_ENABLED:
        return None
    base = os.environ.get("NUMBA_CACHE_DIR")
    if base:
        base = Path(base)
    else:
        xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        base = Path(xdg) / "uam-pin" / "numba"
    return base / kernel_source_hash(version=numba.__version__)


def _use_cache_dir() -> None:
    path = kernel_cache_dir()
    try:
        path.mkdir(parents=True, exist_ok=True)
        os.utime(path)  # the newest folders are kept
        older = sorted(
            (p for p in path.parent.iterdir() if p.is_dir() and p != path),
            key=lambda p: p.stat().st_mtime,
        )
        for stale in older[: max(0, len(older) - (_KEEP - 1))]:
            shutil.rmtree(stale, ignore_errors=True)
    except OSError:  # a read-only home: numba then caches next to the sources, if it can
        return
    numba.config.CACHE_DIR = str(path)


if JIT_ENABLED:
    _use_cache_dir()


def njit(*args, **kwargs):
    """``numba.njit`` (same arguments) when available and enabled, else the identity."""
    if JIT_ENABLED:
        return _numba_njit(*args, **kwargs)
    if len(args) == 1 and callable(args[0]) and not kwargs:
        return args[0]
    return lambda fn: fn


def _type_key(x):
    """A cheap key of numba's type of x: arrays by dtype, ndim, layout and flags (the
    parts of ``numba.typeof`` that decide it), scalars by their Python type."""
    if hasattr(x, "__array_interface__") and hasattr(x, "flags"):
        f = x.flags
        layout = "C" if f.c_contiguous else ("F" if f.f_contiguous else "A")
        return (x.dtype.str, x.ndim, layout, f.writeable, f.aligned)
    if isinstance(x, (bool, float)) or (isinstance(x, int) and abs(x) < 2**62):
        return type(x)
    return None


_ENTRY_POINTS: dict[tuple, object] = {}


def bound(fn, *args):
    """``fn`` for these argument types, resolved once: a callable with fn's signature.

    A numba dispatcher looks at the type of every argument at every call (~50 ns an
    array, ~0.2 us a call); a hot call whose arguments are the same arrays every time
    (the engine binds them once) can skip that: this returns the compiled entry point
    of ``fn`` for the types of ``args`` (compiled now, or loaded from the cache, and
    kept for the process). It is the same machine code the dispatcher would run, so
    the results are the same bits; it must only be called with arguments of those
    types (the same arrays, and numbers of the same kind). Without numba
    (``UAM_NO_JIT=1``), or for a plain Python function, it is ``fn`` itself.

    Args:
        fn: a function decorated with :func:`njit`, or any callable.
        args: example arguments, of the types of every later call.
    """
    if not JIT_ENABLED or not hasattr(fn, "typeof_pyval") or not hasattr(fn, "compile"):
        return fn
    keys = tuple(_type_key(a) for a in args)
    if None in keys:  # something else: numba's own typing, no memo
        return fn.compile(tuple(fn.typeof_pyval(a) for a in args))
    memo = (fn, keys)
    entry = _ENTRY_POINTS.get(memo)
    if entry is None:
        entry = _ENTRY_POINTS[memo] = fn.compile(tuple(fn.typeof_pyval(a) for a in args))
    return entry
