"""The closed-form modulation methods: EDSM's two multi-obstacle rules, DSM and the
least-distance projection, each as one reference implementation with its fast paths beside it.

====================  ==========================================================================
module                owns
====================  ==========================================================================
``common``            input checks, unit normals, the :class:`~.common.Settings` of an EDSM, the
                      Gram–Schmidt step, the direction of biased free vectors
``paper``             the paper's rule (``selection="nearest"``): reference + fast paths,
                      ``PATHS``
``safe``              the safe rule (``selection="safe"``, the default): reference + fast and
                      lean paths, ``PATHS``
``ldp``               least-distance projection of the safety completion: reference (NNLS) +
                      vectorised enumeration, ``PATHS``
``edsm``              :class:`~edsm_qp.EDSM` and :class:`~edsm_qp.EDSMDiagnostics`: checks the
                      arguments, builds the settings, dispatches to the paths
``dsm``               :class:`~edsm_qp.DSM` (the 2012 baseline): reference + fast path,
                      ``PATHS``
====================  ==========================================================================

``edsm_qp.edsm`` and ``edsm_qp.dsm`` re-export the public names.
"""

from __future__ import annotations

from .dsm import DSM, dsm_weights
from .edsm import EDSM, EDSMDiagnostics

__all__ = ["DSM", "EDSM", "EDSMDiagnostics", "dsm_weights"]
