"""The tlog walk of clean stretches in numpy: entries found by following their length chain.

In a stretch without damage every entry starts where the previous one ends, so the walk of
:mod:`parsers._tlog_scan` (rule 2 and 3, in sync) needs no byte-by-byte search: every byte that could
be a frame marker (``FE``/``FD`` eight bytes after a possible entry start) is a *candidate*, each
candidate's declared length points at the next candidate, and the entries of the stretch are the
candidates reached from its first entry. That chain is found by pointer doubling (about 20 numpy
gathers for a chunk, whatever its size); the CRCs of the entries on it are then checked all at once,
with the CRC written as a sum over the bytes (X.25 is linear over GF(2), so a byte ``b`` that is
followed by ``k`` more bytes adds ``G[k, b]`` to the register, one table lookup).

:func:`walk_clean` stops at the first entry the in-sync walk would not keep (bad marker, CRC, flags,
an unknown id that does not chain, a frame cut by the chunk): from there the compiled walker of
:mod:`parsers._mavlink_kernels` takes over, with the same state, so that damaged files keep exactly
the recovery of before. Files without damage never load numba.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numpy.lib.stride_tricks import sliding_window_view

__all__ = ["ChainWalk", "CrcTerms", "walk_clean"]

# The code an entry gets in the walk's output (the same codes as the compiled walker).
_OK, _UNKNOWN = 0, 1
_MIN_ENTRY = 16  # timestamp 8 + MAVLink 1 frame with an empty payload 8
_PAD = 32  # zero bytes after a chunk, so header bytes of a candidate near its end can be read
_LONGEST_CRC_RUN = 10 + 255  # MAVLink 2 header after the marker 9 + payload 255 + crc_extra 1


class CrcTerms:
    """The X.25 CRC as a sum over byte pairs (the register is linear over GF(2)).

    A byte ``b`` followed by ``k`` more bytes adds ``G[k, b]`` to the register (``G[0]`` is the usual
    byte table of the reflected polynomial 0x8408, ``G[k + 1, b] = G[k, b] >> 8 ^ G[0, G[k, b] & 0xFF]``)
    and the initial 0xFFFF becomes :attr:`init` ``[n]`` after ``n`` bytes: the CRC of ``d[0..n-1]`` is
    ``init[n] ^ G[n-1, d[0]] ^ ... ^ G[0, d[n-1]]``. :meth:`pair` folds two neighbouring bytes into one
    lookup of 65,536 entries.

    Parameters
    ----------
    byte_table
        ``G[0]``, the 256-entry table.
    """

    def __init__(self, byte_table: npt.NDArray[np.int64]) -> None:
        t0 = byte_table.astype(np.int64) & 0xFFFF
        g = np.zeros((_LONGEST_CRC_RUN + 1, 256), dtype=np.int64)
        g[0] = t0
        for k in range(1, g.shape[0]):
            prev = g[k - 1]
            g[k] = (prev >> 8) ^ t0[prev & 0xFF]
        self.byte_terms: npt.NDArray[np.uint16] = g.astype(np.uint16)
        init = [0xFFFF]
        for _ in range(_LONGEST_CRC_RUN + 1):
            c = init[-1]
            init.append((c >> 8) ^ int(t0[c & 0xFF]))
        self.init = init
        self._pairs: dict[int, npt.NDArray[np.uint16]] = {}

    def pair(self, q: int) -> npt.NDArray[np.uint16]:
        """The table of the two bytes followed by ``2 q`` more, indexed by them read as ``<u2``."""
        table = self._pairs.get(q)
        if table is None:
            word = np.arange(65536)
            first, second = self.byte_terms[2 * q + 1], self.byte_terms[2 * q]
            table = first[word & 0xFF] ^ second[word >> 8]
            self._pairs[q] = table
        return table


@dataclass(frozen=True)
class ChainWalk:
    """What :func:`walk_clean` found in one chunk.

    Attributes
    ----------
    offset, rx_us, kind, head
        The kept entries, as the compiled walker gives them: file offset, receive time [us], code
        (0 valid, 1 unknown id) and the rows (id, system, component, sequence, CRC, payload offset in
        the chunk, payload length).
    stop
        Where in the chunk the walk stopped (a chunk offset).
    handover
        True when the entry at ``stop`` is one the in-sync walk would not keep: the compiled walker
        continues from there. False when the chunk is done (``stop`` is where the next chunk starts,
        or the end of the file).
    truncated
        On the last chunk: ``stop`` is the start of fewer bytes than the shortest entry.
    """

    offset: npt.NDArray[np.int64]
    rx_us: npt.NDArray[np.uint64]
    kind: npt.NDArray[np.uint8]
    head: npt.NDArray[np.int64]
    stop: int
    handover: bool
    truncated: bool = False


def _follow(nxt: npt.NDArray[np.int64], sentinel: int) -> npt.NDArray[np.int64]:
    """The nodes reached from node 0 through ``nxt`` (``sentinel`` ends the chain), in order.

    Pointer doubling: after round ``r`` the path holds its first ``2**r`` nodes and ``jump`` leads
    ``2**r`` nodes on.
    """
    jump = np.append(nxt, sentinel)
    path = np.zeros(1, dtype=np.int64)
    while path[-1] != sentinel:
        path = np.concatenate((path, jump[path]))
        jump = jump[jump]
    return path[: int(np.argmax(path == sentinel))]


def walk_clean(
    buf: npt.NDArray[np.uint8],
    start: int,
    base: int,
    final: bool,
    margin: int,
    extra_table: npt.NDArray[np.int16],
    terms: CrcTerms,
) -> ChainWalk:
    """Walk the chunk ``buf`` from ``start`` (in sync) as far as every entry is one the walk keeps.

    Parameters
    ----------
    buf
        The chunk's bytes; ``base`` is the file offset of ``buf[0]``.
    start
        Where the walk starts in the chunk (an entry boundary, in sync).
    final
        Whether the chunk ends the file. Otherwise entries are walked only while they start at
        least ``margin`` bytes before the chunk's end (as the compiled walker does).
    extra_table
        ``crc_extra`` per message id, -1 for ids the dialect does not know.
    terms
        The CRC's tables.
    """
    n = int(buf.size)
    limit = n if final else n - margin  # the last entry start walked here
    # candidates: a marker 8 bytes on, and the two header bytes that give the length readable
    marker = buf[start + 8 : n - 2]
    cand = np.flatnonzero((marker - np.uint8(0xFD)) <= 1) + start  # FD or FE (uint8 wraps)
    if cand.size == 0 or cand[0] != start:
        return _finish(_nothing(start), start, n, final, limit)
    # each candidate's entry length, and the candidate it chains to
    three = sliding_window_view(buf, 3)[cand + 8]
    v2 = three[:, 0] == 0xFD
    length = three[:, 1].astype(np.int64) + np.where(v2, 20 + 13 * (three[:, 2] & 1), 16)
    nxt_pos = cand + length
    at = np.minimum(np.searchsorted(cand, nxt_pos), cand.size - 1)
    nxt = np.where(cand[at] == nxt_pos, at, cand.size)
    path = _follow(nxt, cand.size)
    pos = cand[path]
    # the entries the chain reaches that fit in the chunk (the first that does not is a miss)
    span = nxt_pos[path]
    fits = (span <= n) & (pos + np.where(v2[path], 18, 16) <= n) & (pos <= limit)
    cut = int(np.argmin(fits)) if not fits.all() else pos.size
    path, pos, span = path[:cut], pos[:cut], span[:cut]
    if (int(pos[-1]) if pos.size else 0) + 18 > n:  # a short MAVLink 1 entry ends the file
        head_bytes = np.concatenate((buf, np.zeros(18, np.uint8)))
    else:
        head_bytes = buf
    h = sliding_window_view(head_bytes, 18)[pos]  # timestamp 8, marker and header 10 per entry
    v2 = h[:, 8] == 0xFD
    plen = h[:, 9].astype(np.int64)
    hdr = np.where(v2, 10, 6)
    flags_ok = ~v2 | ((h[:, 10] & 0xFE) == 0)
    msgid = np.where(
        v2,
        h[:, 15].astype(np.int64) | (h[:, 16].astype(np.int64) << 8) | (h[:, 17].astype(np.int64) << 16),
        h[:, 13],
    )
    extra = extra_table[np.minimum(msgid, extra_table.size - 1)].astype(np.int64)
    extra[msgid >= extra_table.size] = -1
    known = extra >= 0
    crc_at = pos + 8 + hdr + plen
    crc_field = buf[crc_at].astype(np.int64) | (buf[crc_at + 1].astype(np.int64) << 8)
    check = flags_ok & known
    good = np.zeros(pos.size, dtype=bool)
    good[check] = _crc_matches(
        buf, pos[check], hdr[check], plen[check], extra[check], crc_field[check], terms
    )
    # an unknown id is kept when the next entry starts with a marker, or the file ends right after it
    chained = (nxt[path] < cand.size) | (final & (span == n))
    good |= flags_ok & ~known & chained
    m = int(np.argmin(good)) if not good.all() else pos.size
    if m < cut:
        stop = int(pos[m])
    elif cut < path.size or not pos.size:
        stop = int(cand[path[cut]]) if cut < path.size else start
    else:
        stop = int(span[-1])
    h, pos, v2 = h[:m], pos[:m], v2[:m]
    head = np.empty((m, 7), dtype=np.int64)
    head[:, 0] = msgid[:m]
    head[:, 1] = np.where(v2, h[:, 13], h[:, 11])
    head[:, 2] = np.where(v2, h[:, 14], h[:, 12])
    head[:, 3] = np.where(v2, h[:, 12], h[:, 10])
    head[:, 4] = crc_field[:m]
    head[:, 5] = pos + 8 + hdr[:m]
    head[:, 6] = plen[:m]
    rx = np.ascontiguousarray(h[:, :8]).view(">u8").reshape(-1).astype(np.uint64)
    kind = np.where(known[:m], _OK, _UNKNOWN).astype(np.uint8)
    return _finish(ChainWalk(pos + base, rx, kind, head, stop, handover=True), stop, n, final, limit)


def _nothing(start: int) -> ChainWalk:
    return ChainWalk(
        np.zeros(0, np.int64),
        np.zeros(0, np.uint64),
        np.zeros(0, np.uint8),
        np.zeros((0, 7), np.int64),
        start,
        handover=True,
    )


def _finish(walk: ChainWalk, stop: int, n: int, final: bool, limit: int) -> ChainWalk:
    """Decide whether the compiled walker must continue at ``stop``."""
    if not final and stop > limit:
        return ChainWalk(walk.offset, walk.rx_us, walk.kind, walk.head, stop, handover=False)
    if final and stop + _MIN_ENTRY > n:
        return ChainWalk(
            walk.offset, walk.rx_us, walk.kind, walk.head, stop, handover=False, truncated=stop < n
        )
    return ChainWalk(walk.offset, walk.rx_us, walk.kind, walk.head, stop, handover=True)


def _crc_matches(
    buf: npt.NDArray[np.uint8],
    pos: npt.NDArray[np.int64],
    hdr: npt.NDArray[np.int64],
    plen: npt.NDArray[np.int64],
    extra: npt.NDArray[np.int64],
    crc_field: npt.NDArray[np.int64],
    terms: CrcTerms,
) -> npt.NDArray[np.bool_]:
    """Whether each frame's X.25 CRC (header after the marker, payload, ``crc_extra``) matches.

    Frames are grouped by the number of bytes under their CRC before ``crc_extra``; a group's bytes
    form a matrix (a frame a row) read two bytes at a time, each pair looked up in
    :meth:`CrcTerms.pair`. An odd count starts one byte early, at the frame's marker, whose term is
    taken off again; ``crc_extra`` is folded in last.
    """
    count = hdr + plen - 1  # bytes under the CRC before crc_extra
    first = pos + 9 - (count & 1)
    order = np.argsort(count.astype(np.uint16), kind="stable")
    sizes = np.bincount(count)
    counts = np.flatnonzero(sizes)
    bounds = np.concatenate(([0], np.cumsum(sizes[counts])))
    crc = np.empty(pos.size, dtype=np.uint16)
    g = terms.byte_terms
    windows: dict[int, npt.NDArray[np.uint8]] = {}
    for c, lo, hi in zip(counts.tolist(), bounds[:-1].tolist(), bounds[1:].tolist(), strict=True):
        rows = order[lo:hi]
        half = (c + 1) // 2
        window = windows.get(half)
        if window is None:
            window = windows[half] = sliding_window_view(buf, 2 * half)
        start = first[rows]
        pairs = window[start].view("<u2").T.copy()
        acc = np.full(rows.size, terms.init[c], dtype=np.uint16)
        if c & 1:
            acc ^= g[c][buf[start]]  # the marker is not under the CRC
        for j in range(half):
            acc ^= terms.pair(half - 1 - j).take(pairs[j])
        crc[rows] = acc
    crc = (crc >> 8) ^ g[0][(crc ^ extra.astype(np.uint16)) & 0xFF]  # then crc_extra
    ok: npt.NDArray[np.bool_] = crc == crc_field
    return ok
