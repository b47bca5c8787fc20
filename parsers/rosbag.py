"""ROS 1 bags (``.bag``) and ROS 2 bags (a folder, a ``.db3``), read with rosbags' AnyReader.

=====================================  =============================================================
input                                  how it is read
=====================================  =============================================================
``.bag`` (``#ROSBAG V2.0``)            AnyReader; types come from the definitions the bag embeds
``.db3`` file                          AnyReader with the ROS 2 Humble typestore plus the types
                                       shipped in ``parsers/msg_defs/`` (px4_msgs: PX4 v1.14,
                                       v1.15, main and v1.13 layouts, chosen by each topic's
                                       message size, see :mod:`parsers._px4_defs`)
folder with ``metadata.yaml``          its ``relative_file_paths``: ``.db3`` with AnyReader,
                                       ``.mcap`` with this project's MCAP walk
                                       (:mod:`parsers.mcap_log`), which reads the schemas the file
                                       carries; the counts are compared with the metadata's
folder without (or with a broken)      the folder's ``*.mcap`` or ``*.db3`` files in name order, with
``metadata.yaml``                      a diagnostic
=====================================  =============================================================

Topic profiles (by message type) and ``--map`` (``source = "/topic.field"``) are
:mod:`parsers.ros_profiles`; clocks and segments are :mod:`parsers._ros_assemble`. The bag's time
of each message is the log time; header stamps are kept as well.

Traps
-----
- rosbags reads nothing from a cut or damaged ``.bag`` or ``.db3`` (the index or the sqlite pages
  are gone): a ``.bag`` is then read by the linear walk of :mod:`parsers._bag1_walk` (what precedes
  and follows the damage is kept, inside bz2 / lz4 chunks too: their intact blocks); a ``.db3`` by
  :mod:`parsers._db3_salvage` (sqlite's rows up to the first damaged page, then every table leaf
  page that parses, after the damage too; without any topics row, one error naming the file).
- rosbags merges the connections in time order, so a bag's clock steps cannot be seen in file
  order; an MCAP's can.
- rosbags 0.11 yields no message from ``mcap/talker`` through its metadata.yaml (the MCAP channel
  ids differ from the metadata's topic order); reading the MCAP directly yields all 20.
"""

from __future__ import annotations

import dataclasses
import sqlite3
import struct
from collections.abc import Iterable
from pathlib import Path, PurePosixPath, PureWindowsPath
from typing import TYPE_CHECKING, Any

import apsw  # rosbags' own sqlite binding (a rosbags dependency): its errors escape AnyReader
import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.interfaces import MessageDefinitionFormat
from rosbags.rosbag1 import ReaderError as Bag1Error
from rosbags.rosbag2 import ReaderError as Bag2Error
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.base import TypesysError
from ruamel.yaml import YAML
from ruamel.yaml.error import YAMLError

from ._bag1_walk import Bag1Connection, walk_bag1
from ._db3_salvage import Db3Topic, salvage_db3
from ._px4_defs import LayoutChooser, Px4Layout, payload_matches, px4_layouts
from ._ros_assemble import TopicStream, assemble
from .errors import CorruptLogError, EmptyLogError, LogNotFoundError
from .mcap_log import DECODE_ERRORS, read_mcap_files
from .record import Diagnostic, LogFormat, LogRecord
from .ros_profiles import (
    field_value,
    parse_field_path,
    profile_for,
    split_source,
)

if TYPE_CHECKING:
    from . import ReadOptions

__all__ = ["MSG_DEFS", "read_rosbag", "shipped_types"]

#: Message definitions the project ships, for types not in rosbags' typestores.
MSG_DEFS = Path(__file__).resolve().parent / "msg_defs"
#: What deserialising one damaged message may raise: the generic decoder errors, plus rosbags' own
#: (its generated ROS 1 decoders raise SerdeError, AnyReader wraps them in AnyReaderError).
_MESSAGE_ERRORS: tuple[type[BaseException], ...] = (*DECODE_ERRORS, SerdeError, AnyReaderError)
_BAG_ERRORS = (
    AnyReaderError,
    Bag1Error,
    Bag2Error,
    sqlite3.Error,
    OSError,
    struct.error,
    KeyError,
    ValueError,  # a corrupt index offset: "cannot fit int into an offset-sized integer"; bad UTF-8
    AssertionError,  # rosbags 0.11 checks a ROS 1 index record's size with assert (a zeroed index)
    apsw.Error,  # a damaged .db3 page met while rosbags iterates the messages (CorruptError)
    RuntimeError,  # lz4's decompressor on a damaged .bag chunk (rosbags does not wrap it)
)
_STAMP = (("header", "stamp", "sec"), ("header", "stamp", "nanosec"))
_BATCH = 4096


