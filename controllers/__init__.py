"""Vehicle and arm controllers. ``make_controller(name, ...)`` builds one by name."""

from __future__ import annotations

import inspect
import math
import numbers
from importlib import import_module

import numpy as np

from uam_pin.errors import ConfigError

__all__ = [
    "CONTROLLERS",
    "IMAGE_CONTROLLERS",
    "make_controller",
    "controller_class",
    "controller_options",
    "check_controller_options",
]

#: State-feedback vehicle controllers (``controllers.base.Controller``), name ->
#: "module:Class"; modules are imported only when used. Any state-feedback
#: scenario can fly each of them.
CONTROLLERS: dict[str, str] = {
    "geometric": "controllers.geometric:GeometricController",
    "ioabsc": "controllers.ioabsc:IOABSC",
    "absc": "controllers.absc:ABSC",
    "absc-modified": "controllers.absc_modified:ABSCModified",
    "akbsc": "controllers.akbsc:AKBSC",
    "udbsc": "controllers.udbsc:UDBSC",
    "dobsc": "controllers.dobsc:DOBSC",
}

#: Image-feature controllers (``controllers.base.ImageFeatureController``): they
#: measure image features, not the vehicle state, so only scenarios with a camera
#: (the IBVS scenarios of Ch. 3) fly them.
IMAGE_CONTROLLERS: dict[str, str] = {
    "ibvs": "controllers.ibvs:IbvsController",
}


def controller_class(name: str, *, image: bool = False):
    """The class registered under ``name``: a state-feedback controller, or with
    ``image=True`` an image-feature controller.

    Raises:
        ConfigError: unknown name, or a controller of the other family (names it).
    """
    registry, other = (
        (IMAGE_CONTROLLERS, CONTROLLERS) if image else (CONTROLLERS, IMAGE_CONTROLLERS)
    )
    if name not in registry:
        if name in other:
            kind = "state-feedback" if image else "image-feature"
            needs = "a vehicle state" if image else "image features from a camera"
            raise ConfigError(
                f"controller: {name!r} is an {kind} controller; it needs {needs}. "
                f"Choose one of: {', '.join(sorted(registry))}"
            )
        raise ConfigError(
            f"controller: unknown name {name!r}; known: {', '.join(sorted(registry))}"
        )
    module, cls = registry[name].split(":")
    try:
        return getattr(import_module(module), cls)
    except (ImportError, AttributeError) as exc:  # a registered but unbuilt controller
        raise ConfigError(f"controller {name!r} is not available: {exc}") from exc


#: Option kinds: what a value must be (``check_controller_options``).
OPTION_KINDS = ("number", "number or None", "bool", "str", "callable", "any")


def controller_options(name: str, *, image: bool = False) -> dict[str, tuple[str, object]]:
    """The options that controller ``name`` declares: option -> (kind, default).

    A controller declares its options either as the keyword-only parameters of its
    ``__init__`` (after ``*``; the kind comes from the annotation, else from the
    default: a bare ``None`` default is a number or None), or, if ``__init__``
    takes ``**options``, as a class attribute ``OPTIONS`` mapping each option to
    its kind (one of ``OPTION_KINDS``; default None: the controller's own).
    """
    cls = controller_class(name, image=image)
    declared = getattr(cls, "OPTIONS", None)
    if declared is not None:
        return {key: (kind, None) for key, kind in declared.items()}
    out = {}
    for param in inspect.signature(cls.__init__).parameters.values():
        if param.kind is not inspect.Parameter.KEYWORD_ONLY:
            continue
        out[param.name] = (_kind(param), param.default)
    return out


def _kind(param: inspect.Parameter) -> str:
    ann = param.annotation if isinstance(param.annotation, str) else ""
    default = param.default
    nullable = "None" in ann or default is None
    base = ann.replace("| None", "").replace("None |", "").strip()
    if base in ("float", "int") or (not base and type(default) in (int, float)):
        return "number or None" if nullable else "number"
    if base == "bool" or (not base and isinstance(default, bool)):
        return "bool"
    if base == "str" or (not base and isinstance(default, str)):
        return "str"
    if not base and default is None:
        return "number or None"  # an unannotated bound such as u_min=None
    return "any"


def check_controller_options(name: str, options, *, image: bool = False) -> dict:
    """Check ``options`` against controller ``name``'s declared options.

    The messages are those of the gains (``controllers.gains``): they name the
    controller and the option, and list the known options for an unknown one.
    Values the kind allows but the controller refuses (e.g. a string outside its
    choices, a negative bound) are the controller's to reject, with a ConfigError.

    Returns:
        ``dict(options)``.

    Raises:
        ConfigError: not a dict, an unknown option, or a value of the wrong kind.
    """
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise ConfigError(
            f"{name}: controller_options must be a table of name -> value, "
            f"got {type(options).__name__}"
        )
    declared = controller_options(name, image=image)
    known = ", ".join(sorted(declared)) or "(none)"
    for key, value in options.items():
        if key not in declared:
            raise ConfigError(f"{name}: unknown option {key!r}; known: {known}")
        kind, default = declared[key]
        if not _is_kind(value, kind):
            hint = "" if default in (None, inspect.Parameter.empty) else f" (default {default!r})"
            raise ConfigError(
                f"{name}: option {key!r} must be {_KIND_TEXT[kind]}, got {value!r}{hint}"
            )
    return dict(options)


_KIND_TEXT = {
    "number": "a finite real number",
    "number or None": "a finite real number or None",
    "bool": "true or false",
    "str": "a string",
    "callable": "a callable",
    "any": "a value",
}


def _is_kind(value, kind: str) -> bool:
    if kind == "any":
        return True
    if kind == "number or None" and value is None:
        return True
    if kind in ("number", "number or None"):
        real = isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))
        return real and math.isfinite(value)
    if kind == "bool":
        return isinstance(value, (bool, np.bool_))
    if kind == "str":
        return isinstance(value, str)
    return callable(value)


def make_controller(name: str, m_nominal: float, J_nominal, gains=None, **options):
    """Build state-feedback controller ``name`` with the nominal UAM-V mass [kg] and
    inertia (3,3) FRD (``controller_class`` and ``check_controller_options`` for the
    errors)."""
    cls = controller_class(name)
    check_controller_options(name, options)
    return cls(m_nominal, J_nominal, gains, **options)
