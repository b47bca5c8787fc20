"""A log's identity: the SHA-256 of its bytes (renaming or moving a log keeps it).

A ROS 2 bag folder is one log: its identity is the SHA-256 over its files' relative names and
bytes, in name order (so moving the folder keeps it, renaming a file inside changes it).
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

from parsers.errors import LogNotFoundError

__all__ = ["content_hash"]

_CHUNK = 1 << 20


def content_hash(path: str | Path) -> str:
    """SHA-256 (hex) of the file's bytes, read in 1 MiB chunks; of a folder's files for a bag folder.

    Raises
    ------
    parsers.errors.LogNotFoundError
        The file (or a file of the folder) cannot be read, or is not a regular file (a FIFO,
        socket or device: never opened).
    """
    p = Path(path)
    if p.is_dir():
        return _folder_hash(p)
    h = hashlib.sha256()
    _feed(h, p)
    return h.hexdigest()


def _feed(h: Any, path: Path) -> None:
    from parsers.sniff import require_regular_file  # here: the sniffer's import pulls numpy

    require_regular_file(path)  # never open a FIFO or a device: it would block or never end
    try:
        with open(path, "rb") as f:
            while chunk := f.read(_CHUNK):
                h.update(chunk)
    except OSError as exc:
        raise LogNotFoundError(path, f"cannot read the file ({exc.strerror or exc}).") from exc


def _folder_hash(folder: Path) -> str:
    h = hashlib.sha256(b"pio-inspect folder\0")
    files = sorted(f for f in folder.rglob("*") if f.is_file() and not f.name.startswith("."))
    for f in files:
        name = f.relative_to(folder).as_posix().encode("utf-8", "surrogateescape")
        h.update(len(name).to_bytes(8, "big") + name + f.stat().st_size.to_bytes(8, "big"))
        _feed(h, f)
    return h.hexdigest()