def shipped_types() -> dict[str, Any]:
    """Types defined by ``parsers/msg_defs/<package>/[msg/]<Name>.msg``, keyed ``package/msg/Name``."""
    out: dict[str, Any] = {}
    for f in sorted(MSG_DEFS.glob("*/*.msg")):
        out.update(get_types_from_msg(f.read_text(encoding="utf-8"), f"{f.parent.name}/msg/{f.stem}"))
    for f in sorted(MSG_DEFS.glob("*/msg/*.msg")):
        pkg = f.parent.parent.name
        out.update(get_types_from_msg(f.read_text(encoding="utf-8"), f"{pkg}/msg/{f.stem}"))
    return out


def _px4_note(col: _Collect) -> Diagnostic:
    sizes = ", ".join(f"{lay.body_size_bytes + 4} ({lay.label})" for lay in col.layouts)
    return Diagnostic(
        "note",
        f"{col.stream.topic}: its {col.stream.type_name} messages are {col.first_size} bytes, none "
        f"of the px4_msgs layouts this project ships: {sizes}; the bag carries no definition of "
        "its own, so the topic was skipped rather than decoded with the wrong layout (record with "
        "a rosbag2 that stores definitions, Iron or later, or as MCAP).",
        count=col.wrong,
        damage=False,
    )


def _undefined(topic: str, msgtype: str, profiled: bool) -> Diagnostic:
    """The note for a topic whose type neither the bag nor this project defines (not damage)."""
    why = (
        " (a profile reads it: its signals are missing from this record; record with a rosbag2 "
        "that stores definitions, Iron or later, or as MCAP)"
        if profiled
        else ""
    )
    return Diagnostic(
        "note",
        f"{topic}: type {msgtype} is in no typestore and the bag carries no definition of it; its "
        f"messages are counted but not read{why}.",
        damage=False,
    )


def _typestore() -> Any:
    store = get_typestore(Stores.ROS2_HUMBLE)
    missing = {k: v for k, v in shipped_types().items() if k not in store.fielddefs}
    if missing:
        store.register(missing)
    return store


def _metadata(folder: Path) -> tuple[dict[str, Any] | None, str]:
    meta = folder / "metadata.yaml"
    if not meta.is_file():
        return None, "has no metadata.yaml"
    try:
        data = YAML(typ="safe").load(meta.read_text(encoding="utf-8", errors="replace"))
        info = data["rosbag2_bagfile_information"]
        if not isinstance(info, dict):
            raise TypeError("rosbag2_bagfile_information is not a mapping")
    except (YAMLError, KeyError, TypeError) as exc:
        return None, f"has a metadata.yaml that cannot be read ({type(exc).__name__})"
    return info, ""


def _inside(folder: Path, entry: str) -> Path:
    """``folder / entry``, refused when the entry is absolute or climbs out with ``..``.

    A bag's files live in its folder: a metadata.yaml naming ``../elsewhere/secret.db3`` or
    ``/etc/passwd`` is refused rather than read (the check is on the name, so a file inside the
    folder that is a symbolic link still reads).
    """
    pure = PurePosixPath(entry.replace("\\", "/"))
    if pure.is_absolute() or PureWindowsPath(entry).drive or ".." in pure.parts:
        raise CorruptLogError(
            folder,
            f"metadata.yaml lists {entry!r} in relative_file_paths, a path outside the bag's "
            "folder; a bag's files must be inside it. Nothing was read: fix or remove that entry "
            "(without metadata.yaml the folder's own .mcap or .db3 files are read).",
        )
    return folder / pure


def _files(folder: Path, info: dict[str, Any] | None) -> list[Path]:
    if info is not None:
        rel = info.get("relative_file_paths") or []
        if not isinstance(rel, list):
            rel = [rel]
        named = [_inside(folder, str(r)) for r in rel]
        files = [f for f in named if f.is_file()]
        if files:
            return files
    return sorted(folder.glob("*.mcap")) or sorted(folder.glob("*.db3"))


