"""Where the project's data lives: its URDFs (``urdf/``) and example-robot-data.

The URDFs and their TOML sidecars live in the repository's top-level ``urdf/``.
The wheel ships them as the data package ``uam_pin.urdf`` (a ``package-dir``
mapping in ``pyproject.toml``), so an installed copy finds them beside this
module, in ``site-packages/uam_pin/urdf``. The editable install (``make``) and a
plain checkout have no such folder: there they are the source tree's ``urdf/``,
next to the package. ``importlib.resources`` is not used: under ``pip install -e``
setuptools' editable finder cannot import a mapped package that has no
``__init__.py``, so a path lookup that tries the installed location first and
then the source tree is what works in both modes.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from uam_pin.errors import UrdfError

__all__ = ["URDF_DIR", "URDF_CANDIDATES", "project_urdf", "example_robot_data_share"]

_PACKAGE = Path(__file__).resolve().parent

#: Where the URDFs are looked for, in order: the wheel's data package, then the
#: source tree beside the package (editable install or checkout).
URDF_CANDIDATES: tuple[Path, ...] = (_PACKAGE / "urdf", _PACKAGE.parent / "urdf")


def _urdf_dir() -> Path:
    for candidate in URDF_CANDIDATES:
        if (candidate / "thesis_quadrotor.urdf").is_file():
            return candidate
    # Neither holds them (a broken install): project_urdf names both candidates.
    return URDF_CANDIDATES[0]


#: The project's own URDFs (thesis vehicle, arm, payload, IBVS vehicle) and sidecars.
URDF_DIR: Path = _urdf_dir()


def project_urdf(name: str) -> Path:
    """The path of one of the project's files in ``urdf/`` (e.g. ``thesis_quadrotor.urdf``).

    Raises:
        UrdfError: the file is in none of ``URDF_CANDIDATES`` (an install without data).
    """
    path = URDF_DIR / name
    if not path.is_file():
        looked = ", ".join(str(c) for c in URDF_CANDIDATES)
        raise UrdfError(
            f"{name}: the project's URDF is missing (looked in {looked}); this install "
            "of uam-pin lacks its urdf/ data: reinstall it from a checkout (pip install ., "
            "or pip install -e . for an editable install)"
        )
    return path


@lru_cache(maxsize=1)
def example_robot_data_share() -> Path | None:
    """The ``share`` folder that holds ``example-robot-data/robots`` (cmeel layout)."""
    try:
        import cmeel  # noqa: F401  (present with the pip wheels of pin)
    except ImportError:
        pass
    import sys

    for base in map(Path, sys.path):
        candidate = base / "cmeel.prefix" / "share"
        if (candidate / "example-robot-data" / "robots").is_dir():
            return candidate
    return None
