"""How a case of a study ended when its run gave no ``RunStatus``.

A case of ``uam compare`` or ``uam sweep`` that ran has the status of its run
(``sim.core.status.RunStatus``: completed, diverged, interrupted, target_lost).
One that did not run, or whose run raised, has one of these.
"""

from __future__ import annotations

from enum import StrEnum

__all__ = ["CaseStatus", "ERROR_STATUSES"]


class CaseStatus(StrEnum):
    """The end of a case that has no run status (a ``str``, as ``RunStatus``).

    - ``unavailable``: a registered controller whose module cannot be imported (compare);
    - ``error``: the case's config was refused (a ``UamError``, sweep);
    - ``failed``: the run raised an unexpected exception;
    - ``lost``: its worker process died (sweep; the case is rerun next time).
    """

    UNAVAILABLE = "unavailable"
    ERROR = "error"
    FAILED = "failed"
    LOST = "lost"


#: Statuses of a sweep case that ``--retry-failed`` runs again.
ERROR_STATUSES = (CaseStatus.ERROR, CaseStatus.FAILED, CaseStatus.LOST)