def read_rosbag(path: str | Path, options: ReadOptions) -> LogRecord:
    """Read a ROS 1 ``.bag``, a ROS 2 ``.db3`` or a rosbag2 folder into a :class:`LogRecord`.

    Raises
    ------
    LogError
        The bag cannot be opened or read (the message names the file), or ``--map`` is invalid.
    """
    p = Path(path)
    name = str(path)
    if not p.exists():
        raise LogNotFoundError(p, "no such file or folder; check the path.")
    extra: list[Diagnostic] = []
    if p.is_dir():
        info, why = _metadata(p)
        files = _files(p, info)
        if not files:
            raise EmptyLogError(p, "the folder holds no .mcap or .db3 file.")
        if info is None:
            extra.append(
                Diagnostic(
                    "note",
                    f"the folder {why}; its {len(files)} file(s) were read in name order "
                    f"({', '.join(f.name for f in files[:5])}).",
                    count=len(files),
                    damage=False,
                )
            )
        if files[0].suffix == ".mcap":
            rec = read_mcap_files(files, "rosbag2", options, name=name, extra=extra)
            return _compare_counts(rec, info)
        return _read_any(files, "rosbag2", options, name, extra)
    fmt: LogFormat = "rosbag1" if p.suffix == ".bag" or _is_bag1(p) else "rosbag2"
    return _read_any([p], fmt, options, name, extra)


def _is_bag1(p: Path) -> bool:
    with p.open("rb") as fh:
        return fh.read(13) == b"#ROSBAG V2.0\n"


def _compare_counts(rec: LogRecord, info: dict[str, Any] | None) -> LogRecord:
    if info is None:
        return rec
    try:
        declared = int(info.get("message_count", -1))
    except (TypeError, ValueError):
        return rec
    found = sum(rec.message_counts.values())
    if declared < 0 or declared == found:
        return rec
    diag = Diagnostic(
        "note",
        f"metadata.yaml declares {declared} messages; the files hold {found} (the files were read).",
        count=abs(declared - found),
        damage=False,
    )
    return dataclasses.replace(rec, diagnostics=(*rec.diagnostics, diag))


def _wanted(options: ReadOptions) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    if options.mapping is not None:
        for sm in options.mapping.signals.values():
            try:
                topic, fpath = split_source(sm.source)
            except ValueError:
                continue
            out.setdefault(topic, []).append(fpath)
    return out


def _stamp(msg: object) -> int:
    sec = field_value(msg, _STAMP[0])
    nsec = field_value(msg, _STAMP[1])
    if np.isnan(sec) or np.isnan(nsec):
        return -1
    return int(sec) * 1_000_000_000 + int(nsec)


class _Collect:
    def __init__(self, stream: TopicStream) -> None:
        self.stream = stream
        self.tokens = [parse_field_path(c) for c in stream.columns]
        self.rows: list[list[float]] = []
        self.seq: list[int] = []
        self.log: list[int] = []
        self.stamp: list[int] = []
        self.bad = 0
        #: The shipped px4_msgs layouts a bag without definitions is decoded with, the chooser
        #: shared by the bag's topics, and the layout chosen from the first message's size.
        self.layouts: tuple[Px4Layout, ...] = ()
        self.chooser = LayoutChooser()
        self.layout: Px4Layout | None = None
        self.checked = False
        self.skipped = False
        self.first_size = 0
        self.wrong = 0

    def fits(self, raw: bytes | memoryview) -> bool:
        """False (and counted) for a message that does not have the shipped layout's size."""
        if not self.layouts:
            return True
        if not self.checked:
            self.checked = True
            self.first_size = len(raw)
            self.layout = self.chooser.choose(self.stream.topic, self.layouts, raw)
            self.skipped = self.layout is None
        ok = self.layout is not None and payload_matches(raw, self.layout.body_size_bytes)
        if not ok:
            self.wrong += 1
        return ok

    def add(self, seq: int, t_ns: int, msg: object) -> None:
        self.rows.append([field_value(msg, t) for t in self.tokens])
        self.seq.append(seq)
        self.log.append(t_ns)
        self.stamp.append(_stamp(msg))
        if len(self.rows) >= _BATCH:
            self.flush()

    def flush(self) -> None:
        if not self.rows:
            return
        arr = np.asarray(self.rows, dtype=np.float64).reshape(len(self.rows), len(self.tokens))
        self.stream.add(
            np.asarray(self.seq, dtype=np.int64),
            np.asarray(self.log, dtype=np.int64),
            np.asarray(self.stamp, dtype=np.int64),
            {c: arr[:, j] for j, c in enumerate(self.stream.columns)},
        )
        self.rows, self.seq, self.log, self.stamp = [], [], [], []


