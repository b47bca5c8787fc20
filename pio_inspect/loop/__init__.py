"""One model of the loop: the pilot (:class:`Pilot`), the vehicle (:class:`Vehicle`), their
responses (:mod:`.response`), and the correctors: the :class:`Compensator` protocol and its
implementations.

- :class:`PCD` (:mod:`.pcd`): the paper's pseudo-linear corrector;
- :class:`CommandGain` (:mod:`.command_gain`): a stick-gain reduction;
- :class:`PhaseCompensatedRateLimiter` (:mod:`.rate_limiter`): the Gripen-style rate limiter;
- :mod:`.registry`: the correctors by name, each registered by its own module.

See :mod:`.compensator` for what a compensator provides and how a new one is added.
"""

from __future__ import annotations

from .command_gain import CommandGain, gain_for_resonance_bound
from .compensator import STATE_SLOTS, Compensator, CompensatorError, StepFunction, identity_step
from .pcd import PAPER_PCD, PCD
from .pilot import Pilot
from .rate_limiter import PhaseCompensatedRateLimiter, pcrl_df, plain_rate_limiter_df
from .registry import LoopSetting, NotApplicableError, corrector
from .vehicle import Vehicle

__all__ = [
    "PAPER_PCD",
    "PCD",
    "STATE_SLOTS",
    "CommandGain",
    "Compensator",
    "CompensatorError",
    "LoopSetting",
    "NotApplicableError",
    "PhaseCompensatedRateLimiter",
    "Pilot",
    "StepFunction",
    "Vehicle",
    "corrector",
    "gain_for_resonance_bound",
    "identity_step",
    "pcrl_df",
    "plain_rate_limiter_df",
]
