"""Errors of a JSBSim session: each one line for the user, saying what to do."""

from __future__ import annotations

from ..errors import PioInspectError

__all__ = ["FlyError", "JSBSimMissingError", "TrimFailedError", "UnknownAircraftError"]

#: How to get the optional flight-dynamics engine.
INSTALL_HINT = "install it with: pip install 'pio-inspect[jsbsim]'"


class FlyError(PioInspectError):
    """A JSBSim session could not be set up or flown."""


class JSBSimMissingError(FlyError):
    """The ``jsbsim`` package is not installed."""

    def __init__(self) -> None:
        super().__init__(
            f"fly needs the JSBSim flight-dynamics engine (package 'jsbsim'); {INSTALL_HINT}."
        )


class UnknownAircraftError(FlyError):
    """No aircraft of that name in JSBSim's aircraft directory.

    Parameters
    ----------
    name
        The name asked for.
    matches
        The closest names available (may be empty).
    """

    def __init__(self, name: str, matches: tuple[str, ...]) -> None:
        self.name = name
        self.matches = matches
        hint = (
            f"close matches: {', '.join(matches)}"
            if matches
            else "list the aircraft with: pio-inspect fly --list"
        )
        super().__init__(f"{name}: no such JSBSim aircraft; {hint}.")


class TrimFailedError(FlyError):
    """JSBSim could not trim the aircraft at the asked condition."""