def _read_any(
    files: list[Path], fmt: LogFormat, options: ReadOptions, name: str, extra: list[Diagnostic]
) -> LogRecord:
    wanted = _wanted(options)
    streams: dict[str, TopicStream] = {}
    collectors: dict[int, _Collect] = {}
    chooser = LayoutChooser()
    counts: dict[str, int] = {}
    types: dict[str, str] = {}
    diags = list(extra)
    seq = 0
    try:
        store = _typestore()
    except TypesysError as exc:  # a shipped definition is broken: a bug, reported plainly
        raise CorruptLogError(MSG_DEFS, f"a shipped message definition is invalid: {exc}.") from exc
    try:
        with AnyReader(files, default_typestore=store) as reader:
            for conn in reader.connections:
                counts[conn.topic] = counts.get(conn.topic, 0) + int(conn.msgcount)
                types.setdefault(conn.topic, conn.msgtype)
                prof = profile_for(conn.msgtype)
                cols = list(prof.columns) if prof is not None else []
                cols += [c for c in wanted.get(conn.topic, []) if c not in cols]
                if not cols:
                    continue
                bare = conn.msgdef.format == MessageDefinitionFormat.NONE
                layouts = _shipped_px4(reader.typestore, conn.msgtype) if bare else ()
                if bare and conn.msgtype not in reader.typestore.fielddefs:
                    note = _undefined(conn.topic, conn.msgtype, prof is not None)
                    if note not in diags:  # once, however many files of a split bag
                        diags.append(note)
                    continue
                stream = streams.setdefault(
                    conn.topic, TopicStream(conn.topic, conn.msgtype, tuple(cols))
                )
                col = _Collect(stream)
                if bare:
                    col.layouts = layouts
                    col.chooser = chooser
                collectors[conn.id] = col
            chosen = [c for c in reader.connections if c.id in collectors]
            for conn, t_ns, raw in reader.messages(connections=chosen):
                col = collectors[conn.id]
                if not col.fits(raw):
                    continue
                try:
                    if col.layout is not None:
                        msg = col.layout.deserialize(raw)
                    else:
                        msg = reader.deserialize(raw, conn.msgtype)
                except _MESSAGE_ERRORS:
                    col.bad += 1
                    continue
                col.add(seq, int(t_ns), msg)
                seq += 1
    except _BAG_ERRORS as exc:
        if fmt == "rosbag1" and len(files) == 1:
            return _salvage_bag1(files[0], options, name, exc)
        if all(_is_sqlite(f) for f in files):
            return _salvage_db3(files, options, name, extra, exc)
        raise CorruptLogError(
            name,
            f"rosbags cannot read this bag ({type(exc).__name__}: {str(exc)[:200]}); a cut or "
            "damaged bag cannot be recovered here: re-index it (ROS 1: rosbag reindex; ROS 2: "
            "ros2 bag reindex) or convert it to MCAP, whose damage this reader survives.",
        ) from exc
    for col in collectors.values():
        col.flush()
        if col.bad:
            diags.append(
                Diagnostic(
                    "bad-frames",
                    f"{col.bad} message(s) on {col.stream.topic} could not be deserialised and "
                    "were skipped.",
                    count=col.bad,
                )
            )
    diags += _layout_diagnostics(collectors.values(), streams, chooser)
    return _assemble(name, fmt, streams, counts, types, diags, options)


def _shipped_px4(store: Any, msgtype: str) -> tuple[Px4Layout, ...]:
    """Register a shipped px4_msgs type the bag lacks; the layouts its messages may have."""
    shipped = shipped_types()
    if msgtype not in shipped:
        return ()
    if msgtype not in store.fielddefs:
        store.register({msgtype: shipped[msgtype]})
    return px4_layouts(msgtype)


