"""The Python API for notebooks and scripts: read a log, analyse it, write its report.

The command line is a thin layer over these three functions (``info`` and ``analyse`` call them),
so a notebook gets exactly what the CLI prints::

    import pio_inspect

    record = pio_inspect.read_log("sample_logs/pio_flight.csv")
    frames = record.to_pandas()            # one DataFrame per rate group, units in column names
    result = pio_inspect.analyse(record)   # an AnalysisResult
    doc = result.to_dict()                 # the ``analyse --json`` document
    pio_inspect.write_report(record, result, "report.html")

docs/python-api.md documents them with a worked example. Errors are exceptions, never prints:
:class:`parsers.LogError` (the log cannot be read) and :class:`pio_inspect.errors.PioInspectError`
(the analysis or the output failed), each with a one-line message naming the file.
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from parsers import ChannelMap, LogRecord, ProgressCallback

    from .analysis import AnalyseOptions, AnalysisResult
    from .clock import Clock

__all__ = ["analyse", "check_window", "read_log", "write_report"]


def read_log(
    path: str | os.PathLike[str],
    *,
    mapping: str | os.PathLike[str] | ChannelMap | None = None,
    system_id: int | None = None,
    strict: bool = False,
    progress: ProgressCallback | None = None,
) -> LogRecord:
    """Read any supported flight log into a :class:`parsers.LogRecord`.

    Parameters
    ----------
    path
        The log (MAVLink .tlog, ArduPilot .bin, CSV, PX4 ULog, MCAP, ROS 1 .bag or ROS 2 bag);
        its format is recognised from its content, not its name.
    mapping
        A channel map naming which log fields are the canonical signals: a ``.toml`` file (the
        CLI's ``--map``) or a loaded :class:`parsers.ChannelMap`; None for the reader's defaults.
    system_id
        MAVLink system id of the vehicle (tlog); None picks the one sending ATTITUDE.
    strict
        Raise :class:`parsers.StrictModeError` instead of returning a record when the input was
        damaged.
    progress
        Called now and then with (bytes done, bytes total); None for silence.

    Returns
    -------
    LogRecord
        The canonical signals (SI units: rad, rad/s; sticks normalised to [-1, 1]), events,
        parameters and the damage ledger (``record.diagnostics``).

    Raises
    ------
    parsers.LogError
        The log cannot be read (a subclass says why; the message names the file and the place).
    """
    from parsers import ReadOptions
    from parsers import read_log as read_any
    from parsers.mapping import ChannelMap, load_channel_map

    channel_map = (
        mapping
        if mapping is None or isinstance(mapping, ChannelMap)
        else load_channel_map(Path(mapping))
    )
    opts = ReadOptions(mapping=channel_map, system_id=system_id, progress=progress)
    return read_any(Path(path) if not isinstance(path, str) else path, opts, strict=strict)


def check_window(record: LogRecord, start_s: float | None, end_s: float | None) -> None:
    """Refuse a ``start_s``/``end_s`` window that holds no sample of the log's canonical signals.

    A window beyond the log's end is not a usage error (the value is valid, the log is short) but a
    failed analysis: it would otherwise run on nothing and report that every model is missing.

    Parameters
    ----------
    record
        The log.
    start_s, end_s
        The window on the record's time axis; None for its start or end. [s]

    Raises
    ------
    PioInspectError
        Naming the window and the span of the log (status 1 on the command line).
    """
    import numpy as np

    from .errors import PioInspectError

    if start_s is None and end_s is None:
        return
    signals = [s for name, s in record.signals.items() if not name.startswith("raw:") and s.samples]
    if not signals:
        return  # nothing canonical at all: the analysis's own notes say which signals are missing
    lo = 0.0 if start_s is None else start_s
    hi = math.inf if end_s is None else end_s
    if any(np.any((s.time_s >= lo) & (s.time_s <= hi)) for s in signals):
        return
    first = min(float(s.time_s[0]) for s in signals)
    last = max(float(s.time_s[-1]) for s in signals)
    shown = f"{lo:g} to {hi:g} s" if end_s is not None else f"from {lo:g} s to the end"
    raise PioInspectError(
        f"{record.file}: the window {shown} holds no samples; the log spans {first:g}-{last:g} s "
        "(give --start and --end inside it)."
    )


def analyse(
    source: LogRecord | str | os.PathLike[str],
    options: AnalyseOptions | None = None,
    **changes: Any,
) -> AnalysisResult:
    """Identify the pilot, the vehicle and the rate saturation, find PIO episodes, run the what-if.

    The same analysis as ``pio-inspect analyse``: ``analyse(path).to_dict()`` is the document
    ``analyse --json`` writes.

    Parameters
    ----------
    source
        A record from :func:`read_log`, or the path of a log (read with the defaults).
    options
        The analysis options (:class:`pio_inspect.analysis.AnalyseOptions`); defaults when None.
    **changes
        Fields of :class:`~pio_inspect.analysis.AnalyseOptions` to change, e.g. ``axis="roll"``,
        ``whatif=False``, ``start_s=20.0``, ``rate_limit_rad_s=0.7`` (SI units, as the field
        names say).

    Returns
    -------
    AnalysisResult
        Models the log cannot support are None, with a diagnostic saying why.

    Raises
    ------
    parsers.LogError
        ``source`` is a path that cannot be read.
    PioInspectError
        The window holds no samples, or the analysis cannot run on the log (the message says why).
    TypeError
        A keyword is not a field of ``AnalyseOptions``.
    """
    from parsers import LogRecord

    from .analysis import AnalyseOptions, analyse_record

    opts = options or AnalyseOptions()
    if changes:
        opts = dataclasses.replace(opts, **changes)
    record = source if isinstance(source, LogRecord) else read_log(source)
    check_window(record, opts.start_s, opts.end_s)
    return analyse_record(record, opts)


def write_report(
    record: LogRecord,
    result: AnalysisResult,
    path: str | os.PathLike[str],
    *,
    clock: Clock | None = None,
) -> Path:
    """Write the self-contained HTML report of one analysis (what ``analyse --report`` writes).

    Parameters
    ----------
    record
        The log the result was computed from (its signals are plotted).
    result
        What :func:`analyse` returned for ``record``.
    path
        The HTML file to write (its folder must exist).
    clock
        How times are shown (:class:`pio_inspect.clock.Clock`; ``analyse --clock``); from t = 0
        with the log's own clock beside them when None.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    PioInspectError
        The file cannot be written (the message names it).
    """
    from .report import write_analysis_report

    return write_analysis_report(record, result, path, clock=clock)
