"""Read a CSV flight history (simulator, trainer or hand-made) into a :class:`LogRecord`.

The contract (``docs/reader-csv.md``):

- The first non-blank line is a header row naming the columns; fields are separated by commas.
- One time column: ``time_s``, ``time_ms`` or ``time_us`` (the first one in the header is used).
- Other columns are canonical signal names with a unit suffix (:data:`UNIT_SUFFIXES`):
  ``pitch_deg``, ``pitch_rate_deg_s``, ``elevator_cmd_rad``; no suffix means a normalised value in
  [-1, 1] (``stick_pitch``, ``elevator_cmd``). :data:`SIGNAL_UNITS` lists what each signal accepts.
- Any other column is mapped with ``--map`` (the map's ``source`` is the column name, with ``unit``,
  ``scale`` and optional ``pwm``); columns that are neither canonical nor mapped are listed in a note.
- Values are converted to SI once (deg -> rad); time becomes seconds from the first kept row.

How damage is handled (every skip or coercion is one :class:`Diagnostic` with a count and the
1-based line of its first occurrence):

==============================  ================================================================
input                           what the reader does
==============================  ================================================================
UTF-8 byte-order mark           removed (note)
invalid UTF-8 or NUL bytes      decoded with U+FFFD, the lines are flagged; the cells then fail
                                to parse and are counted as bad cells
line over ``MAX_LINE_BYTES``    skipped (a header that long is an error)
ragged row                      a row without the header's number of fields is skipped
repeated header line            skipped (files concatenated by hand often have them)
text in a numeric cell          the cell becomes missing (bad cells, per column)
empty or NaN cells              left out of that signal only (a note with the runs)
row without a usable time       skipped
one-row time spike or dip       the row is dropped (a row that steps out and straight back)
repeated time                   the later row is dropped (exact duplicate rows or not)
time steps back and stays       kept in file order, split into segments, each placed just after
                                the previous one on the record's time axis
==============================  ================================================================

Traps
-----
- Cells are read as text (an explicit schema: pandas with ``dtype=str`` and quoting off) and
  coerced per column, so one bad cell never turns a column into strings.
- Quotes around a cell are stripped, but a quoted field may not contain a comma or a line break
  (numeric flight CSVs have none; such a row is counted as ragged).
- Unusable input (no header, no time column, no row with a time) raises a :class:`LogError`
  subclass naming the file and the line.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import itertools
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import pandas as pd

from .errors import CorruptLogError, EmptyLogError, LogNotFoundError, MappingError
from .mapping import SignalMap, normalise_pwm, unit_factor
from .record import (
    CANONICAL_SIGNALS,
    Diagnostic,
    DiagnosticKind,
    FloatArray,
    LogRecord,
    Segment,
    Signal,
)
from .sim_profiles import SimulatorProfile, looks_like_xplane, recognise, xplane_to_csv

if TYPE_CHECKING:
    from . import ReadOptions

__all__ = [
    "MAX_ABS_TIME_S",
    "MAX_FILE_BYTES",
    "MAX_LINE_BYTES",
    "SIGNAL_UNITS",
    "TIME_COLUMNS",
    "UNIT_SUFFIXES",
    "parse_column_name",
    "parse_columns",
    "read_csv",
    "time_column_factor",
]

#: Time columns and their factor to seconds, in order of preference when the header has several.
TIME_COLUMNS: dict[str, float] = {"time_s": 1.0, "time_ms": 1e-3, "time_us": 1e-6}

#: Column-name suffixes and the unit they declare (longest first: ``_deg_s`` before ``_deg``).
UNIT_SUFFIXES: tuple[tuple[str, str], ...] = (
    ("_deg_s", "deg/s"),
    ("_rad_s", "rad/s"),
    ("_ft_s", "ft/s"),
    ("_m_s", "m/s"),
    ("_deg", "deg"),
    ("_rad", "rad"),
    ("_kt", "kt"),
)

_ANGLE = frozenset({"deg", "rad"})
_RATE = frozenset({"deg/s", "rad/s"})
_INPUT = frozenset({"1", "deg", "rad"})

#: Units each canonical signal accepts ("1" is a normalised value, written without a suffix).
SIGNAL_UNITS: dict[str, frozenset[str]] = {
    "stick_pitch": _INPUT,
    "stick_roll": _INPUT,
    "pitch": _ANGLE,
    "roll": _ANGLE,
    "pitch_rate": _RATE,
    "roll_rate": _RATE,
    "pitch_target": _ANGLE,
    "roll_target": _ANGLE,
    "elevator_cmd": _INPUT,
    "aileron_cmd": _INPUT,
    "elevator": _INPUT,
    "aileron": _INPUT,
    "airspeed": frozenset({"m/s", "kt", "ft/s"}),
}

#: A file larger than this is refused rather than read into memory. [bytes]
MAX_FILE_BYTES = 2 * 1024**3
#: A line longer than this is skipped (a header that long is an error). [bytes]
MAX_LINE_BYTES = 1 << 20

#: Cell texts that mean "no value" (compared lower-case, after stripping spaces and quotes).
_MISSING = frozenset({"", "nan", "-nan", "na", "n/a", "null", "none"})
#: The same, as the fast path matches them (exact text); other spellings go the careful way.
_NA_TEXTS = ("", "nan", "NaN", "NAN", "-nan", "-NaN", "NA", "N/A", "n/a", "null", "NULL", "None", "none")
_BOM = b"\xef\xbb\xbf"
_LIST_CAP = 20
#: A time further than this from zero is garbage (a flipped exponent), not a clock. [s]
MAX_ABS_TIME_S = 1e10

IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


def parse_column_name(name: str) -> tuple[str, str] | None:
    """The canonical signal and unit a column name declares, or None.

    ``"pitch_rate_deg_s"`` -> ``("pitch_rate", "deg/s")``; ``"stick_pitch"`` -> ``("stick_pitch",
    "1")``. The unit is not checked against the signal (see :data:`SIGNAL_UNITS`).
    """
    key = name.strip().lower()
    for suffix, unit in UNIT_SUFFIXES:
        if key.endswith(suffix) and key[: -len(suffix)] in CANONICAL_SIGNALS:
            return key[: -len(suffix)], unit
    if key in CANONICAL_SIGNALS:
        return key, "1"
    return None


@dataclass(frozen=True)
class _Lines:
    """Where each line of the file lies. [byte offsets; ``ends`` excludes the line break]"""

    starts: IntArray
    ends: IntArray
    stops: IntArray  # where the next line starts (after the line break)
    commas: IntArray


@dataclass(frozen=True)
class _Column:
    """Numeric values of one column for every row, and where its cells were bad or empty.

    ``cells`` holds the cells' text where the reader had to look at it (the careful path).
    """

    values: FloatArray
    bad: BoolArray
    missing: BoolArray
    cells: pd.Series | None = None

    def subset(self, keep: BoolArray) -> _Column:
        """The rows where ``keep`` is True."""
        cells = self.cells[keep].reset_index(drop=True) if self.cells is not None else None
        return _Column(self.values[keep], self.bad[keep], self.missing[keep], cells)

    def text(self, row: int) -> str:
        """The cell of ``row`` as the file has it (capped), for messages."""
        raw = str(self.cells.iloc[row]) if self.cells is not None else str(self.values[row])
        return repr(raw if len(raw) <= 40 else raw[:39] + "…")


def read_csv(path: str | Path, options: ReadOptions) -> LogRecord:
    """Read a CSV flight history.

    Parameters
    ----------
    path
        The CSV file.
    options
        Reader options; ``options.mapping`` maps other column names to canonical signals.

    Returns
    -------
    LogRecord
        Canonical signals in SI, one segment per stretch of monotonic time, and a diagnostic for
        every skipped row, coerced cell and unmapped column.

    Raises
    ------
    LogNotFoundError
        The file cannot be opened, or is larger than :data:`MAX_FILE_BYTES`.
    EmptyLogError
        The file is empty or holds a header and no data row.
    CorruptLogError
        No header with a time column, or no row with a usable time.
    MappingError
        ``options.mapping`` names a column the header does not have, or a unit the signal cannot take.
    """
    p = Path(path)
    data = _read_bytes(p)
    if options.progress is not None:
        options.progress(0, len(data))
    diags: list[Diagnostic] = []
    bom = data.startswith(_BOM)
    if bom:
        diags.append(
            Diagnostic("note", "The file starts with a UTF-8 byte-order mark; ignored.", damage=False)
        )
    skip = 3 if bom else 0
    lines = _split_lines(data, skip)
    lengths = lines.ends - lines.starts
    nonblank = np.flatnonzero(lengths > 0)
    if nonblank.size == 0:
        raise EmptyLogError(p, "the file holds no text (only blank lines).", line=1)
    h = int(nonblank[0])
    if lengths[h] > MAX_LINE_BYTES:
        raise CorruptLogError(
            p,
            f"the header line is {int(lengths[h])} bytes long (more than {MAX_LINE_BYTES}); "
            "this is not a CSV header.",
            line=h + 1,
        )
    converted, xplane = _to_commas(data, int(lines.starts[h]), int(lines.ends[h]), diags)
    if converted is not None:
        data = converted
        lines = _split_lines(data, skip)
    header = _split_header(data[lines.starts[h] : lines.ends[h]])
    profile = recognise(header, xplane) if options.mapping is None else None
    if profile is not None:
        options = dataclasses.replace(options, mapping=profile.mapping)
        time_col, t_factor = profile.time_column, profile.time_factor
        diags.append(_profile_note(profile, header))
    else:
        time_col, t_factor = _find_time_column(p, header, h + 1)
    rows = nonblank[1:]
    if rows.size == 0:
        raise EmptyLogError(
            p, f"the file has a header (line {h + 1}) but no data rows; nothing to read.", line=h + 2
        )
    rows = _drop_bad_lines(p, lines, rows, len(header) - 1, diags)
    plan, unmapped = _plan_columns(p, header, h + 1, time_col, options)
    text, line_no = _decode_rows(data, lines, rows, diags)
    columns, line_no = parse_columns(
        p, text, line_no, header, sorted({time_col, *plan.values()}), time_col, diags
    )
    t_col = columns[time_col]
    with np.errstate(invalid="ignore"):
        plausible = np.abs(t_col.values * t_factor) <= MAX_ABS_TIME_S
    has_time = ~(t_col.bad | t_col.missing) & plausible
    if not has_time.any():
        raise CorruptLogError(
            p,
            f"no data row has a usable number in the time column {header[time_col].strip()!r}.",
            line=int(line_no[0]),
        )
    n_no_time = int((~has_time).sum())
    if n_no_time:
        first = int(np.flatnonzero(~has_time)[0])
        diags.append(
            Diagnostic(
                "bad-cells",
                f"{n_no_time} rows have no usable time in {header[time_col].strip()!r} "
                f"(first at line {int(line_no[first])}: {t_col.text(first)}); "
                "those rows were skipped.",
                count=n_no_time,
                line=int(line_no[first]),
            )
        )
    for i in sorted(plan.values()):
        _report_bad_cells(header[i], columns[i], line_no, diags)
    rows_t = np.flatnonzero(has_time)
    t_raw = columns[time_col].values[rows_t]
    keep, time_s, segments = _clean_time(
        (t_raw - t_raw[0]) * t_factor,  # integer clocks stay exact
        line_no[rows_t],
        np.column_stack([columns[i].values[rows_t] for i in sorted(plan.values())])
        if plan
        else np.zeros((rows_t.size, 0)),
        diags,
    )
    kept_rows = rows_t[keep]
    kept_lines = line_no[kept_rows]
    signals: dict[str, Signal] = {}
    for name, col in plan.items():
        sig = _make_signal(name, header[col], columns[col].values[kept_rows], time_s, options)
        _report_missing(header[col], columns[col].missing[kept_rows], kept_lines, diags)
        if sig.samples:
            signals[name] = sig
        else:
            diags.append(
                Diagnostic(
                    "no-signal",
                    f"Column {header[col].strip()!r} holds no number; no {name} signal.",
                    count=1,
                )
            )
    if unmapped:
        diags.append(_unmapped_note(unmapped))
    if not data.endswith(b"\n"):
        diags.append(
            Diagnostic(
                "note",
                f"The file does not end with a line break; its last row (line {int(line_no[-1])}) "
                "may have been cut short.",
                line=int(line_no[-1]),
                damage=False,
            )
        )
    t0 = float(t_raw[keep][0]) * t_factor
    if options.progress is not None:
        options.progress(len(data), len(data))
    return LogRecord(
        file=str(path),
        format="csv",
        signals=signals,
        diagnostics=tuple(diags),
        duration_s=float(time_s[-1] - time_s[0]) if time_s.size else 0.0,
        start_time_unix_s=t0 if 9.0e8 <= t0 <= 4.2e9 else None,
        segments=segments,
        message_counts={"rows": int(kept_rows.size)},
        time_origin_s=t0,
        time_origin_clock=f"the {header[time_col].strip()} column",
    )


def _read_bytes(p: Path) -> bytes:
    try:
        size = p.stat().st_size
        if size > MAX_FILE_BYTES:
            raise LogNotFoundError(
                p,
                f"the CSV file is {size} bytes, more than the {MAX_FILE_BYTES}-byte limit; "
                "split it into smaller files.",
            )
        return p.read_bytes()
    except FileNotFoundError as exc:
        raise LogNotFoundError(p, "no such file; check the path.") from exc
    except IsADirectoryError as exc:
        raise LogNotFoundError(p, "is a directory, not a CSV file.") from exc
    except OSError as exc:
        raise LogNotFoundError(p, f"cannot be read ({exc.strerror or exc}).") from exc


def _split_lines(data: bytes, skip: int) -> _Lines:
    """Line bounds and comma counts, found with numpy (no Python loop over lines)."""
    buf = np.frombuffer(data, dtype=np.uint8)
    nl = np.flatnonzero(buf == 0x0A)
    starts = np.concatenate([[skip], nl + 1]).astype(np.int64)
    ends = np.concatenate([nl, [buf.size]]).astype(np.int64)
    if ends[-1] == starts[-1]:  # the text after a final line break is no line
        starts, ends = starts[:-1], ends[:-1]
    if starts.size == 0:
        empty = np.zeros(0, dtype=np.int64)
        return _Lines(empty, empty, empty, empty)
    stops = np.append(starts[1:], buf.size).astype(np.int64)
    # A carriage return before the line break belongs to the break.
    last = np.maximum(ends - 1, 0)
    cr = (ends > starts) & (buf[last] == 0x0D)
    ends = ends - cr.astype(np.int64)
    comma_pos = np.flatnonzero(buf == 0x2C)
    commas = np.searchsorted(comma_pos, ends) - np.searchsorted(comma_pos, starts)
    return _Lines(starts, ends, stops, commas.astype(np.int64))


def _split_header(raw: bytes) -> list[str]:
    text = raw.decode("utf-8", errors="replace").replace("\x00", "\ufffd")
    return [name.strip().strip('"').strip() for name in text.split(",")]


_TIME_UNITS: dict[str, float] = {
    **dict.fromkeys(("s", "sec", "secs", "second", "seconds"), 1.0),
    **dict.fromkeys(("ms", "msec", "millisecond", "milliseconds"), 1e-3),
    **dict.fromkeys(("us", "usec", "\u00b5s", "\u03bcs", "microsecond", "microseconds"), 1e-6),
}
_TIME_WITH_UNIT = re.compile(r"^time\s*(?:_|\(|\[|\s)\s*([a-z\u00b5\u03bc]+)\s*[)\]]?$")
_BARE_TIME = frozenset({"time", "timestamp"})


def time_column_factor(name: str) -> float | None:
    """Seconds per unit of a time column named with its unit, or None.

    ``time_s``, ``time_ms``, ``time_us`` and the spelled-out forms ``time (s)``, ``time [ms]``,
    ``Time_sec``, ``time (us)`` (case-insensitive).
    """
    key = name.strip().lower()
    if key in TIME_COLUMNS:
        return TIME_COLUMNS[key]
    m = _TIME_WITH_UNIT.match(key)
    return _TIME_UNITS.get(m.group(1)) if m else None


def _find_time_column(p: Path, header: list[str], line: int) -> tuple[int, float]:
    keys = [name.lower() for name in header]
    for name in TIME_COLUMNS:
        if name in keys:
            return keys.index(name), TIME_COLUMNS[name]
    for i, name in enumerate(header):
        factor = time_column_factor(name)
        if factor is not None:
            return i, factor
    bare = [h for h in header if h.strip().lower() in _BARE_TIME]
    if bare:
        raise CorruptLogError(
            p,
            f"the time column {bare[0][:40]!r} does not state its unit; name it time_s, time_ms or "
            "time_us (or 'time (s)', 'time [ms]'), or map the file with --map.",
            line=line,
        )
    shown = ", ".join(repr(h[:40]) for h in header[:_LIST_CAP])
    more = f" and {len(header) - _LIST_CAP} more" if len(header) > _LIST_CAP else ""
    raise CorruptLogError(
        p,
        "the header has no time column; expected one named time_s, time_ms or time_us (or "
        f"'time (s)'), with fields separated by ',', ';' or tabs; found {shown}{more}.",
        line=line,
    )


def _to_commas(data: bytes, start: int, end: int, diags: list[Diagnostic]) -> tuple[bytes | None, bool]:
    """The file rewritten with comma delimiters when its header uses another; and whether it is an
    X-Plane Data.txt. None when the file is already comma-separated (or uses no known delimiter).

    Lines stay where they are (same count, same order), so every line number still holds.
    """
    head = data[start:end].decode("utf-8", errors="replace")
    if looks_like_xplane(head):
        diags.append(
            Diagnostic("note", "'|'-separated cells (X-Plane Data.txt) read as CSV.", damage=False)
        )
        return xplane_to_csv(data, start, end), True
    if "," in head:
        return None, False
    if ";" in head:
        decimal = b"," in data[end:]
        text = "; decimal commas read as points" if decimal else ""
        diags.append(Diagnostic("note", f"Fields are separated by ';'{text}.", damage=False))
        if decimal:
            data = data.replace(b",", b".")
        return data.replace(b";", b","), False
    if "\t" in head:
        diags.append(Diagnostic("note", "Fields are separated by tabs.", damage=False))
        return data.replace(b"\t", b","), False
    return None, False


def _profile_note(profile: SimulatorProfile, header: list[str]) -> Diagnostic:
    found = ", ".join(
        f"{signal} from {spec.source!r}" + (" (sign flipped)" if spec.scale < 0 else "")
        for signal, spec in profile.mapping.signals.items()
    )
    return Diagnostic(
        "note",
        f"Recognised as {profile.title} from its header; time from {header[profile.time_column]!r} "
        f"(s); {found or 'no canonical signal among its columns'}.",
        damage=False,
    )


def _drop_bad_lines(
    p: Path, lines: _Lines, rows: IntArray, commas: int, diags: list[Diagnostic]
) -> IntArray:
    """Skip over-long lines and rows without the header's number of fields."""
    lengths = lines.ends[rows] - lines.starts[rows]
    long = lengths > MAX_LINE_BYTES
    ragged = ~long & (lines.commas[rows] != commas)
    if long.any():
        first = int(rows[long][0]) + 1
        diags.append(
            Diagnostic(
                "bad-frames",
                f"{int(long.sum())} lines are longer than {MAX_LINE_BYTES} bytes "
                f"(first at line {first}); skipped.",
                count=int(long.sum()),
                line=first,
            )
        )
    if ragged.any():
        first = int(rows[ragged][0]) + 1
        diags.append(
            Diagnostic(
                "bad-frames",
                f"{int(ragged.sum())} rows do not have the header's {commas + 1} fields "
                f"(first at line {first}, with {int(lines.commas[rows[ragged][0]]) + 1}); skipped.",
                count=int(ragged.sum()),
                line=first,
            )
        )
    kept: IntArray = rows[~(long | ragged)]
    if kept.size == 0:
        raise CorruptLogError(
            p,
            f"no data row has the header's {commas + 1} comma-separated fields.",
            line=int(rows[0]) + 1,
        )
    return kept


