"""The what-if's correctors by name, resolved for one loop (:mod:`pio_inspect.loop.registry`).

The four built-in ones, replayed by default (:data:`CORRECTOR_NAMES`):

=================================  =============================================================
``pcd``                            the paper's PCD (T1 = 0.8 s, T2 = 0.35 s, k = 1), or ``--pcd``
``pcd_optimised``                  eq. (5) with T1, T2 free for this vehicle and actuator
                                   (:func:`optimised_pcd`, a small search budget: seconds)
``phase_compensated_rate_limiter`` the Gripen-style limiter at the actuator's rate limit
                                   (:mod:`pio_inspect.loop.rate_limiter`)
``command_gain``                   the stick gain that brings the loop to ``M = 1.25``
                                   (:func:`pio_inspect.loop.command_gain.gain_for_resonance_bound`)
=================================  =============================================================

Every other registered corrector is replayed when named (or with ``all``). A corrector that
cannot be set up for the loop (no optimum, no gain meeting the bound) is left out with a note
saying why; one that is set up is always replayed and reported, diverging or not.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from ..config import ModelConfig
from ..loop import registry
from ..loop.compensator import Compensator
from ..loop.pcd import PAPER_PCD, PCD, optimised_pcd

__all__ = [
    "CORRECTOR_NAMES",
    "PAPER_PCD",
    "Corrector",
    "build_correctors",
    "known_corrector_names",
    "optimised_pcd",
    "parse_corrector_names",
]

#: The built-in correctors the what-if replays by default, in the order it reports them.
CORRECTOR_NAMES = ("pcd", "pcd_optimised", "phase_compensated_rate_limiter", "command_gain")


@dataclass(frozen=True)
class Corrector:
    """A corrector resolved for one loop: its name in the what-if, how it was set up."""

    name: str
    compensator: Compensator
    note: str = ""


def known_corrector_names() -> tuple[str, ...]:
    """Every registered corrector (the built-in four first), in the what-if's order."""
    return registry.names()


def parse_corrector_names(text: str | Sequence[str] | None) -> tuple[str, ...]:
    """``"pcd,command_gain"`` (or a list; None for the four built-in ones; ``"all"`` for every
    registered corrector) to names.

    Raises
    ------
    ValueError
        Naming an unknown corrector and listing the known ones.
    """
    if text is None:
        return CORRECTOR_NAMES
    items = [s.strip() for s in text.split(",")] if isinstance(text, str) else [s.strip() for s in text]
    items = [s for s in items if s]
    known = known_corrector_names()
    if items == ["all"]:
        return known
    if not items:
        raise ValueError(f"no corrector named; choose from {', '.join(known)} (or all)")
    for s in items:
        if s not in known:
            raise ValueError(f"unknown corrector {s!r}; choose from {', '.join(known)} (or all)")
    return tuple(dict.fromkeys(items))


def build_correctors(
    names: Sequence[str],
    config: ModelConfig,
    *,
    pcd: PCD | None = None,
    optimised: PCD | None = None,
    pcd_note: str | None = None,
) -> tuple[tuple[Corrector, ...], tuple[str, ...]]:
    """The correctors ``names`` for the loop ``config`` (module docstring), and notes.

    Parameters
    ----------
    names
        Corrector names (:func:`known_corrector_names`).
    config
        The loop: vehicle, actuator (its rate limit), pilot.
    pcd
        The ``pcd`` entry (``--pcd``); None for the paper's.
    optimised
        A ``pcd_optimised`` already found (the optimiser is not run again), or None.
    pcd_note
        How the ``pcd`` entry was chosen (default: "given" for ``pcd``, "the paper's" without).

    Raises
    ------
    ValueError
        For an unknown name.
    """
    out: list[Corrector] = []
    notes: list[str] = []
    setting = registry.LoopSetting.for_config(
        config,
        pcd=pcd,
        pcd_note=pcd_note,
        optimised=optimised,
        optimised_searched=optimised is not None,
    )
    for name in names:
        spec = registry.entry(name)
        try:
            compensator, note = spec.setup(setting)
        except registry.NotApplicableError as exc:
            notes.append(f"{name}: left out, {exc}.")
            continue
        out.append(Corrector(name, compensator, note))
    return tuple(out), tuple(notes)
