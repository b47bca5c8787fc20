"""The pilot of the loop: McRuer's crossover model ``Kp (TL s + 1)/(TI s + 1) exp(-tau s)``.

One type for the pilot wherever it appears: the model configuration's ``[pilot]``
(:data:`pio_inspect.config.PilotConfig`) and the identified parameters
(:data:`pio_inspect.identify.pilot.PilotParams`) are this :class:`Pilot`; a fit wraps it with its
quality figures (:class:`pio_inspect.identify.pilot.PilotModelFit`). Its frequency response is
computed here, once (:func:`pilot_frequency_response`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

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