def _decode_rows(
    data: bytes, lines: _Lines, rows: IntArray, diags: list[Diagnostic]
) -> tuple[str, IntArray]:
    """The kept rows as text, one per line, and each row's 1-based line in the file."""
    text_bytes, row_offsets = _gather(data, lines, rows)
    line_no = rows + 1
    try:
        text = text_bytes.decode("utf-8")
        bad_lines = np.zeros(rows.size, dtype=bool)
    except UnicodeDecodeError:
        parts = text_bytes.split(b"\n")[: rows.size]
        bad_lines = np.array([_invalid_utf8(part) for part in parts], dtype=bool)
        text = text_bytes.decode("utf-8", errors="replace")
    nul = np.flatnonzero(np.frombuffer(text_bytes, dtype=np.uint8) == 0)
    if nul.size:
        bad_lines[np.searchsorted(row_offsets, nul, side="right") - 1] = True
        text = text.replace("\x00", "\ufffd")
    if bad_lines.any():
        first = int(line_no[np.flatnonzero(bad_lines)[0]])
        diags.append(
            Diagnostic(
                "bad-cells",
                f"{int(bad_lines.sum())} lines hold bytes that are not valid UTF-8 text "
                f"(first at line {first}); they were decoded with replacement characters.",
                count=int(bad_lines.sum()),
                line=first,
            )
        )
    return text, line_no


