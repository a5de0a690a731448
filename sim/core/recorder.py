"""The batch recorder: preallocated arrays at the output rate (DESIGN.md § Recording).

One float64 buffer ``REC`` (n_out, K, width) holds every recorded field of every
vehicle; a field is a column range (its offset in ``offsets``), named and shaped by
a :class:`Field`; the time ``t`` of the samples is shared by the batch. Compiled
record kernels write one sample of every vehicle at once; nothing in the hot loop
appends to a list. ``REC`` is made with ``np.zeros``, so the operating system hands
out its pages only as samples are written.

:meth:`Recorder.case_arrays` cuts one vehicle's slice out as the dict of arrays of a
``result.npz`` (the names and shapes of today's run folders).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Field", "Recorder"]


@dataclass(frozen=True)
class Field:
    """A recorded quantity: its name, its shape per sample and whether it is a flag."""

    name: str
    shape: tuple[int, ...] = ()
    flag: bool = False

    @property
    def size(self) -> int:
        return math.prod(self.shape)


class Recorder:
    """Preallocated samples of K vehicles.

    Args:
        fields: the recorded fields, in the order of the result dict.
        n_out: samples per vehicle at most.
        K: vehicles.
        ids: field name -> position in the kernel's offset table (``offsets``); fields
            a kernel writes but a run does not record get offset -1.
    """

    def __init__(self, fields: list[Field], n_out: int, K: int, ids: dict[str, int]):
        self.fields = [f for f in fields]
        self.n_out, self.K = int(n_out), int(K)
        self.offsets = np.full(len(ids), -1, dtype=np.int64)
        self.slices: dict[str, tuple[int, int]] = {}
        off = 0
        for f in self.fields:
            if f.name == "t":  # the time grid is shared: ``self.t``
                continue
            self.slices[f.name] = (off, off + f.size)
            if f.name in ids:
                self.offsets[ids[f.name]] = off
            off += f.size
        self.width = off
        self.REC = np.zeros((self.n_out, self.K, self.width))
        self.t = np.zeros(self.n_out)
        self.n_rec = np.zeros(self.K, dtype=np.int64)  # samples recorded, per vehicle
        self.i = 0  # the next sample

    @staticmethod
    def bytes_per_sample(fields: list[Field]) -> int:
        """Memory of one vehicle's sample [bytes]."""
        return 8 * sum(f.size for f in fields if f.name != "t")

    def advance(self, t: float, active: np.ndarray | None = None) -> None:
        """Close sample i at time t (``n_rec`` of the active vehicles = i + 1, unless the
        record kernel already set it: ``active`` None)."""
        self.t[self.i] = t
        if active is not None:
            self.n_rec[active] = self.i + 1
        self.i += 1

    def restart(self) -> None:
        """Record from sample 0 again (a learning environment's new episode)."""
        self.i = 0
        self.n_rec[:] = 0

    def column(self, k: int, name: str) -> np.ndarray:
        """Vehicle k's recorded samples of field ``name`` (a view), (n, size)."""
        a, b = self.slices[name]
        return self.REC[: self.n_rec[k], k, a:b]

    def case_arrays(self, k: int, skip: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
        """Vehicle k's arrays: name -> (n, *shape) (copies; flags as bool)."""
        n = int(self.n_rec[k])
        out: dict[str, np.ndarray] = {}
        for f in self.fields:
            if f.name in skip:
                continue
            if f.name == "t":
                out["t"] = self.t[:n].copy()
                continue
            a, b = self.slices[f.name]
            x = self.REC[:n, k, a:b].reshape((n, *f.shape))
            out[f.name] = x.astype(bool) if f.flag else x.copy()
        return out
