"""The short-period parameters of a stick-to-pitch-rate vehicle in the classical form.

A vehicle ``q/stick = K (s + 1/T_theta2) / (s^2 + 2 zeta omega s + omega^2)`` (numerator of degree
1, denominator of degree 2, as the paper's UAV and most identified short-period models) gives

* ``omega_sp``, ``zeta_sp``: natural frequency [rad/s] and damping ratio [-] of the denominator;
* ``T_theta2``: the numerator's time constant [s] (the path angle lags the attitude by it);
* with the true airspeed ``V``: ``n/alpha = V / (g T_theta2)`` [g/rad], the load factor per angle of
  attack, and the normal acceleration at the centre of gravity, ``nz = (V/g) d(gamma)/dt`` with
  ``gamma/theta = 1/(T_theta2 s + 1)``.

An overdamped pair (real roots, ``zeta >= 1``) is still this form: ``omega_sp`` is the square root
of the roots' product and ``zeta_sp`` above 1, where the CAP chart's damping lines still reach (a
JSBSim F-4N at 300 kt identifies with ``zeta`` about 1.3; without the form neither CAP nor the
Smith-Geddes phase parameter, hence no Smith-Geddes Level, could be given for it). Other shapes (a
pure integrator, a third-order model, an unstable denominator, a zero in the right half plane)
have no such parameters; :func:`short_period` then says why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..config import VehicleConfig

__all__ = ["G0_M_S2", "ShortPeriod", "short_period"]

#: Standard gravity. [m/s^2]
G0_M_S2 = 9.80665


@dataclass(frozen=True)
class ShortPeriod:
    """Short-period parameters (see the module docstring).

    Attributes
    ----------
    omega_rad_s
        Natural frequency. [rad/s]
    damping
        Damping ratio. [-]
    t_theta2_s
        Path-lag time constant. [s]
    """

    omega_rad_s: float
    damping: float
    t_theta2_s: float

    def n_alpha_g_rad(self, airspeed_m_s: float) -> float:
        """Load factor per angle of attack at ``airspeed_m_s``. [g/rad]"""
        return airspeed_m_s / (G0_M_S2 * self.t_theta2_s)

    def cap(self, airspeed_m_s: float) -> float:
        """The control anticipation parameter ``omega_sp^2 / (n/alpha)``. [1/(g s^2)]"""
        return self.omega_rad_s**2 / self.n_alpha_g_rad(airspeed_m_s)

    def nz_per_theta(self, omega: NDArray[np.float64], airspeed_m_s: float) -> NDArray[np.complex128]:
        """Normal acceleration at the centre of gravity per pitch attitude, ``(V/g) s/(T s + 1)``.

        [g/rad] on ``s = j omega``.
        """
        jw = 1j * np.asarray(omega, dtype=float)
        return np.asarray(airspeed_m_s / G0_M_S2 * jw / (self.t_theta2_s * jw + 1.0), dtype=complex)


def short_period(vehicle: VehicleConfig) -> ShortPeriod | str:
    """The vehicle's short-period parameters, or the reason it has none."""
    num = np.trim_zeros(np.asarray(vehicle.num, dtype=float), "f")
    den = np.trim_zeros(np.asarray(vehicle.den, dtype=float), "f")
    if den.size != 3 or num.size != 2:
        return (
            "the vehicle is not of the short-period form K (s + 1/T_theta2)/(s^2 + 2 zeta omega s + "
            f"omega^2) (its numerator has degree {num.size - 1}, its denominator {den.size - 1})"
        )
    a2, a1, a0 = den
    b1, b0 = num
    if a0 / a2 <= 0.0 or a1 / a2 <= 0.0:
        return "the vehicle's denominator is not stable (a short-period pair has a0, a1 > 0)"
    if b0 / b1 <= 0.0:
        return "the vehicle's numerator zero is not in the left half plane, so T_theta2 is undefined"
    omega = math.sqrt(a0 / a2)
    return ShortPeriod(omega_rad_s=omega, damping=(a1 / a2) / (2.0 * omega), t_theta2_s=b1 / b0)
