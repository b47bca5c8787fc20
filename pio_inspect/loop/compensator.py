"""The Compensator protocol: a corrector in the command path, between the pilot and the vehicle.

A compensator is a frozen dataclass that says, in one place, everything the rest of the tool needs:

- ``name`` (the registry's and the JSON's key: ``"pcd"``, ``"command_gain"``, ...), ``label`` (a
  short human line) and ``params()`` (its parameters, SI, for the JSON);
- how it packs into the compiled loop (:mod:`pio_inspect.sim.kernel`): ``kernel_kind`` (the
  kernel's branch for its step, one of the ``KIND_*`` below) and ``kernel_params(dt_s)`` (up to
  ``KERNEL_SLOTS`` floats in the kernel's compensator slots; the kernel keeps the state);
- its describing function ``describing_function(omega_rad_s, amplitude_rad)`` (the first-harmonic
  gain of its input ``A sin(w t)``) for the frequency-domain loop, the optimiser and harmonic balance;
- its checks: an invalid parameter raises :class:`CompensatorError` naming it, when it is built.

Adding a compensator: one module here with its dataclass and its tests, its kind below and its step
as one branch of the kernel's step 5.
"""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "KERNEL_SLOTS",
    "KIND_GAIN",
    "KIND_NONE",
    "KIND_PCD",
    "KIND_RATE_LIMITER",
    "Compensator",
    "CompensatorError",
    "check_positive",
]

#: The kernel's branches of step 5 (``ip[IP_COMP]``).
KIND_NONE = 0
KIND_PCD = 1
KIND_GAIN = 2
KIND_RATE_LIMITER = 3
#: Float slots a compensator has in the kernel's parameter array.
KERNEL_SLOTS = 5


class CompensatorError(ValueError):
    """A compensator's parameter is invalid.

    Parameters
    ----------
    name
        The compensator (``"pcd"``).
    parameter
        The offending parameter (``"t1_s"``).
    message
        What is wrong and what is expected.
    """

    def __init__(self, name: str, parameter: str, message: str) -> None:
        self.name = name
        self.parameter = parameter
        super().__init__(f"{name}: {parameter} {message}")


def check_positive(name: str, parameter: str, value: float) -> None:
    """Raise :class:`CompensatorError` unless ``value`` is a finite number above zero."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise CompensatorError(name, parameter, f"must be a finite number, got {value!r}.")
    if value <= 0:
        raise CompensatorError(name, parameter, f"must be greater than zero, got {value!r}.")


@runtime_checkable
class Compensator(Protocol):
    """A corrector in the command path (module docstring)."""

    @property
    def name(self) -> str:
        """Registry and JSON key."""
        ...

    @property
    def label(self) -> str:
        """Short human description with its parameters."""
        ...

    @property
    def kernel_kind(self) -> int:
        """The kernel's branch for this compensator's step (``KIND_*``)."""
        ...

    def params(self) -> dict[str, float | None]:
        """Its parameters (SI, names with units) for the JSON."""
        ...

    def kernel_params(self, dt_s: float) -> tuple[float, ...]:
        """Its floats in the kernel's compensator slots for step ``dt_s`` [s]."""
        ...

    def describing_function(
        self, omega_rad_s: ArrayLike, amplitude_rad: ArrayLike | None = None
    ) -> NDArray[np.complex128]:
        """First-harmonic gain for the input ``A sin(w t)`` (broadcasting). [-]"""
        ...
