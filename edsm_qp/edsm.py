"""Extended Dynamic System Modulation (EDSM): the public module of :class:`EDSM` and
:class:`EDSMDiagnostics`, implemented in :mod:`edsm_qp.modulation.edsm` (this module re-exports
them, so ``from edsm_qp.edsm import EDSM`` keeps working)."""

from __future__ import annotations

from .modulation.edsm import EDSM, EDSMDiagnostics

__all__ = ["EDSM", "EDSMDiagnostics"]
