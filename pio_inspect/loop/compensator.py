"""The Compensator protocol: a corrector in the command path, between the pilot and the vehicle.

A compensator is a frozen dataclass that says, in one place, everything the rest of the tool needs:

- ``name`` (the registry's and the JSON's key: ``"pcd"``, ``"command_gain"``, ...), ``label`` (a
  short human line) and ``params()`` (its parameters, SI, for the JSON);
- its own per-sample step, which the compiled loop (:mod:`pio_inspect.sim.kernel`) and the JSBSim
  session (:mod:`pio_inspect.fly`) both call: ``kernel_step`` (a plain scalar function of the form
  :data:`StepFunction` at a module's top level, so numba can compile it) with its floats
  ``kernel_params(dt_s)`` and a state of :data:`STATE_SLOTS` floats that starts at zero;
- its describing function ``describing_function(omega_rad_s, amplitude_rad)`` (the first-harmonic
  gain of its input ``A sin(w t)``) for the frequency-domain loop, the optimiser and harmonic balance;
- its checks: an invalid parameter raises :class:`CompensatorError` naming it, when it is built.

Adding a compensator: one module in this package with its dataclass, its step function and its
registration (:func:`pio_inspect.loop.registry.corrector`), and its tests. Nothing else changes: the
registry finds the module, the kernel calls its step, the what-if replays it by its name.
"""

from __future__ import annotations

import math
from collections.abc import Callable, MutableSequence, Sequence
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "STATE_SLOTS",
    "Compensator",
    "CompensatorError",
    "StepFunction",
    "check_positive",
    "identity_step",
]

#: Floats of state a compensator's step has (all zero at the start of a run).
STATE_SLOTS = 4

#: A compensator's step ``step(c, s, x, x_prev, k) -> y``: its floats ``c``
#: (``kernel_params``), its state ``s`` (:data:`STATE_SLOTS` floats, updated in place), its input
#: at this step ``x`` and at the previous one ``x_prev`` (0 at ``k = 0``), the step's index ``k``;
#: it returns its output. Scalar code on indexable ``c`` and ``s`` only (numba compiles it; plain
#: Python runs it on lists, with the same floating-point operations in the same order).
StepFunction = Callable[[Sequence[float], MutableSequence[float], float, float, int], float]


def identity_step(
    c: Sequence[float], s: MutableSequence[float], x: float, x_prev: float, k: int
) -> float:
    """The step of no compensator: ``y = x``."""
    return x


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
    def kernel_step(self) -> StepFunction:
        """Its per-sample step (:data:`StepFunction`), a function at a module's top level."""
        ...

    def params(self) -> dict[str, float | None]:
        """Its parameters (SI, names with units) for the JSON."""
        ...

    def kernel_params(self, dt_s: float) -> tuple[float, ...]:
        """The floats ``c`` its step reads, for the step ``dt_s`` [s]."""
        ...

    def describing_function(
        self, omega_rad_s: ArrayLike, amplitude_rad: ArrayLike | None = None
    ) -> NDArray[np.complex128]:
        """First-harmonic gain for the input ``A sin(w t)`` (broadcasting). [-]"""
        ...
