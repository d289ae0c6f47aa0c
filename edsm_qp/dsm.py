"""Dynamic System Modulation (DSM): the public module of :class:`DSM` and :func:`dsm_weights`,
implemented in :mod:`edsm_qp.modulation.dsm` (this module re-exports them, so
``from edsm_qp.dsm import DSM`` keeps working)."""

from __future__ import annotations

from .modulation.dsm import DSM, dsm_weights

__all__ = ["DSM", "dsm_weights"]