def parse_columns(
    p: Path,
    text: str,
    line_no: IntArray,
    header: list[str],
    used: list[int],
    time_col: int,
    diags: list[Diagnostic],
    *,
    fast: bool = True,
) -> tuple[dict[int, _Column], IntArray]:
    """Numbers of the ``used`` columns of ``text`` (rows already checked to have the header's width).

    The fast path lets pandas' C parser read every used column as float64 (the explicit schema);
    when any cell is not a number it fails, and the careful path reads the cells as strings,
    drops repeated header lines and coerces each column, counting what it could not read. Both
    give the same numbers where the fast path succeeds (``fast=False`` forces the careful path:
    the reference the tests compare against).

    Returns
    -------
    columns
        Column index -> values and bad/missing masks, one entry per row kept.
    line_no
        The 1-based line of each row kept.
    """
    if fast:
        try:
            frame = _read_frame(p, text, line_no, len(header), used, np.float64)
        except ValueError:
            pass
        else:
            out = {}
            for i in used:
                values = frame[i].to_numpy(dtype=np.float64, na_value=np.nan, copy=True)
                bad = np.isinf(values)
                values[bad] = np.nan
                out[i] = _Column(values, bad, np.isnan(values) & ~bad)
            return out, line_no
    frame = _read_frame(p, text, line_no, len(header), used, str)
    columns = {i: _coerce(frame[i]) for i in used}
    keep = _repeated_headers(columns[time_col], header[time_col], line_no, diags)
    if keep is not None:
        columns = {i: col.subset(keep) for i, col in columns.items()}
        line_no = line_no[keep]
    return columns, line_no