def _layout_diagnostics(
    collectors: Iterable[_Collect], streams: dict[str, TopicStream], chooser: LayoutChooser
) -> list[Diagnostic]:
    """Notes for px4_msgs topics skipped for their layout (their streams are removed), decoded
    with a release other than the default, or decoded with a layout the bag's other topics doubt."""
    out: list[Diagnostic] = []
    doubts = dict(chooser.doubts())
    for col in collectors:
        lay = col.layout
        if lay is not None and col.layouts and lay is not col.layouts[0]:
            out.append(
                Diagnostic(
                    "note",
                    f"{col.stream.topic}: decoded with the {lay.label} layout of "
                    f"{col.stream.type_name} (chosen by its message size, the bag carries no "
                    "definition).",
                    damage=False,
                )
            )
        if col.stream.topic in doubts:
            out.append(
                Diagnostic(
                    "note",
                    f"{col.stream.topic}: its {col.stream.type_name} messages have the size of "
                    f"more than one shipped layout and were decoded as {lay.label if lay else '?'}, "
                    "but the bag's other px4_msgs topics are of another release: its fields may be "
                    "misread (the v1.13 and v1.14 ManualControlSetpoint differ only in the order "
                    "of the sticks).",
                    damage=False,
                )
            )
        if col.skipped:
            streams.pop(col.stream.topic, None)
            out.append(_px4_note(col))
        elif col.wrong:
            out.append(
                Diagnostic(
                    "bad-frames",
                    f"{col.wrong} message(s) on {col.stream.topic} do not have the size of the "
                    f"px4_msgs layout ({col.layout.label if col.layout else '?'}) its first "
                    "messages have, and were skipped.",
                    count=col.wrong,
                )
            )
    return out


def _salvage_bag1(path: Path, options: ReadOptions, name: str, exc: Exception) -> LogRecord:
    """Read a ROS 1 bag rosbags cannot open with the linear walk of :mod:`parsers._bag1_walk`."""
    wanted = _wanted(options)
    store = get_typestore(Stores.EMPTY)
    streams: dict[str, TopicStream] = {}
    collectors: dict[int, _Collect | None] = {}
    types: dict[str, str] = {}
    counts: dict[str, int] = {}
    state = {"seq": 0, "dangling": 0}
    notes: list[Diagnostic] = []

    def collector(conn: Bag1Connection) -> _Collect | None:
        if conn.id in collectors:
            return collectors[conn.id]
        msgtype = _ros1_type(conn.msgtype)
        types.setdefault(conn.topic, msgtype)
        prof = profile_for(msgtype)
        cols = list(prof.columns) if prof is not None else []
        cols += [c for c in wanted.get(conn.topic, []) if c not in cols]
        col: _Collect | None = None
        if cols:
            try:
                store.register(get_types_from_msg(conn.msgdef, msgtype))
                stream = streams.setdefault(conn.topic, TopicStream(conn.topic, msgtype, tuple(cols)))
                col = _Collect(stream)
            except (TypesysError, ValueError, KeyError) as err:
                notes.append(
                    Diagnostic(
                        "note",
                        f"{conn.topic}: its definition of {msgtype} cannot be parsed ({err}); "
                        "its messages are counted but not read.",
                        damage=False,
                    )
                )
        collectors[conn.id] = col
        return col

    def on_message(conn: Bag1Connection | None, t_ns: int, raw: bytes) -> None:
        if conn is None:
            state["dangling"] += 1
            return
        counts[conn.topic] = counts.get(conn.topic, 0) + 1
        col = collector(conn)
        if col is None:
            return
        try:
            msg = store.deserialize_ros1(raw, col.stream.type_name)
        except _MESSAGE_ERRORS:
            col.bad += 1
            return
        col.add(state["seq"], t_ns, msg)
        state["seq"] += 1

    walk = walk_bag1(path, on_message)
    if walk.messages == 0:
        raise CorruptLogError(
            name,
            f"rosbags cannot read this bag ({type(exc).__name__}: {str(exc)[:160]}) and a linear "
            "walk found no message record either; the file is not a readable ROS 1 bag.",
        ) from exc
    diags = list(walk.diagnostics) + notes
    for conn in walk.connections.values():
        counts.setdefault(conn.topic, 0)
        types.setdefault(conn.topic, _ros1_type(conn.msgtype))
    for c in collectors.values():
        if c is None:
            continue
        c.flush()
        if c.bad:
            diags.append(
                Diagnostic(
                    "bad-frames",
                    f"{c.bad} message(s) on {c.stream.topic} could not be deserialised.",
                    count=c.bad,
                )
            )
    if state["dangling"]:
        diags.append(
            Diagnostic(
                "bad-frames",
                f"{state['dangling']} message(s) name a connection the bag never defines.",
                count=state["dangling"],
            )
        )
    return _assemble(name, "rosbag1", streams, counts, types, diags, options)


