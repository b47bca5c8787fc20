"""Checks shared by the parsers of the Level-boundary file (:mod:`.levels`, :mod:`.pio_levels`).

Each raises :class:`~pio_inspect.errors.ConfigError` naming the file and the key.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from ..errors import ConfigError

__all__ = ["number", "provenance", "table"]


def table(data: Mapping[str, Any], key: str, allowed: set[str], path: str) -> Mapping[str, Any]:
    value = data.get(key.rsplit(".", 1)[-1])
    if not isinstance(value, Mapping):
        raise ConfigError(path, key, "is missing or not a table.")
    unknown = sorted(set(value) - allowed)
    if unknown:
        raise ConfigError(
            path, f"{key}.{unknown[0]}", f"is not a known key (allowed: {', '.join(sorted(allowed))})."
        )
    return value


def provenance(data: Mapping[str, Any], key: str, path: str) -> tuple[bool, str, str]:
    verified = data.get("verified")
    if not isinstance(verified, bool):
        raise ConfigError(path, f"{key}.verified", "must be true or false (was the figure checked?).")
    source = data.get("source")
    if not isinstance(source, str) or not source.strip():
        raise ConfigError(path, f"{key}.source", "must name the published figure the values come from.")
    note = data.get("note", "")
    if not isinstance(note, str):
        raise ConfigError(path, f"{key}.note", "must be a string.")
    return verified, source, note


def number(value: Any, key: str, path: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(path, key, f"must be a finite number, got {value!r}.")
    return float(value)