def _read_frame(
    p: Path, text: str, line_no: IntArray, width: int, used: list[int], dtype: type
) -> pd.DataFrame:
    """pandas' C parser over rows of known width, quoting off; ValueError when a cell is no number."""
    try:
        frame = pd.read_csv(
            io.StringIO(text),
            header=None,
            names=list(range(width)),
            usecols=used,
            dtype=dict.fromkeys(used, dtype),
            quoting=csv.QUOTE_NONE,
            lineterminator="\n",
            keep_default_na=False,
            na_values=list(_NA_TEXTS) if dtype is not str else None,
            na_filter=dtype is not str,
            skip_blank_lines=False,
            engine="c",
        )
    except pd.errors.ParserError as exc:
        raise CorruptLogError(
            p, f"the rows could not be split into fields ({exc}).", line=int(line_no[0])
        ) from exc
    if len(frame) != line_no.size:
        # Every kept line was checked to hold `width` fields, so this is a parser surprise.
        raise CorruptLogError(
            p,
            f"{line_no.size} rows were expected after the header but {len(frame)} were parsed; "
            "the file may hold control characters that split lines.",
            line=int(line_no[0]),
        )
    return frame


def _gather(data: bytes, lines: _Lines, rows: IntArray) -> tuple[bytes, IntArray]:
    """The bytes of the kept lines (each with its line break) and each row's offset in them."""
    starts, stops = lines.starts[rows], lines.stops[rows]
    offsets = np.concatenate([[0], np.cumsum(stops - starts)[:-1]]).astype(np.int64)
    if np.all(starts[1:] == stops[:-1]):  # contiguous: the common case, no copy of the mask
        return data[int(starts[0]) : int(stops[-1])], offsets
    delta = np.zeros(len(data) + 1, dtype=np.int8)
    delta[stops] -= 1
    delta[starts] += 1
    mask = np.cumsum(delta[:-1], dtype=np.int8) > 0
    return np.frombuffer(data, dtype=np.uint8)[mask].tobytes(), offsets


