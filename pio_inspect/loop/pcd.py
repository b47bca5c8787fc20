"""The paper's pseudo-linear corrector (Zaitceva 2021): ``y = k |x| sign(W x)``, ``W = (T1 s+1)/(T2 s+1)``.

The first compensator of :mod:`pio_inspect.loop`; its kernel step is branch ``KIND_PCD`` of the
kernel's step 5 (the amplitude channel ``|x|``, the phase channel ``sign(W x)`` with ``W``
discretised by first-order hold), its describing function
:func:`pio_inspect.freq.describing.pcd_df` (amplitude independent).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .compensator import KIND_PCD, check_positive

__all__ = ["PCD"]


@dataclass(frozen=True)
class PCD:
    """Pseudo-linear corrector ``y = k |x| sign(W x)``, ``W = (T1 s + 1)/(T2 s + 1)``.

    Attributes
    ----------
    t1_s, t2_s
        Lead and lag time constants of W. [s]
    k
        Gain of the amplitude channel. [-]

    Raises
    ------
    CompensatorError
        For a time constant or gain that is not finite and above zero (it names the parameter).
    """

    t1_s: float
    t2_s: float
    k: float = 1.0

    def __post_init__(self) -> None:
        check_positive("pcd", "t1_s", self.t1_s)
        check_positive("pcd", "t2_s", self.t2_s)
        check_positive("pcd", "k", self.k)

    @property
    def name(self) -> str:
        return "pcd"

    @property
    def label(self) -> str:
        return f"PCD T1 {self.t1_s:.3g} s, T2 {self.t2_s:.3g} s, k {self.k:g}"

    @property
    def kernel_kind(self) -> int:
        return KIND_PCD

    def params(self) -> dict[str, float | None]:
        return {"t1_s": self.t1_s, "t2_s": self.t2_s, "k": self.k}

    def kernel_params(self, dt_s: float) -> tuple[float, ...]:
        """``(k, W.r, W.phi, W.g0, W.g1)``: the gain and W's first-order-hold coefficients."""
        from ..sim.discrete import lead_lag

        w = lead_lag(self.t1_s, self.t2_s, dt_s)
        return (self.k, w.r, w.phi, w.g0, w.g1)

    def describing_function(
        self, omega_rad_s: ArrayLike, amplitude_rad: ArrayLike | None = None
    ) -> NDArray[np.complex128]:
        from ..freq.describing import pcd_df

        n = pcd_df(omega_rad_s, self.t1_s, self.t2_s, self.k)
        if amplitude_rad is not None:
            n = np.broadcast_arrays(n, np.asarray(amplitude_rad, dtype=float))[0]
        return np.asarray(n, dtype=complex)
