"""The one frequency response of a rational transfer function with a delay (vehicle, actuator, filters)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["rational_response"]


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
