"""Everything that runs in time, in subpackages that show its layers (see sim/README.md).

The entry point of a batch is here: ``from sim import run_batch`` (``sim.app.batch``):
``run_batch(configs) -> BatchResult``, configs a list of ``RunConfig``
(``sim.app.run.resolve_config``).
"""

from sim.app.batch import BatchResult, run_batch

__all__ = ["run_batch", "BatchResult"]