def _invalid_utf8(raw: bytes) -> bool:
    try:
        raw.decode("utf-8")
    except UnicodeDecodeError:
        return True
    return False


def _repeated_headers(
    times: _Column, name: str, line_no: IntArray, diags: list[Diagnostic]
) -> BoolArray | None:
    """Rows to keep when some rows repeat the header (their time cell is the time column's name)."""
    if times.cells is None:
        return None
    odd = np.flatnonzero(times.bad)  # a header's time cell is text, so it is a bad cell
    cell = times.cells.iloc[odd].str.strip().str.strip('"').str.lower()
    repeated = np.zeros(times.values.size, dtype=bool)
    repeated[odd] = (cell == name.lower()).to_numpy(dtype=bool)
    if not repeated.any():
        return None
    first = int(line_no[np.flatnonzero(repeated)[0]])
    diags.append(
        Diagnostic(
            "duplicates",
            f"{int(repeated.sum())} repeated header lines (first at line {first}); skipped.",
            count=int(repeated.sum()),
            line=first,
        )
    )
    return ~repeated


def _plan_columns(
    p: Path, header: list[str], header_line: int, time_col: int, options: ReadOptions
) -> tuple[dict[str, int], list[str]]:
    """Canonical signal -> column index; and the columns neither canonical nor mapped (with why)."""
    mapping = options.mapping.signals if options.mapping is not None else {}
    map_name = f" {options.mapping.path}" if options.mapping is not None and options.mapping.path else ""
    by_name: dict[str, int] = {}
    for i, name in enumerate(header):
        by_name.setdefault(name, i)
        by_name.setdefault(name.lower(), i)
    plan: dict[str, int] = {}
    for signal, spec in mapping.items():
        col = by_name.get(spec.source, by_name.get(spec.source.lower()))
        if col is None:
            raise MappingError(
                p,
                f"the map{map_name} takes {signal} from column {spec.source!r}, which the header "
                f"does not have; columns are {', '.join(repr(h[:40]) for h in header[:_LIST_CAP])}.",
                line=header_line,
            )
        unit = "1" if spec.pwm is not None else spec.unit
        if unit not in SIGNAL_UNITS[signal]:
            raise MappingError(
                p,
                f"the map gives {signal} (column {spec.source!r}) the unit {unit!r}; "
                f"{signal} takes {' or '.join(sorted(SIGNAL_UNITS[signal]))}.",
            )
        plan[signal] = col
    used = set(plan.values())
    unmapped: list[str] = []
    for i, name in enumerate(header):
        if i == time_col or i in used:
            continue
        parsed = parse_column_name(name)
        if parsed is None:
            if time_column_factor(name) is None:
                unmapped.append(f"{name[:40]!r}" if name else f"(unnamed column {i + 1})")
            continue
        signal, unit = parsed
        if unit not in SIGNAL_UNITS[signal]:
            unmapped.append(
                f"{name[:40]!r} ({signal} takes {' or '.join(sorted(SIGNAL_UNITS[signal]))})"
            )
        elif signal in plan:
            unmapped.append(f"{name[:40]!r} (another column already gives {signal})")
        else:
            plan[signal] = i
    return plan, unmapped


