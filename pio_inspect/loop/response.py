"""The loop's frequency responses and rational transfer functions, computed here once.

- :func:`rational_response`: ``num(s)/den(s) exp(-delay s)`` at ``s = j omega`` (the vehicle, the
  actuator, filters; the delay applied exactly, no Pade approximation);
- :func:`vehicle_tf`: the vehicle's rational part as the loop sees it, stick to body rate or (with
  ``integrate``) to attitude, with or without a first-order actuator ``1/(T s + 1)`` ahead of it;
- :func:`vehicle_response`: that transfer function with the vehicle's delay at ``j omega``.

The pilot's response is :func:`pio_inspect.loop.pilot.pilot_frequency_response`; the vehicle type
is :class:`pio_inspect.loop.vehicle.Vehicle`, whose methods call these.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["rational_response", "vehicle_response", "vehicle_tf"]


def rational_response(
    num: Sequence[float], den: Sequence[float], delay_s: float, omega_rad_s: ArrayLike
) -> NDArray[np.complex128]:
    """``num(s)/den(s) exp(-delay s)`` at ``s = j omega`` (coefficients highest power first).

    Parameters
    ----------
    num, den
        Polynomial coefficients, highest power first.
    delay_s
        Pure delay, applied exactly. [s]
    omega_rad_s
        Frequencies. [rad/s]
    """
    s = 1j * np.asarray(omega_rad_s, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.polyval(list(num), s) / np.polyval(list(den), s) * np.exp(-delay_s * s)
    return np.asarray(out, dtype=complex)


def vehicle_tf(
    num: Sequence[float],
    den: Sequence[float],
    *,
    actuator_time_constant_s: float | None = None,
    integrate: bool = False,
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The vehicle's rational part, without its delay: ``(num, den)``, highest power first.

    Parameters
    ----------
    num, den
        Stick (actuator output) to body rate. [rad/s per stick unit]
    actuator_time_constant_s
        A first-order actuator ``1/(T s + 1)`` ahead of the vehicle, or None for none. [s]
    integrate
        Append the integrator from body rate to attitude.
    """
    d = np.asarray(den, dtype=float)
    if integrate:
        d = np.polymul(d, [1.0, 0.0])
    if actuator_time_constant_s is not None:
        d = np.polymul(d, [float(actuator_time_constant_s), 1.0])
    return tuple(float(c) for c in num), tuple(float(c) for c in d)


def vehicle_response(
    num: Sequence[float],
    den: Sequence[float],
    delay_s: float,
    omega_rad_s: ArrayLike,
    *,
    actuator_time_constant_s: float | None = None,
    integrate: bool = False,
) -> NDArray[np.complex128]:
    """The vehicle's frequency response with its delay (:func:`vehicle_tf` at ``j omega``).

    [complex; rad/s, or rad with ``integrate``, per stick unit]
    """
    n, d = vehicle_tf(num, den, actuator_time_constant_s=actuator_time_constant_s, integrate=integrate)
    return rational_response(n, d, delay_s, omega_rad_s)
