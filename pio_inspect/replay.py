"""Former home of the ``analyse`` what-if; it lives in :mod:`pio_inspect.whatif.replay` now.

Kept so that ``from pio_inspect.replay import ...`` goes on working.
"""

from __future__ import annotations

from .whatif.replay import (
    PAPER_PCD,
    PCD_PIO_SHARE,
    PCDSource,
    PilotSource,
    ReplayedEpisode,
    WhatIfPrediction,
    choose_pilot,
    detect_and_replay,
    episode_pilot,
    measure_replayed_episode,
    optimised_pcd,
    predict_whatif,
)

__all__ = [
    "PAPER_PCD",
    "PCD_PIO_SHARE",
    "PCDSource",
    "PilotSource",
    "ReplayedEpisode",
    "WhatIfPrediction",
    "choose_pilot",
    "detect_and_replay",
    "episode_pilot",
    "measure_replayed_episode",
    "optimised_pcd",
    "predict_whatif",
]