def _coerce(cells: pd.Series) -> _Column:
    """Numbers of a column of strings; only the cells that fail are looked at closely."""
    # An object array converts about twice as fast as pandas' string column.
    numbers = pd.to_numeric(cells.to_numpy(dtype=object), errors="coerce")
    values = np.array(numbers, dtype=np.float64)
    odd = np.flatnonzero(np.isnan(values))
    missing = np.zeros(values.size, dtype=bool)
    if odd.size:
        text = cells.iloc[odd].str.strip().str.strip('"').str.strip()
        retry = pd.to_numeric(text, errors="coerce").to_numpy(dtype=np.float64, na_value=np.nan)
        values[odd] = retry
        missing[odd] = text.str.lower().isin(_MISSING).to_numpy(dtype=bool)
    bad = ~missing & ~np.isfinite(values)
    values[bad | missing] = np.nan
    return _Column(values=values, bad=bad, missing=missing, cells=cells)


def _report_bad_cells(name: str, col: _Column, line_no: IntArray, diags: list[Diagnostic]) -> None:
    n = int(col.bad.sum())
    if not n:
        return
    first = int(np.flatnonzero(col.bad)[0])
    diags.append(
        Diagnostic(
            "bad-cells",
            f"Column {name!r}: {n} cells are not finite numbers (first at line "
            f"{int(line_no[first])}: {col.text(first)}); treated as missing.",
            count=n,
            line=int(line_no[first]),
        )
    )


