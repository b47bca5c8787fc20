"""MAVLink frames out of a byte stream: framing, checksum, and decoding of the messages watched.

:class:`FrameSplitter` takes bytes as they arrive (a socket's reads or datagrams, a serial port's
bursts) and returns the complete frames, MAVLink 1 (``0xFE``) or 2 (``0xFD``, signed or not), whose
X.25 checksum (with the dialect's ``crc_extra``, :func:`x25`) is right.
Bytes that are not a valid frame are skipped one at a time until the next start marker and counted
(:class:`FrameCounts`); a candidate frame of a message id the dialect does not know cannot be
checked and is treated the same way (its start byte skipped), so that noise which happens to look
like a header never swallows the real frame behind it. On a datagram link, a frame cut off at the end of a datagram is dropped (counted as
truncated) rather than joined to the next datagram.

On a byte stream (TCP, a serial port) the first bytes are usually the rest of a frame the sender
was sending when the link opened: a port's backlog begins wherever the sender's buffer does.
Until the first valid frame such bytes are counted as garbage only, not as a bad checksum or an
unknown id, even where a byte of them (a checksum byte of 0xFE, say) looks like a start marker
and the candidate behind it fails its checksum. Measured on Betaflight's TCP port, 2.9% of cut
points in its stream do that; pymavlink's parser rejects the same candidates.

:func:`decode` unpacks the payload of a message the watcher reads with pymavlink's own ``struct``
layout of the ardupilotmega dialect (MAVLink 2 payloads lose their trailing zero bytes and MAVLink 1
frames lack the extension fields: both are zero-padded first).
"""

from __future__ import annotations

import binascii
import functools
import struct
from dataclasses import dataclass
from typing import Any, NamedTuple

from parsers._mavlink_dialect import crc_extra_table, dialect

__all__ = ["MAX_FRAME_BYTES", "WATCHED", "Frame", "FrameCounts", "FrameSplitter", "decode", "x25"]

#: Messages :func:`decode` unpacks.
WATCHED: tuple[str, ...] = (
    "HEARTBEAT",
    "ATTITUDE",
    "RC_CHANNELS",
    "RC_CHANNELS_RAW",
    "SERVO_OUTPUT_RAW",
    "PARAM_VALUE",
    "STATUSTEXT",
    "ATTITUDE_TARGET",
    "EXTENDED_SYS_STATE",
)
_V1, _V2 = 0xFE, 0xFD
_BUFFER_LIMIT = 1 << 20  # bytes kept waiting for the rest of a frame on a byte stream
#: The longest MAVLink frame: a MAVLink 2 header (10), a 255-byte payload, the checksum (2) and a
#: signature (13). [bytes]
MAX_FRAME_BYTES = 10 + 255 + 2 + 13


#: Each byte with its bits reversed.
_REVERSED = bytes(int(f"{i:08b}"[::-1], 2) for i in range(256))


def x25(data: bytes, extra: int = -1) -> int:
    """MAVLink's X.25 checksum of ``data`` (then ``extra`` when >= 0).

    The reflected CRC-16 (polynomial 0x8408, start 0xFFFF) is the standard library's CCITT CRC
    (:func:`binascii.crc_hqx`, polynomial 0x1021, most significant bit first) of the bit-reversed
    bytes, read back bit-reversed; in C, so a frame costs about a microsecond. (The file reader's
    compiled :func:`parsers._mavlink_fast.x25_crc` computes the same; a test holds them equal.)
    """
    crc = binascii.crc_hqx(data.translate(_REVERSED), 0xFFFF)
    if extra >= 0:
        crc = binascii.crc_hqx(_REVERSED[extra : extra + 1], crc)
    return (_REVERSED[crc & 0xFF] << 8) | _REVERSED[crc >> 8]


class Frame(NamedTuple):
    """One checked frame (immutable; a named tuple, which a stream makes a hundred thousand times
    faster than a frozen dataclass would be made).

    Attributes
    ----------
    msgid, sysid, compid, seq
        Header fields.
    version
        1 or 2.
    payload
        The payload as sent (MAVLink 2 may have trimmed trailing zeros).
    raw
        The whole frame, for recording.
    """

    msgid: int
    sysid: int
    compid: int
    seq: int
    version: int
    payload: bytes
    raw: bytes


@dataclass
class FrameCounts:
    """What the splitter has seen so far (a running tally, not frozen).

    Attributes
    ----------
    frames
        Frames with a valid checksum.
    garbage_bytes
        Bytes skipped because no valid frame started there.
    bad_checksum
        Candidate frames whose checksum was wrong (each also skipped as garbage); on a byte
        stream, from its first valid frame on (see the module docstring).
    unknown_id
        Candidate frames of message ids the dialect does not know (unchecked; their start byte
        skipped as garbage); on a byte stream, from its first valid frame on.
    truncated
        Frames cut off at the end of a datagram.
    leading_bytes
        Of ``garbage_bytes``, those before the first valid frame of a byte stream, where they are
        at most one frame long (:data:`MAX_FRAME_BYTES`): the rest of a frame the sender was
        sending when the link opened, not damage.
    """

    frames: int = 0
    garbage_bytes: int = 0
    bad_checksum: int = 0
    unknown_id: int = 0
    truncated: int = 0
    leading_bytes: int = 0

    @property
    def damaged(self) -> int:
        """Candidate frames rejected (bad checksum, unknown id, truncated)."""
        return self.bad_checksum + self.unknown_id + self.truncated

    def skipped(self) -> dict[str, int]:
        """What was skipped as damage, by kind, for the exit status and the ``damaged`` link event:
        garbage bytes but the leading ones, bad checksums and truncated frames (a frame of a
        message outside the dialect, ``unknown_id``, is not damaged). [-]"""
        return {
            "garbage bytes": self.garbage_bytes - self.leading_bytes,
            "bad checksums": self.bad_checksum,
            "truncated frames": self.truncated,
        }

    def to_dict(self) -> dict[str, int]:
        return {
            "frames": self.frames,
            "garbage_bytes": self.garbage_bytes,
            "bad_checksum": self.bad_checksum,
            "unknown_id": self.unknown_id,
            "truncated": self.truncated,
            "leading_bytes": self.leading_bytes,
        }


