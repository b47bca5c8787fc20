"""The actuator of the loop: a first-order lag ``1/(T s + 1)`` with optional rate and position limits.

One type for the actuator wherever it appears: the model configuration's ``[actuator]``
(:data:`pio_inspect.config.ActuatorConfig`) is this :class:`Actuator`, and a fitted actuator
(:class:`pio_inspect.identify.vehicle.ActuatorFit`, from the logged surface command and position)
wraps one with what the fit measured beyond it (the link delay, the command-to-position gain) and its
quality figure. The rate limit found by the saturation check
(:class:`pio_inspect.identify.saturation.SaturationReport`) goes into it with :meth:`with_rate_limit`.
Its transfer function enters the vehicle's responses through ``actuator_time_constant_s`` of
:mod:`.response`, where they are computed once.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

__all__ = ["Actuator"]


@dataclass(frozen=True)
class Actuator:
    """First-order actuator ``1/(T s + 1)`` with an optional output rate and position limit.

    Attributes
    ----------
    time_constant_s
        T. [s]
    rate_limit_rad_s
        Output rate limit, or None for none. [rad/s] (in the loop's units per second where the
        loop is normalised)
    position_limit_rad
        Output position limit (symmetric), or None for none. [rad]
    """

    time_constant_s: float
    rate_limit_rad_s: float | None = None
    position_limit_rad: float | None = None

    def with_rate_limit(self, rate_limit_rad_s: float | None) -> Actuator:
        """The same actuator with its output rate limited to ``rate_limit_rad_s`` (None: no limit).
        [rad/s]"""
        return replace(self, rate_limit_rad_s=rate_limit_rad_s)
