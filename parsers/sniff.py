"""Recognise a log's format from its first bytes, never from its name.

Magic numbers (from each format's specification):

==============  ======================================================================
format          first bytes
==============  ======================================================================
ardupilot-bin   ``A3 95`` then a message id (FMT is ``80``)
mavlink-tlog    8-byte big-endian microsecond timestamp, then ``FE`` (v1) or ``FD`` (v2)
ulog            ``ULog`` followed by ``01 12 35``
mcap            ``89 4D 43 41 50 30 0D 0A`` (``\\x89MCAP0\\r\\n``)
rosbag1         ``#ROSBAG V2.0``
rosbag2         ``SQLite format 3\\0`` (a ``.db3``) or a folder with ``metadata.yaml``
csv             printable text whose first line holds a ``,`` ``;`` tab or ``|``
==============  ======================================================================
"""

from __future__ import annotations

import struct
from pathlib import Path

from .errors import EmptyLogError, LogNotFoundError, UnsupportedFormatError
from .record import LogFormat

__all__ = ["detect_format", "looks_like_tlog", "require_regular_file"]

_SNIFF_BYTES = 4096
# A tlog timestamp is microseconds since 1970: accept 1995 .. 2100.
_TLOG_MIN_US = 788_918_400 * 1_000_000
_TLOG_MAX_US = 4_102_444_800 * 1_000_000
# Simulators sometimes start the tlog clock at zero; accept small values too.
_TLOG_SMALL_US = 10 * 365 * 86_400 * 1_000_000


def looks_like_tlog(head: bytes) -> bool:
    """True when ``head`` starts like a MAVLink telemetry log (timestamp then a frame marker).

    A single valid-looking first frame is accepted when the file is that short; otherwise the
    second frame must follow the first one's declared length, so random bytes rarely pass.
    """
    for start in range(0, min(len(head) - 9, 256)):
        if _frame_at(head, start) and _frame_chain(head, start):
            return start == 0 or start < 64
    from ._tlog_sniff import has_valid_entry  # CRC check: non-MAVLink entries first, a cut frame

    return has_valid_entry(head)


def _frame_at(head: bytes, pos: int) -> bool:
    if pos + 9 > len(head):
        return False
    (stamp,) = struct.unpack_from(">Q", head, pos)
    plausible = _TLOG_MIN_US <= stamp <= _TLOG_MAX_US or stamp < _TLOG_SMALL_US
    return plausible and head[pos + 8] in (0xFE, 0xFD)


def _frame_len(head: bytes, pos: int) -> int | None:
    """Length of the tlog entry (timestamp + MAVLink frame) at ``pos``, or None if unreadable."""
    if pos + 10 > len(head):
        return None
    magic, plen = head[pos + 8], head[pos + 9]
    if magic == 0xFE:
        return 8 + 6 + plen + 2
    if pos + 11 > len(head):
        return None
    incompat = head[pos + 10]
    return 8 + 10 + plen + 2 + (13 if incompat & 0x01 else 0)


def _frame_chain(head: bytes, pos: int) -> bool:
    length = _frame_len(head, pos)
    if length is None:
        return False
    nxt = pos + length
    if nxt >= len(head) - 1:
        # The file (or the sniffed window) ends after the first frame.
        return nxt <= len(head) + 2 or len(head) < _SNIFF_BYTES
    return _frame_at(head, nxt)


def require_regular_file(path: str | Path) -> None:
    """Refuse, by its status and never by opening it, a path that is not an existing regular file.

    Opening a FIFO for reading blocks until a writer comes (forever, in a batch walk), and a device
    can be endless: every reader, the format sniffing and the content hash check here first.

    Raises
    ------
    LogNotFoundError
        The path does not exist, or is a FIFO, socket, device or folder.
    """
    p = Path(path)
    if not p.exists():
        raise LogNotFoundError(p, "no such file; check the path.")
    if not p.is_file():
        raise LogNotFoundError(p, "is not a regular file (a device, socket or pipe); give a log file.")


def detect_format(path: str | Path) -> LogFormat:
    """Return the format of the log at ``path`` from its content.

    Raises
    ------
    LogNotFoundError
        The path does not exist, is not a regular file or folder, or cannot be read.
    EmptyLogError
        The file is empty.
    UnsupportedFormatError
        The content matches no supported format.
    """
    p = Path(path)
    if p.is_dir():
        if (p / "metadata.yaml").is_file() or any(p.glob("*.db3")) or any(p.glob("*.mcap")):
            return "rosbag2"
        raise LogNotFoundError(p, "is a directory, not a log file; give the path of a log file.")
    require_regular_file(p)
    try:
        with p.open("rb") as fh:
            head = fh.read(_SNIFF_BYTES)
    except OSError as exc:
        raise LogNotFoundError(p, f"cannot be read ({exc.strerror or exc}).") from exc
    if not head:
        raise EmptyLogError(p, "the file is empty (0 bytes).")
    if head.startswith(b"\x89MCAP0\r\n"):
        return "mcap"
    if head.startswith(b"ULog\x01\x12\x35"):
        return "ulog"
    if head.startswith(b"#ROSBAG V2.0"):
        return "rosbag1"
    if head.startswith(b"SQLite format 3\x00"):
        return "rosbag2"
    if len(head) >= 3 and head[0] == 0xA3 and head[1] == 0x95:
        return "ardupilot-bin"
    if looks_like_tlog(head):
        return "mavlink-tlog"
    if _looks_like_csv(head):
        return "csv"
    raise UnsupportedFormatError(
        p,
        "the content matches no supported format (MAVLink tlog, ArduPilot DataFlash .bin, CSV, "
        f"MCAP, ROS 1/2 bag, ULog); first bytes are {head[:8].hex(' ')}.",
        offset=0,
    )


def _looks_like_csv(head: bytes) -> bool:
    """A header line (the first non-blank one) of printable UTF-8 text with a delimiter in it: a
    comma, a semicolon, a tab, or the ``|`` of an X-Plane Data.txt."""
    text = head.removeprefix(b"\xef\xbb\xbf")
    if b"\x00" in text:
        return False
    first = next((ln for ln in text.split(b"\n") if ln.strip()), b"")
    if not any(d in first for d in (b",", b";", b"\t", b"|")):
        return False
    try:
        line = first.decode("utf-8").rstrip("\r")
    except UnicodeDecodeError:
        return False
    return line.replace("\t", " ").isprintable()
