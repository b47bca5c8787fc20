"""Shared output helpers of the commands: exit codes, JSON, terminal-safe text, progress."""

from __future__ import annotations

import os
import re
import sys
import unicodedata
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import PioInspectError
from ..jsondoc import json_text, to_jsonable

if TYPE_CHECKING:
    from parsers import LogRecord

__all__ = [
    "EXIT_DAMAGED",
    "EXIT_FAILURE",
    "EXIT_OK",
    "EXIT_PIO",
    "EXIT_USAGE",
    "UsageError",
    "check_output_dir",
    "check_output_paths",
    "count_text",
    "error",
    "progress_bar",
    "report_damage",
    "terminal_safe",
    "to_jsonable",
    "warn",
    "write_json",
]

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2
EXIT_DAMAGED = 3
EXIT_PIO = 4


class UsageError(PioInspectError):
    """An option's value is invalid (``--end`` before ``--start``, ``--jobs 0``): exit status 2.

    Raised by a command's handler for what argparse cannot check alone (a value's range, options
    that exclude each other). The CLI prints its message as argparse prints a usage error, on one
    line ``pio-inspect: error: <message>``, and returns :data:`EXIT_USAGE`. Failures of the data or
    the analysis stay :class:`~pio_inspect.errors.PioInspectError` (status 1).
    """


def terminal_safe(text: str, limit: int = 200) -> str:
    """Escape control and bidi characters (a log's strings are untrusted) and cap the length.

    Every character of Unicode category C (controls, format characters such as the bidi
    overrides, surrogates, unassigned) and the line and paragraph separators U+2028/U+2029 is shown
    as ``\\uXXXX`` (``\\UXXXXXXXX`` beyond the BMP), the form docs/cli.md promises: ESC is
    ``\\u001b``, a CR LF ``\\u000d\\u000a``. Tabs are kept. The result holds no such character.
    """
    out = []
    for ch in text:
        cat = unicodedata.category(ch)
        if ch == "\t" or (cat[0] != "C" and ch not in "\u2028\u2029"):
            out.append(ch)
        elif ord(ch) <= 0xFFFF:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(f"\\U{ord(ch):08x}")
    s = "".join(out)
    return s if len(s) <= limit else s[: limit - 1] + "…"


#: What a diagnostic's count counts, by kind, where every reader counts the same thing.
_COUNT_UNITS: dict[str, tuple[str, str]] = {
    "bad-frames": ("frame or record", "frames or records"),
    "skipped-bytes": ("byte", "bytes"),
    "duplicates": ("duplicate", "duplicates"),
    "bad-cells": ("cell", "cells"),
    "bad-format-def": ("format definition", "format definitions"),
    "library-chatter": ("line", "lines"),
}


def count_text(kind: str, message: str, count: int, damage: bool) -> str:
    """The count of a diagnostic for a terminal: ``" (2565 bytes)"``, or "" where it says nothing.

    A note's count is the number of things its sentence lists, and a truncation's differs by
    reader (bytes after the cut, pages, records); their messages say it, so nothing is added.
    Nor is a count the message already states; otherwise it is shown with what it counts.
    """
    if not damage or kind == "truncated" or re.search(rf"(?<![\d.]){count}(?![\d.])", message):
        return ""
    one, many = _COUNT_UNITS.get(kind, ("", ""))
    if not one:
        return f" (count {count})"
    return f" ({count} {one if count == 1 else many})"


def error(message: str) -> None:
    sys.stderr.write(f"pio-inspect: error: {terminal_safe(message, 2000)}\n")


def warn(message: str) -> None:
    sys.stderr.write(f"pio-inspect: warning: {terminal_safe(message, 2000)}\n")


#: What each output option writes, for the messages of :func:`check_output_paths`.
_OUTPUTS: dict[str, str] = {
    "json": "the JSON",
    "report": "the report",
    "csv": "the CSV",
    "record": "the recording",
}


def _check_folder(folder: Path, what: str) -> None:
    """Refuse a folder that is missing, not a folder, or not writable (message starts ``what``)."""
    if not folder.exists():
        raise PioInspectError(
            f"{what}: the folder {folder} does not exist; create it or choose another path."
        )
    if not folder.is_dir():
        raise PioInspectError(f"{what}: {folder} is not a folder; choose another path.")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise PioInspectError(f"{what}: the folder {folder} is not writable; choose another path.")


