"""The what-if's correctors by name, resolved for one loop.

=================================  =============================================================
``pcd``                            the paper's PCD (T1 = 0.8 s, T2 = 0.35 s, k = 1), or ``--pcd``
``pcd_optimised``                  eq. (5) with T1, T2 free for this vehicle and actuator
                                   (:func:`optimised_pcd`, a small search budget: seconds)
``phase_compensated_rate_limiter`` the Gripen-style limiter at the actuator's rate limit
                                   (:mod:`pio_inspect.loop.rate_limiter`)
``command_gain``                   the stick gain that brings the loop to ``M = 1.25``
                                   (:func:`pio_inspect.loop.command_gain.gain_for_resonance_bound`)
=================================  =============================================================

A corrector that cannot be set up for the loop (no optimum, no gain meeting the bound) is left
out with a note saying why; one that is set up is always replayed and reported, diverging or not.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

from ..config import ModelConfig
from ..errors import AnalysisError
from ..loop.command_gain import gain_for_resonance_bound
from ..loop.compensator import Compensator
from ..loop.pcd import PCD
from ..loop.rate_limiter import LIMIT_SHARE, PhaseCompensatedRateLimiter

__all__ = [
    "CORRECTOR_NAMES",
    "PAPER_PCD",
    "Corrector",
    "build_correctors",
    "optimised_pcd",
    "parse_corrector_names",
]

#: Every corrector the what-if knows, in the order it reports them.
CORRECTOR_NAMES = ("pcd", "pcd_optimised", "phase_compensated_rate_limiter", "command_gain")
#: The paper's corrector (Zaitceva 2021).
PAPER_PCD = PCD(t1_s=0.8, t2_s=0.35, k=1.0)

#: The optimiser's budget for ``pcd_optimised`` (seconds on a laptop; the search's answer on the
#: paper's loop and the sample's is the same as with the default budget).
_OPT_MAXITER, _OPT_POPSIZE, _OPT_GRID, _OPT_STARTS = 25, 8, 150, 1


@dataclass(frozen=True)
class Corrector:
    """A corrector resolved for one loop: its name in the what-if, how it was set up."""

    name: str
    compensator: Compensator
    note: str = ""


def parse_corrector_names(text: str | Sequence[str] | None) -> tuple[str, ...]:
    """``"pcd,command_gain"`` (or a list, or ``"all"``/None for all four) to names.

    Raises
    ------
    ValueError
        Naming an unknown corrector and listing the known ones.
    """
    if text is None:
        return CORRECTOR_NAMES
    items = [s.strip() for s in text.split(",")] if isinstance(text, str) else [s.strip() for s in text]
    items = [s for s in items if s]
    if items == ["all"]:
        return CORRECTOR_NAMES
    if not items:
        raise ValueError(f"no corrector named; choose from {', '.join(CORRECTOR_NAMES)} (or all)")
    for s in items:
        if s not in CORRECTOR_NAMES:
            raise ValueError(
                f"unknown corrector {s!r}; choose from {', '.join(CORRECTOR_NAMES)} (or all)"
            )
    return tuple(dict.fromkeys(items))


def optimised_pcd(config: ModelConfig) -> PCD | None:
    """The PCD of eq. (5) with T1, T2 free (and the pilot) for the configuration's vehicle and
    actuator, or None where the optimiser finds no feasible loop.

    The pilot the optimiser finds is not kept: the replay keeps the identified pilot, with the
    optimised PCD in front of the vehicle.
    """
    from ..optimise import optimise_pilot

    try:
        result = optimise_pilot(
            dataclasses.replace(config, pcd=config.pcd or PAPER_PCD),
            free_pcd=True,
            maxiter=_OPT_MAXITER,
            popsize=_OPT_POPSIZE,
            grid_points=_OPT_GRID,
            polish_starts=_OPT_STARTS,
        )
    except (AnalysisError, ValueError):
        return None
    return result.pcd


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
        Corrector names (:data:`CORRECTOR_NAMES`).
    config
        The loop: vehicle, actuator (its rate limit), pilot.
    pcd
        The ``pcd`` entry (``--pcd``); None for the paper's.
    optimised
        A ``pcd_optimised`` already found (the optimiser is not run again), or None.
    pcd_note
        How the ``pcd`` entry was chosen (default: "given" for ``pcd``, "the paper's" without).
    """
    out: list[Corrector] = []
    notes: list[str] = []
    rate = config.actuator.rate_limit_rad_s
    for name in names:
        if name == "pcd":
            note = pcd_note or ("given (--pcd)" if pcd is not None else "the paper's")
            out.append(Corrector(name, pcd or PAPER_PCD, note))
        elif name == "pcd_optimised":
            opt = optimised if optimised is not None else optimised_pcd(config)
            if opt is None:
                notes.append("pcd_optimised: left out, eq. (5) has no feasible loop for this vehicle.")
            else:
                out.append(Corrector(name, opt, "T1, T2 from eq. (5) for this vehicle and actuator"))
        elif name == "phase_compensated_rate_limiter":
            where = (
                "no rate limit in the loop: it passes the command through"
                if rate is None
                else f"ahead of the actuator, at {100 * LIMIT_SHARE:g}% of its rate limit"
            )
            out.append(Corrector(name, PhaseCompensatedRateLimiter.for_actuator(rate), where))
        elif name == "command_gain":
            try:
                g = gain_for_resonance_bound(config)
            except ValueError as exc:
                notes.append(f"command_gain: left out, {exc}.")
                continue
            m = g.resonance_peak
            why = (
                "the loop already meets M <= 1.25: no reduction"
                if g.gain == 1.0
                else f"brings the loop's resonance peak to M = {m:.3g} (bound 1.25)"
            )
            out.append(Corrector(name, g, why))
        else:
            raise ValueError(f"unknown corrector {name!r}")
    return tuple(out), tuple(notes)