def _is_sqlite(p: Path) -> bool:
    with p.open("rb") as fh:
        return fh.read(16) == b"SQLite format 3\x00"


def _salvage_db3(
    files: list[Path], options: ReadOptions, name: str, extra: list[Diagnostic], exc: Exception
) -> LogRecord:
    """Read ``.db3`` files rosbags cannot read with :func:`parsers._db3_salvage.salvage_db3`."""
    wanted = _wanted(options)
    store = _typestore()
    streams: dict[str, TopicStream] = {}
    types: dict[str, str] = {}
    counts: dict[str, int] = {}
    state = {"seq": 0}
    diags: list[Diagnostic] = [
        *extra,
        Diagnostic(
            "note",
            f"rosbags cannot read this bag ({type(exc).__name__}: {str(exc)[:160]}); its sqlite "
            "rows were read through sqlite, and past a damaged page page by page.",
            damage=False,
        ),
    ]
    collectors: list[_Collect] = []
    chooser = LayoutChooser()
    for f in files:
        per_topic: dict[int, _Collect | None] = {}

        def collector(
            topic: Db3Topic, per_topic: dict[int, _Collect | None] = per_topic
        ) -> _Collect | None:
            if topic.id in per_topic:
                return per_topic[topic.id]
            prof = profile_for(topic.msgtype)
            cols = list(prof.columns) if prof is not None else []
            cols += [c for c in wanted.get(topic.name, []) if c not in cols]
            col: _Collect | None = None
            if cols and topic.msgtype in store.fielddefs and topic.serialization_format == "cdr":
                stream = streams.setdefault(
                    topic.name, TopicStream(topic.name, topic.msgtype, tuple(cols))
                )
                col = _Collect(stream)
                col.layouts = px4_layouts(topic.msgtype)
                col.chooser = chooser
                collectors.append(col)
            per_topic[topic.id] = col
            return col

        def on_row(topic: Db3Topic | None, t_ns: int, raw: bytes) -> None:
            if topic is None:
                return
            counts[topic.name] = counts.get(topic.name, 0) + 1
            col = collector(topic)
            if col is None or not col.fits(raw):
                return
            try:
                if col.layout is not None:
                    msg = col.layout.deserialize(raw)
                else:
                    msg = store.deserialize_cdr(raw, col.stream.type_name)
            except _MESSAGE_ERRORS:
                col.bad += 1
                return
            col.add(state["seq"], t_ns, msg)
            state["seq"] += 1

        got = salvage_db3(f, on_row)
        diags.extend(got.diagnostics)
        for topic in got.topics.values():
            counts.setdefault(topic.name, 0)
            types.setdefault(topic.name, topic.msgtype)
            if topic.msgtype not in store.fielddefs:
                diags.append(
                    Diagnostic(
                        "note",
                        f"{topic.name}: type {topic.msgtype} is in no typestore; its messages are "
                        "counted but not read.",
                        damage=False,
                    )
                )
    if not any(counts.values()):
        raise CorruptLogError(
            name,
            f"rosbags cannot read this bag ({type(exc).__name__}: {str(exc)[:160]}) and no "
            "message row could be read from its sqlite file(s) either.",
        ) from exc
    for col in collectors:
        col.flush()
        if col.bad:
            diags.append(
                Diagnostic(
                    "bad-frames",
                    f"{col.bad} message(s) on {col.stream.topic} could not be deserialised.",
                    count=col.bad,
                )
            )
    diags += _layout_diagnostics(collectors, streams, chooser)
    return _assemble(name, "rosbag2", streams, counts, types, diags, options)


def _assemble(
    name: str,
    fmt: LogFormat,
    streams: dict[str, TopicStream],
    counts: dict[str, int],
    types: dict[str, str],
    diags: list[Diagnostic],
    options: ReadOptions,
) -> LogRecord:
    """The record of what was read, with the user's ``--map`` (if any) applied by ``assemble``."""
    mapping = options.mapping
    return assemble(
        name,
        fmt,
        list(streams.values()),
        counts=counts,
        types=types,
        diagnostics=diags,
        mapping=dict(mapping.signals) if mapping is not None else {},
        mapping_path=mapping.path if mapping is not None else "",
    )


def _ros1_type(name: str) -> str:
    """``sensor_msgs/Imu`` -> ``sensor_msgs/msg/Imu`` (rosbags' spelling)."""
    parts = name.split("/")
    return f"{parts[0]}/msg/{parts[-1]}" if len(parts) == 2 else name
