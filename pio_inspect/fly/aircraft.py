"""The aircraft JSBSim ships: listing them and resolving a user's name (with close matches)."""

from __future__ import annotations

import difflib
from pathlib import Path

from .errors import UnknownAircraftError

__all__ = ["available_aircraft", "resolve_aircraft"]


def available_aircraft(root: Path) -> tuple[str, ...]:
    """Names of the aircraft under ``root/aircraft`` (a folder holding ``NAME/NAME.xml``), sorted.

    Parameters
    ----------
    root
        JSBSim's root directory (the one holding ``aircraft/``).
    """
    base = root / "aircraft"
    if not base.is_dir():
        return ()
    names = [p.name for p in base.iterdir() if p.is_dir() and (p / f"{p.name}.xml").is_file()]
    return tuple(sorted(names, key=str.lower))


def resolve_aircraft(name: str, available: tuple[str, ...]) -> str:
    """The aircraft ``name`` names: an exact match, else a unique case-insensitive one.

    Raises
    ------
    UnknownAircraftError
        With up to five close matches (by spelling) when there is no such aircraft.
    """
    if name in available:
        return name
    folded = [a for a in available if a.lower() == name.lower()]
    if len(folded) == 1:
        return folded[0]
    lower = {a.lower(): a for a in available}
    close = difflib.get_close_matches(name.lower(), list(lower), n=5, cutoff=0.5)
    prefix = [a for a in available if a.lower().startswith(name.lower()[:3]) and a.lower() not in close]
    matches = tuple(dict.fromkeys([lower[c] for c in close] + prefix))[:5]
    raise UnknownAircraftError(name, matches)
