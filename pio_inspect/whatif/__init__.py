"""The what-if stage: the loop replayed without a corrector and with each corrector.

- :mod:`.result`: :class:`WhatIfResult` (a baseline run plus one :class:`CompensatorRun` per
  corrector), the suppression and tracking-error ratios, the rule that picks ``best``;
- :mod:`.correctors`: the correctors by name (``pcd``, ``pcd_optimised``,
  ``phase_compensated_rate_limiter``, ``command_gain``), resolved for one loop;
- :mod:`.run`: the what-if of a model configuration (``whatif CONFIG``);
- :mod:`.replay`: the what-if of ``analyse``, re-flying the log's worst episode with the
  identified pilot and vehicle, and refusing where the evidence does not carry it.
"""

from __future__ import annotations

from .correctors import CORRECTOR_NAMES, PAPER_PCD, build_correctors, parse_corrector_names
from .result import (
    TRACKING_COST_LIMIT,
    CompensatorRun,
    WhatIfResult,
    choose_best,
    suppression_ratio,
    tracking_error_ratio,
)
from .run import whatif

__all__ = [
    "CORRECTOR_NAMES",
    "PAPER_PCD",
    "TRACKING_COST_LIMIT",
    "CompensatorRun",
    "WhatIfResult",
    "build_correctors",
    "choose_best",
    "parse_corrector_names",
    "suppression_ratio",
    "tracking_error_ratio",
    "whatif",
]
