"""Everything that runs in time, in subpackages that show its layers (see sim/README.md).

The entry point of a batch is here: ``from sim import run_batch`` (``sim.app.batch``):
``run_batch(configs) -> BatchResult``, configs a list of ``RunConfig``
(``sim.app.run.resolve_config``).

Both names are imported on first use (PEP 562): ``import sim`` stays light, because
the ``uam`` script imports it before it can turn a Ctrl-C or a SIGTERM while the
libraries import into one line (``sim.cli``).
"""

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from sim.app.batch import BatchResult, run_batch

__all__ = ["run_batch", "BatchResult"]


def __getattr__(name: str):
    if name in __all__:
        from sim.app import batch

        return getattr(batch, name)
    raise AttributeError(f"module 'sim' has no attribute {name!r}")
