"""One model of the loop: the pilot (:class:`Pilot`), the vehicle (:class:`Vehicle`), the actuator
(:class:`Actuator`), their responses (:mod:`.response`), and the correctors: the :class:`Compensator` protocol and its
implementations.

- :class:`PCD` (:mod:`.pcd`): the paper's pseudo-linear corrector;
- :class:`CommandGain` (:mod:`.command_gain`): a stick-gain reduction;
- :class:`PhaseCompensatedRateLimiter` (:mod:`.rate_limiter`): the Gripen-style rate limiter.

See :mod:`.compensator` for what a compensator provides and how a new one is added.
"""

from __future__ import annotations

from .actuator import Actuator
from .command_gain import CommandGain, gain_for_resonance_bound
from .compensator import (
    KERNEL_SLOTS,
    KIND_GAIN,
    KIND_NONE,
    KIND_PCD,
    KIND_RATE_LIMITER,
    Compensator,
    CompensatorError,
)
from .pcd import PCD
from .pilot import Pilot
from .rate_limiter import PhaseCompensatedRateLimiter, pcrl_df, plain_rate_limiter_df
from .vehicle import Vehicle

__all__ = [
    "KERNEL_SLOTS",
    "KIND_GAIN",
    "KIND_NONE",
    "KIND_PCD",
    "KIND_RATE_LIMITER",
    "PCD",
    "Actuator",
    "CommandGain",
    "Compensator",
    "CompensatorError",
    "PhaseCompensatedRateLimiter",
    "Pilot",
    "Vehicle",
    "gain_for_resonance_bound",
    "pcrl_df",
    "plain_rate_limiter_df",
]
