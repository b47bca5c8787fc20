"""Log ingestion: one typed :class:`LogRecord` from any supported flight log.

Use :func:`read_log`; it recognises the format from the file's content and calls that format's
reader. Every reader has the same shape (``read(path, options) -> LogRecord``), converts its library's
exceptions into :class:`LogError` subclasses, and records damage in ``LogRecord.diagnostics``.

This package depends on nothing in ``pio_inspect``.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ._numba_cache import use_user_cache_dir
from .errors import (
    CorruptLogError,
    EmptyLogError,
    LogError,
    LogNotFoundError,
    MappingError,
    StrictModeError,
    UnsupportedFormatError,
)

if TYPE_CHECKING:
    from .mapping import ChannelMap, load_channel_map
    from .record import (
        CANONICAL_SIGNALS,
        FORMATS,
        Diagnostic,
        Event,
        LogFormat,
        LogRecord,
        Segment,
        Signal,
    )
    from .sniff import detect_format
    from .timed_text import TimedText, TimeMark, timed

# before any reader imports numba (the modules above do not): parsers/_numba_cache.py
use_user_cache_dir()

#: Names re-exported from the submodules, imported on first use (numpy is not needed to import
#: this package, so a command line that only parses its arguments stays fast). The errors above
#: import only the standard library and are loaded at once.
_LAZY: dict[str, str] = {
    "CANONICAL_SIGNALS": "record",
    "FORMATS": "record",
    "Diagnostic": "record",
    "Event": "record",
    "LogFormat": "record",
    "LogRecord": "record",
    "Segment": "record",
    "Signal": "record",
    "ChannelMap": "mapping",
    "load_channel_map": "mapping",
    "detect_format": "sniff",
    "TimeMark": "timed_text",
    "TimedText": "timed_text",
    "timed": "timed_text",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "CANONICAL_SIGNALS",
    "FORMATS",
    "ChannelMap",
    "CorruptLogError",
    "Diagnostic",
    "EmptyLogError",
    "Event",
    "LogError",
    "LogFormat",
    "LogNotFoundError",
    "LogRecord",
    "MappingError",
    "ReadOptions",
    "Segment",
    "Signal",
    "StrictModeError",
    "TimeMark",
    "TimedText",
    "UnsupportedFormatError",
    "detect_format",
    "load_channel_map",
    "read_log",
    "timed",
]

#: Progress callback: (bytes done, bytes total).
ProgressCallback = Callable[[int, int], None]


@dataclass(frozen=True)
class ReadOptions:
    """Options every reader accepts.

    Attributes
    ----------
    mapping
        User mapping of log fields to canonical signals; overrides the reader's defaults.
    system_id
        MAVLink system id of the vehicle (tlog); None picks the one sending ATTITUDE.
    progress
        Called now and then with (bytes done, bytes total); None for silence.
    """

    mapping: ChannelMap | None = None
    system_id: int | None = None
    progress: ProgressCallback | None = None


# format -> "module:function"; imported lazily so that one format's dependency never slows another.
_READERS: dict[str, str] = {
    "mavlink-tlog": "parsers.mavlink_tlog:read_tlog",
    "ardupilot-bin": "parsers.ardupilot_bin:read_dataflash",
    "csv": "parsers.csv_log:read_csv",
    "mcap": "parsers.mcap_log:read_mcap",
    "rosbag1": "parsers.rosbag:read_rosbag",
    "rosbag2": "parsers.rosbag:read_rosbag",
    "ulog": "parsers.px4_ulog:read_ulog",
}


def read_log(
    path: str | Path,
    options: ReadOptions | None = None,
    *,
    strict: bool = False,
) -> LogRecord:
    """Read any supported log into a :class:`LogRecord`.

    Parameters
    ----------
    path
        The log file (its format is recognised from its content).
    options
        Reader options; defaults when None.
    strict
        Raise :class:`StrictModeError` instead of returning a record when the input was damaged.

    Raises
    ------
    LogError
        The log cannot be read (a subclass says why; the message names the file and the place).
    """
    from .sniff import detect_format

    opts = options or ReadOptions()
    fmt = detect_format(path)
    target = _READERS[fmt]
    module_name, func_name = target.split(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name != module_name:
            raise
        raise UnsupportedFormatError(
            path, f"is a {fmt} log, which this version of pio-inspect cannot read yet."
        ) from exc
    reader: Callable[[str | Path, ReadOptions], LogRecord] = getattr(module, func_name)
    record = reader(path, opts)
    if strict and record.damaged:
        first = next(d for d in record.diagnostics if d.damage)
        raise StrictModeError(
            path,
            f"the log is damaged ({first.message}) and strict reading was requested; "
            "drop --strict to analyse what could be recovered.",
            offset=first.offset,
            line=first.line,
        )
    return record
