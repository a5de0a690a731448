"""Every error type of uam-pin, in one place. Each names the file, link, joint or key, and the fix.

All share ``UamError`` (the CLI prints any of them as one line and exits 2) and the
builtin that fits. Which layer raises which:

- ``uam_pin`` (the model): ``UrdfError``, ``UnknownArmError``, ``MountError``,
  ``ThrustToWeightError`` while composing and validating a UAM; ``InputError`` for
  an API argument of the wrong size or not finite (``uam_pin.checks``);
  ``ConventionError`` for an undefined frame conversion (ZYX Euler at gimbal lock).
- ``controllers``: ``ConfigError`` for a bad gain, option or controller name;
  ``InputError`` for a measurement or reference of the wrong shape.
- ``sim``: ``ConfigError`` for a bad run-config key, scenario or reference
  (``SweepSpecError`` for a sweep spec); ``InputError`` for a bad API argument
  (the nominal plant, the replay); ``IKError`` (``sim.kinematics.ik``) for an
  unreachable target; ``VisionError`` (``sim.vision``) for a bad camera, target
  or feature input; ``RunFolderError`` (``sim.io.run_folder``) for a folder that
  is not a run or cannot be read; ``OutputError`` (``write_atomic``) for an output
  file that cannot be written.

Physical failure (divergence, a lost target, an interrupted run) is never an
error: it is the ``status`` of the run (``sim.core.status.RunStatus``). What is
worth knowing but not wrong (a joint read as unlimited, a URDF that changed since
a run, a completed run that tracked poorly) is a ``UamWarning``; the CLI prints
each as one ``uam: warning:`` line and a run records its own in summary.json.
"""

from __future__ import annotations

__all__ = [
    "UamWarning",
    "UamError",
    "UrdfError",
    "UnknownArmError",
    "MountError",
    "InputError",
    "ConventionError",
    "ThrustToWeightError",
    "ConfigError",
    "SweepSpecError",
    "IKError",
    "VisionError",
    "RunFolderError",
    "OutputError",
]


class UamWarning(UserWarning):
    """Something a user should know that is not an error (see the module docstring)."""


class UamError(Exception):
    """Base class of every error raised by uam-pin."""


class UrdfError(UamError, ValueError):
    """A URDF is malformed or physically invalid (names the file and element)."""


class UnknownArmError(UamError, KeyError):
    """An arm name is neither a known arm nor an existing URDF file."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class MountError(UamError, ValueError):
    """The mount frame or placement of an arm is invalid."""


class InputError(UamError, ValueError):
    """A value passed to the API has the wrong size or is not finite."""


class ConventionError(UamError, ValueError):
    """A frame conversion is undefined (e.g. ZYX Euler angles at theta = +-pi/2)."""


class ThrustToWeightError(UamError, ValueError):
    """The UAM is too heavy to hover with margin on its rotors."""


class ConfigError(UamError, ValueError):
    """A run configuration has an unknown key or an invalid value (names the key)."""


class SweepSpecError(ConfigError):
    """A sweep spec is malformed (the message names the file and the key)."""


class IKError(UamError, ValueError):
    """The IK target is unreachable within the joint limits (or the UAM has no arm/EE)."""


class VisionError(InputError):
    """A camera, target or feature input is invalid (names the value and the fix)."""


class RunFolderError(UamError, ValueError):
    """A folder is not a uam run folder, or cannot be written."""


class OutputError(UamError, OSError):
    """An output file cannot be written (names the file and why, e.g. ``--html``, ``--save``)."""
