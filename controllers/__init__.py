"""Vehicle and arm controllers. ``make_controller(name, ...)`` builds one by name."""

from __future__ import annotations

from importlib import import_module

from uam_pin.errors import ConfigError

__all__ = ["CONTROLLERS", "IMAGE_CONTROLLERS", "make_controller", "controller_class"]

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
    registry, other = (IMAGE_CONTROLLERS, CONTROLLERS) if image else (
        CONTROLLERS, IMAGE_CONTROLLERS)
    if name not in registry:
        if name in other:
            kind = ("state-feedback" if image else "image-feature")
            needs = ("a vehicle state" if image else "image features from a camera")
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


def make_controller(name: str, m_nominal: float, J_nominal, gains=None, **options):
    """Build state-feedback controller ``name`` with the nominal UAM-V mass [kg] and
    inertia (3,3) FRD (``controller_class`` for the errors)."""
    return controller_class(name)(m_nominal, J_nominal, gains, **options)
