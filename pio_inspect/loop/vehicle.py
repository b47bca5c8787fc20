"""The vehicle of the loop: stick (actuator output) to body rate, ``num(s)/den(s) exp(-delay s)``.

One type for the vehicle wherever it appears: the model configuration's ``[vehicle]``
(:data:`pio_inspect.config.VehicleConfig`) is this :class:`Vehicle`, and an identified vehicle
(:class:`pio_inspect.identify.vehicle.VehicleModelFit`) wraps one with its quality figures. Its
transfer functions and frequency responses are computed in :mod:`.response`, once.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .response import vehicle_response, vehicle_tf

__all__ = ["Vehicle"]


@dataclass(frozen=True)
class Vehicle:
    """Stick (actuator output) to body rate, without the actuator.

    Attributes
    ----------
    num, den
        Polynomial coefficients, highest power first (proper: ``len(num) <= len(den)``).
        [rad/s per stick unit]
    delay_s
        Pure (link and processing) delay. [s]
    airspeed_m_s
        True airspeed of the flight condition, where known (the CAP criterion and the normal
        acceleration of the Smith-Geddes criterion need it). [m/s]
    """

    num: tuple[float, ...]
    den: tuple[float, ...]
    delay_s: float = 0.0
    airspeed_m_s: float | None = None

    def scaled(self, gain: float) -> Vehicle:
        """The same vehicle with its numerator times ``gain`` (a stick sign, a unit scale). [-]"""
        return replace(self, num=tuple(gain * c for c in self.num))

    def rate_tf(
        self, actuator_time_constant_s: float | None = None
    ) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Stick to body rate ``(num, den)`` without the delay, with a first-order actuator
        ``1/(T s + 1)`` ahead where ``actuator_time_constant_s`` [s] is given."""
        return vehicle_tf(self.num, self.den, actuator_time_constant_s=actuator_time_constant_s)

    def response(
        self,
        omega_rad_s: ArrayLike,
        actuator_time_constant_s: float | None = None,
        *,
        integrate: bool = False,
    ) -> NDArray[np.complex128]:
        """Stick to body rate (to attitude with ``integrate``) at ``j omega``, delay included, with
        a first-order actuator where ``actuator_time_constant_s`` [s] is given.
        [complex, rad/s (rad) per stick unit]"""
        return vehicle_response(
            self.num,
            self.den,
            self.delay_s,
            omega_rad_s,
            actuator_time_constant_s=actuator_time_constant_s,
            integrate=integrate,
        )

    def attitude_response(
        self, omega_rad_s: ArrayLike, actuator_time_constant_s: float | None = None
    ) -> NDArray[np.complex128]:
        """Stick to attitude (:meth:`response` integrated). [complex, rad per stick unit]"""
        return self.response(omega_rad_s, actuator_time_constant_s, integrate=True)

    def attitude_function(
        self, actuator_time_constant_s: float | None = None
    ) -> Callable[[NDArray[np.float64]], NDArray[np.complex128]]:
        """:meth:`attitude_response` as a function of the frequencies [rad/s]."""

        def fn(omega: NDArray[np.float64]) -> NDArray[np.complex128]:
            return self.attitude_response(omega, actuator_time_constant_s)

        return fn