def _report_missing(name: str, missing: BoolArray, lines: IntArray, diags: list[Diagnostic]) -> None:
    n = int(missing.sum())
    if not n:
        return
    edges = np.diff(np.concatenate([[0], missing.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    longest = int((stops - starts).max())
    diags.append(
        Diagnostic(
            "bad-cells",
            f"Column {name!r}: {n} empty or NaN cells in {starts.size} runs (longest {longest} rows, "
            f"first at line {int(lines[starts[0]])}); those samples are left out of the signal.",
            count=n,
            line=int(lines[starts[0]]),
            damage=False,
        )
    )


def _clean_time(
    t: FloatArray, lines: IntArray, values: FloatArray, diags: list[Diagnostic]
) -> tuple[BoolArray, FloatArray, tuple[Segment, ...]]:
    """Drop time spikes and repeated times; split where time steps back; build the time axis.

    Parameters
    ----------
    t
        Row times in file order. [s]
    lines
        Each row's 1-based line.
    values
        The rows' signal values (one column per signal), to tell exact duplicate rows apart.

    Returns
    -------
    keep
        Rows kept.
    time_s
        The kept rows' times on the record's axis, from 0, non-decreasing. [s]
    segments
        One per stretch of monotonic time.
    """
    n = t.size
    keep = np.ones(n, dtype=bool)
    # A row that steps out and straight back is a glitch, not a clock step.
    for k in np.flatnonzero(np.diff(t) < 0):
        if not (keep[k] and keep[k + 1]):
            continue
        if k >= 1 and keep[k - 1] and t[k - 1] <= t[k + 1]:
            keep[k] = False  # spike up at k
        elif k + 2 < n and t[k] <= t[k + 2]:
            keep[k + 1] = False  # dip at k+1
    spikes = np.flatnonzero(~keep)
    if spikes.size:
        diags.append(
            Diagnostic(
                "time-anomaly",
                f"{spikes.size} rows have a time out of line with both neighbours (first at line "
                f"{int(lines[spikes[0]])}: {t[spikes[0]]:.6g} s); dropped.",
                count=int(spikes.size),
                line=int(lines[spikes[0]]),
            )
        )
    idx = np.flatnonzero(keep)
    same = np.zeros(n, dtype=bool)
    same[idx[1:]] = np.diff(t[idx]) == 0
    if same.any():
        prev = np.zeros(n, dtype=np.int64)
        prev[idx[1:]] = idx[:-1]
        rep = np.flatnonzero(same)
        a, b = values[rep], values[prev[rep]]
        exact = np.all((a == b) | (np.isnan(a) & np.isnan(b)), axis=1)
        checks: tuple[tuple[BoolArray, DiagnosticKind, str], ...] = (
            (exact, "duplicates", "exact duplicate rows"),
            (~exact, "time-anomaly", "rows repeat the previous row's time with other values"),
        )
        for mask, kind, what in checks:
            if mask.any():
                first = int(lines[rep[mask][0]])
                diags.append(
                    Diagnostic(
                        kind,
                        f"{int(mask.sum())} {what} (first at line {first}); the later row was dropped.",
                        count=int(mask.sum()),
                        line=first,
                    )
                )
        keep &= ~same
    tk = t[keep]
    lk = lines[keep]
    breaks = np.flatnonzero(np.diff(tk) < 0) + 1
    steps = np.diff(tk)
    steps = steps[steps > 0]
    dt = float(np.median(steps)) if steps.size else 0.0
    axis = tk - tk[0]
    bounds = [0, *breaks.tolist(), tk.size]
    for j in range(1, len(bounds) - 1):
        lo, hi = bounds[j], bounds[j + 1]
        axis[lo:hi] = axis[lo - 1] + dt + (tk[lo:hi] - tk[lo])
    segments = tuple(
        Segment(float(axis[lo]), float(axis[hi - 1]), "start" if j == 0 else "clock-step")
        for j, (lo, hi) in enumerate(itertools.pairwise(bounds))
    )
    if breaks.size:
        b0 = int(breaks[0])
        diags.append(
            Diagnostic(
                "time-anomaly",
                f"Time steps back {breaks.size} times (first at line {int(lk[b0])}, from "
                f"{tk[b0 - 1]:.6g} s to {tk[b0]:.6g} s); the rows are kept in file order as "
                f"{breaks.size + 1} segments, each placed after the previous one.",
                count=int(breaks.size),
                line=int(lk[b0]),
                damage=False,
            )
        )
    return keep, axis, segments


def _make_signal(
    name: str, column: str, raw: FloatArray, time_s: FloatArray, options: ReadOptions
) -> Signal:
    spec: SignalMap | None = options.mapping.signals.get(name) if options.mapping is not None else None
    if spec is not None:
        if spec.pwm is not None:
            values, unit = normalise_pwm(raw, spec.pwm) * spec.scale, "1"
        else:
            factor, unit = unit_factor(spec.unit)
            values = raw * factor * spec.scale
    else:
        parsed = parse_column_name(column)
        factor, unit = unit_factor(parsed[1] if parsed else "1")
        values = raw * factor
    ok = np.isfinite(values)
    return Signal(name, time_s[ok], np.ascontiguousarray(values[ok]), unit, column)


def _unmapped_note(unmapped: list[str]) -> Diagnostic:
    shown = ", ".join(unmapped[:_LIST_CAP])
    more = f" and {len(unmapped) - _LIST_CAP} more" if len(unmapped) > _LIST_CAP else ""
    return Diagnostic(
        "note",
        f"{len(unmapped)} columns are not canonical signal names and not mapped: {shown}{more}. "
        'Name them in a --map file, e.g. [signals.pitch] source = "<column>" unit = "deg".',
        count=len(unmapped),
        damage=False,
    )