class FrameSplitter:
    """Incremental MAVLink framing (see module docstring)."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self._extra = crc_extra_table().tolist()
        self.counts = FrameCounts()
        #: False until the first valid frame: on a byte stream the bytes before it are the rest of
        #: a frame sent before the link opened.
        self._in_step = False

    def feed(self, data: bytes, *, datagram: bool = False) -> list[Frame]:
        """Add ``data``; return the frames completed by it, in order.

        Parameters
        ----------
        data
            The bytes received.
        datagram
            True when ``data`` is one whole datagram: a frame cut off at its end is dropped.
        """
        self._buf += data
        # one copy per call: its slices are the frames' bytes at once (a bytearray's would be
        # copied twice)
        buf = bytes(self._buf)
        out: list[Frame] = []
        pos = 0
        n = len(buf)
        counts = self.counts
        while True:
            if pos < n and (buf[pos] == _V1 or buf[pos] == _V2):
                start = pos  # the usual case: the next frame right behind the last one
            else:
                a = buf.find(b"\xfe", pos)
                b = buf.find(b"\xfd", pos)
                start = min(a if a >= 0 else n, b if b >= 0 else n)
            counts.garbage_bytes += start - pos
            pos = start
            if pos >= n:
                break
            marker = buf[pos]
            head = 6 if marker == _V1 else 10
            if n - pos < head:
                break
            plen = buf[pos + 1]
            if marker == _V1:
                msgid = buf[pos + 5]
                length = head + plen + 2
            else:
                msgid = buf[pos + 7] | (buf[pos + 8] << 8) | (buf[pos + 9] << 16)
                length = head + plen + 2 + (13 if buf[pos + 2] & 1 else 0)
            if n - pos < length:
                break
            extra = self._extra[msgid] if msgid < len(self._extra) else -1
            if extra < 0:  # cannot be checked: most likely noise that looks like a header
                counts.unknown_id += int(datagram or self._in_step)
                counts.garbage_bytes += 1
                pos += 1
                continue
            crc_end = pos + head + plen
            crc = buf[crc_end] | (buf[crc_end + 1] << 8)
            if x25(buf[pos + 1 : crc_end], extra) != crc:
                counts.bad_checksum += int(datagram or self._in_step)
                counts.garbage_bytes += 1
                pos += 1
                continue
            raw = buf[pos : pos + length]
            if marker == _V1:
                out.append(Frame(msgid, raw[3], raw[4], raw[2], 1, raw[6 : 6 + plen], raw))
            else:
                out.append(Frame(msgid, raw[5], raw[6], raw[4], 2, raw[10 : 10 + plen], raw))
            counts.frames += 1
            if not (datagram or self._in_step) and counts.garbage_bytes <= MAX_FRAME_BYTES:
                counts.leading_bytes = counts.garbage_bytes  # the rest of one frame
            self._in_step = True
            pos += length
        rest = n - pos
        if datagram and rest:
            counts.truncated += 1
            counts.garbage_bytes += rest
            pos = n
        elif rest > _BUFFER_LIMIT:
            counts.garbage_bytes += rest
            pos = n
        del self._buf[:pos]
        return out


@functools.cache
def _layout(
    msgid: int,
) -> tuple[struct.Struct, dict[str, int | slice], tuple[str, ...] | None] | None:
    """The payload's unpacker, each field's place in what it unpacks, and the field names in
    that order where every field is one value (then the fields are those names zipped with the
    values)."""
    cls = dialect().mavlink_map.get(msgid)
    if cls is None:
        return None
    types = dict(zip(cls.fieldnames, cls.fieldtypes, strict=True))
    index: dict[str, int | slice] = {}
    i = 0
    # array_lengths follows the wire order; a char array is one string, other arrays n values
    for name, n in zip(cls.ordered_fieldnames, cls.array_lengths, strict=True):
        if n > 0 and types[name] != "char":
            index[name] = slice(i, i + n)
            i += n
        else:
            index[name] = i
            i += 1
    plain = all(isinstance(v, int) for v in index.values()) and i == len(index)
    return cls.unpacker, index, tuple(index) if plain else None


@functools.cache
def watched_ids() -> dict[int, str]:
    """Message id -> name of :data:`WATCHED`."""
    mav = dialect()
    return {int(getattr(mav, f"MAVLINK_MSG_ID_{name}")): name for name in WATCHED}


def decode(frame: Frame) -> dict[str, Any] | None:
    """The fields of a frame's payload by name (None for a message id the dialect lacks)."""
    layout = _layout(frame.msgid)
    if layout is None:
        return None
    unpacker, index, names = layout
    payload, size = frame.payload, unpacker.size
    if len(payload) != size:
        payload = payload[:size].ljust(size, b"\0")
    values = unpacker.unpack(payload)
    if names is not None:
        return dict(zip(names, values, strict=False))  # the layout's names: one per value
    return {name: values[i] for name, i in index.items()}