def _same_file(a: Path, b: Path) -> bool:
    """Whether two paths name one file (the same path, a link to it, or the same inode)."""
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
        return a.resolve() == b.resolve()
    except OSError:
        return False


def check_output_paths(*, inputs: tuple[str | None, ...] = (), **paths: str | None) -> None:
    """Check, before any work, that each output file named by an option can be written.

    Keywords are option names (``report="r.html"`` is ``--report``; ``-`` and None are skipped).
    A file can be written when it is not a folder, its folder exists and is writable, it is
    writable itself if it exists already, it is none of the command's ``inputs`` (the log, the
    config or the map it reads: writing there would destroy it, through a link too) and no other
    option names it. Nothing is created.

    Raises
    ------
    PioInspectError
        One line naming the path, the option and what to do (status 1):
        ``r.html: cannot write the report (--report): the folder d does not exist; ...``.
    """
    named: list[tuple[str, Path]] = []
    for option, path in paths.items():
        if path is None or path == "-":
            continue
        flag = f"--{option.replace('_', '-')}"
        thing = _OUTPUTS.get(option, "the output")
        what = f"{path}: cannot write {thing} ({flag})"
        target = Path(path)
        if target.is_dir():
            raise PioInspectError(f"{what}: it is a folder; give a file name.")
        read = next(
            (src for src in inputs if src is not None and src != "-" and _same_file(target, Path(src))),
            None,
        )
        if read is not None:
            raise PioInspectError(
                f"{what}: it is {read}, which this command reads (writing would destroy it); "
                "choose another path."
            )
        for other, seen in named:
            if _same_file(target, seen):
                raise PioInspectError(f"{what}: {other} names the same file; give each its own.")
        _check_folder(target.parent if str(target.parent) else Path("."), what)
        if target.exists() and not os.access(target, os.W_OK):
            raise PioInspectError(f"{what}: the file is not writable; choose another path.")
        named.append((flag, target))


def check_output_dir(option: str, path: str) -> None:
    """Check, before any work, that the output folder ``path`` exists or can be created.

    Raises
    ------
    PioInspectError
        When ``path`` is a file, or its nearest existing parent is not a writable folder.
    """
    what = f"{path}: cannot create the output folder (--{option})"
    target = Path(path)
    if target.exists():
        if not target.is_dir():
            raise PioInspectError(f"{what}: it is a file; choose another path.")
        _check_folder(target, what)
        return
    parent = target.absolute().parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise PioInspectError(f"{what}: {parent} is a file, not a folder; choose another path.")
    _check_folder(parent, what)


def write_json(doc: dict[str, Any], dest: str) -> None:
    """Write ``doc`` to ``dest`` (a path, or ``-`` for standard output).

    Raises
    ------
    PioInspectError
        When the file cannot be written (the message names it and the reason).
    """
    text = json_text(doc)
    if dest == "-":
        sys.stdout.write(text)
        sys.stdout.flush()
        return
    try:
        Path(dest).write_text(text, encoding="utf-8")
    except OSError as exc:
        raise PioInspectError(f"{dest}: cannot write the JSON ({exc.strerror}).") from exc


def report_damage(record: LogRecord) -> int:
    """Summarise a record's damage on standard error; return the exit status it implies."""
    damage = [d for d in record.diagnostics if d.damage]
    if not damage:
        return EXIT_OK
    warn(f"{record.file}: the log is damaged; the result uses what could be recovered:")
    for d in damage:
        where = f" (first at byte {d.offset})" if d.offset is not None else ""
        where = f" (first at line {d.line})" if d.line is not None else where
        count = count_text(d.kind, d.message, d.count, d.damage)
        sys.stderr.write(f"  - {d.kind}: {terminal_safe(d.message, 300)}{count}{where}\n")
    return EXIT_DAMAGED


@contextmanager
def progress_bar(description: str) -> Iterator[Callable[[int, int], None] | None]:
    """A progress callback drawing a bar on standard error when it is a terminal, else None."""
    if not sys.stderr.isatty():
        yield None
        return
    from rich.progress import Progress

    with Progress(transient=True, console=None) as prog:
        task = prog.add_task(terminal_safe(description, 60), total=None)

        def update(done: int, total: int) -> None:
            prog.update(task, completed=done, total=total)

        yield update
