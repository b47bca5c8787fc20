"""Errors of the analysis layer.

::

    PioInspectError          base: the analysis could not be done (one line for the user)
    ├── ConfigError          a model configuration (TOML) is invalid; names the key
    └── AnalysisError        the data cannot support the requested analysis

Log-reading errors come from :mod:`parsers.errors` (base :class:`parsers.LogError`); the CLI catches
both families and prints one line, ``pio-inspect: error: <file: what, where, what to do>``.
"""

from __future__ import annotations

from parsers.timed_text import TimedText

__all__ = ["AnalysisError", "ConfigError", "PioInspectError"]


class PioInspectError(Exception):
    """Base class of pio-inspect's own analysis errors."""


class ConfigError(PioInspectError):
    """A model configuration is invalid.

    Parameters
    ----------
    path
        The configuration file ("" for a configuration built in code).
    key
        The offending key in dotted form (``"pilot.kp"``), or "" for the whole file.
    message
        What is wrong and what is expected.
    """

    def __init__(self, path: str, key: str, message: str) -> None:
        self.path = path
        self.key = key
        where = f"{path}: " if path else ""
        at = f"[{key}] " if key else ""
        super().__init__(f"{where}{at}{message}")


class AnalysisError(PioInspectError):
    """The data cannot support the requested analysis.

    Parameters
    ----------
    message
        What is wrong and what to do; a :class:`~parsers.TimedText` where it names times (its
        text on t = 0 is the message, ``timed`` keeps the times for a command to show on the
        user's clock).
    """

    def __init__(self, message: str | TimedText = "") -> None:
        super().__init__(str(message))
        self.timed = message if isinstance(message, TimedText) else None
