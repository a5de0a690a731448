"""The thesis's simulation claims (Chs. 3-5) and the nominal-plant results, one entry each.

Each :class:`~sim.studies.reproduce.verdict.Claim` quotes the thesis (line numbers of
``thesis/000_5514639e32d54e76.txt``), says what is measured on which runs of
``sim.studies.reproduce.experiments``, and how it passes; the claims of each chapter are
in ``claims_ch3``, ``claims_ch4`` and ``claims_ch5``, what they share (the context, our
thresholds) in ``claims_common``.

The measure functions read a :class:`Context` (the runs by id, and whether the horizons
are the short ones of ``--quick``) and return a ``Measurement`` per profile, or None when
the profile does not apply to the claim.
"""

from __future__ import annotations

from sim.studies.reproduce.claims_ch3 import CH3_CLAIMS
from sim.studies.reproduce.claims_ch4 import CH4_CLAIMS
from sim.studies.reproduce.claims_ch5 import CH5_CLAIMS
from sim.studies.reproduce.claims_common import THRESHOLDS, Context
from sim.studies.reproduce.verdict import Claim

__all__ = ["Context", "CLAIMS", "THRESHOLDS", "claims_for", "cause_of"]

CLAIMS: list[Claim] = [*CH3_CLAIMS, *CH4_CLAIMS, *CH5_CLAIMS]


def claims_for(chapters) -> list[Claim]:
    """The claims of the given chapters (``ch3``, ``ch4``, ``ch5``), in report order."""
    return [c for c in CLAIMS if c.chapter in set(chapters)]


def cause_of(claim: Claim, ctx: Context) -> str:
    """The claim's cause text (a callable cause is evaluated on the runs)."""
    return claim.cause(ctx) if callable(claim.cause) else claim.cause
