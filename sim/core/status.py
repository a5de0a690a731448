"""How a run ended: the ``status`` of summary.json (DESIGN.md § Results on disk)."""

from __future__ import annotations

from enum import StrEnum

__all__ = ["RunStatus"]


class RunStatus(StrEnum):
    """The end of a run. A ``str``: it compares, formats and serializes as its value.

    - ``completed``: the whole duration was simulated;
    - ``diverged``: the state left its bounds or turned non-finite (the arrays end there);
    - ``interrupted``: SIGINT or SIGTERM stopped it (``sim.core.interrupt``);
    - ``target_lost``: a target line left the camera image (IBVS, Ch. 3).
    """

    COMPLETED = "completed"
    DIVERGED = "diverged"
    INTERRUPTED = "interrupted"
    TARGET_LOST = "target_lost"
