"""The pilot of the loop: McRuer's crossover model ``Kp (TL s + 1)/(TI s + 1) exp(-tau s)``.

One type for the pilot wherever it appears: the model configuration's ``[pilot]``
(:data:`pio_inspect.config.PilotConfig`) and the identified parameters
(:data:`pio_inspect.identify.pilot.PilotParams`) are this :class:`Pilot`; a fit wraps it with its
quality figures (:class:`pio_inspect.identify.pilot.PilotModelFit`). Its frequency response is
computed here, once (:func:`pilot_frequency_response`), and so is its time simulation on a sampled
error (:meth:`Pilot.simulate`: the delay, then the lead-lag discretised with the first-order hold of
:mod:`pio_inspect.loop.discrete`, the compiled loop's own discretisation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .discrete import fractional_delay, lead_lag_filter

__all__ = ["Pilot", "pilot_frequency_response"]


def pilot_frequency_response(
    kp: ArrayLike, tl_s: ArrayLike, ti_s: ArrayLike, tau_s: ArrayLike, omega_rad_s: ArrayLike
) -> NDArray[np.complex128]:
    """``Kp (TL s + 1)/(TI s + 1) exp(-tau s)`` at ``s = j omega`` (parameters broadcast against
    ``omega``, e.g. shape ``(S, 1)`` against ``(n,)``). [stick unit / rad]"""
    jw = 1j * np.asarray(omega_rad_s, dtype=float)
    kp_, tl, ti, tau = (np.asarray(v, dtype=float) for v in (kp, tl_s, ti_s, tau_s))
    return np.asarray(kp_ * (tl * jw + 1.0) / (ti * jw + 1.0) * np.exp(-jw * tau), dtype=complex)


@dataclass(frozen=True)
class Pilot:
    """McRuer pilot ``Kp (TL s + 1)/(TI s + 1) exp(-tau s)``.

    Attributes
    ----------
    kp
        Gain. [stick unit / rad of error]
    tl_s, ti_s
        Lead and lag time constants. [s]
    tau_s
        The pilot's effective delay. [s]
    """

    kp: float
    tl_s: float
    ti_s: float
    tau_s: float

    def response(self, omega_rad_s: ArrayLike) -> NDArray[np.complex128]:
        """Frequency response at ``omega_rad_s``. [complex, stick unit / rad]"""
        return pilot_frequency_response(self.kp, self.tl_s, self.ti_s, self.tau_s, omega_rad_s)

    def simulate(
        self, error_rad: NDArray[np.float64], dt_s: float, offset: float = 0.0
    ) -> NDArray[np.float64]:
        """The pilot's output for the sampled tracking error, from steady state, plus ``offset``.

        ``Kp (TL s + 1)/(TI s + 1)`` of the error delayed by ``tau`` (linear interpolation), the
        lead-lag by the loop's first-order hold (:func:`~pio_inspect.loop.discrete.lead_lag_filter`).

        Parameters
        ----------
        error_rad
            Tracking error on a uniform grid. [rad]
        dt_s
            Grid step. [s]
        offset
            Added to the output. [stick unit]

        Returns
        -------
        The stick. [stick unit]
        """
        shaped = lead_lag_filter(
            fractional_delay(error_rad, dt_s, self.tau_s), self.tl_s, self.ti_s, dt_s
        )
        return np.asarray(self.kp * shaped + offset, dtype=float)
