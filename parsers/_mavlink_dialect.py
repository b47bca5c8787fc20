"""The MAVLink dialect adapter: pymavlink's ardupilotmega definitions, loaded once, without globals.

pymavlink picks its wire protocol from the ``MAVLINK20`` environment variable and its dialect from
``MAVLINK_DIALECT``, at import time of ``mavutil``. pio-inspect never relies on either: it imports the
MAVLink 2 build of the ardupilotmega dialect directly (its parser reads MAVLink 1 frames too) and takes
from it what the readers and writers need: each message's id, ``crc_extra``, wire layout (a numpy
structured dtype built from the dialect's own ``struct`` format) and field names.

``import_mavutil`` imports ``pymavlink.mavutil`` (needed only for ``mavlogfile`` and the ArduPilot mode
tables) and restores the process environment that its import changes.
"""

from __future__ import annotations

import functools
import os
import re
from dataclasses import dataclass
from types import ModuleType
from typing import Any, cast

import numpy as np
import numpy.typing as npt

__all__ = [
    "MessageSpec",
    "crc_extra_table",
    "dialect",
    "enum_name",
    "import_mavutil",
    "message_name",
    "mode_name",
    "spec_by_id",
    "spec_by_name",
]

#: pymavlink's struct codes -> numpy little-endian codes.
_STRUCT_TO_NUMPY = {
    "b": "i1",
    "B": "u1",
    "h": "<i2",
    "H": "<u2",
    "i": "<i4",
    "I": "<u4",
    "q": "<i8",
    "Q": "<u8",
    "f": "<f4",
    "d": "<f8",
    "c": "S1",
}
_STRUCT_ITEM = re.compile(r"(\d*)([a-zA-Z])")


@functools.cache
def dialect() -> ModuleType:
    """The MAVLink 2 build of pymavlink's ardupilotmega dialect (parses MAVLink 1 and 2 frames)."""
    from pymavlink.dialects.v20 import ardupilotmega

    return cast(ModuleType, ardupilotmega)


def import_mavutil() -> ModuleType:
    """Import ``pymavlink.mavutil`` without letting its import change this process's environment."""
    saved = {k: os.environ.get(k) for k in ("MAVLINK_DIALECT", "MAVLINK20")}
    try:
        from pymavlink import mavutil
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
    return cast(ModuleType, mavutil)


@dataclass(frozen=True)
class MessageSpec:
    """Wire layout of one MAVLink message type.

    Attributes
    ----------
    msgid
        Message id.
    name
        Message name (``"ATTITUDE"``).
    crc_extra
        The dialect's CRC seed byte for this message.
    dtype
        Packed little-endian structured dtype of the full (MAVLink 2, with extensions) payload, in
        wire order; char fields are ``S<n>``, numeric arrays are sub-arrays.
    fields
        Field names usable as signal sources: scalar numeric fields and char (string) fields.
    arrays
        Numeric array fields (ATTITUDE_TARGET's quaternion ``q``), decoded as ``(n, length)``
        columns beside ``fields`` but not usable as a ``--map`` source.
    """

    msgid: int
    name: str
    crc_extra: int
    dtype: np.dtype[Any]
    fields: tuple[str, ...]
    arrays: tuple[str, ...] = ()

    @property
    def decoded(self) -> tuple[str, ...]:
        """Every field a reader decodes into its table: ``fields`` then ``arrays``."""
        return self.fields + self.arrays

    @property
    def size(self) -> int:
        """Full payload size. [bytes]"""
        return int(self.dtype.itemsize)


def _build_spec(cls: Any) -> MessageSpec:
    fmt = cls.unpacker.format
    fmt = fmt.decode() if isinstance(fmt, bytes) else str(fmt)
    items = _STRUCT_ITEM.findall(fmt.lstrip("<"))
    names = list(cls.ordered_fieldnames)
    if len(items) != len(names):
        raise ValueError(f"{cls.msgname}: format {fmt!r} does not match fields {names}")
    descr: list[Any] = []
    usable: list[str] = []
    arrays: list[str] = []
    for name, (count, code) in zip(names, items, strict=True):
        n = int(count) if count else 1
        if code == "s":
            descr.append((name, f"S{n}"))
            usable.append(name)
        elif n == 1:
            descr.append((name, _STRUCT_TO_NUMPY[code]))
            usable.append(name)
        else:
            descr.append((name, _STRUCT_TO_NUMPY[code], (n,)))
            arrays.append(name)
    dtype = np.dtype(descr)
    if dtype.itemsize != cls.unpacker.size:
        raise ValueError(f"{cls.msgname}: dtype size {dtype.itemsize} != {cls.unpacker.size}")
    return MessageSpec(
        int(cls.id), str(cls.msgname), int(cls.crc_extra), dtype, tuple(usable), tuple(arrays)
    )


@functools.cache
def _spec_of(msgid: int) -> MessageSpec | None:
    cls = dialect().mavlink_map.get(msgid)
    return _build_spec(cls) if cls is not None else None


@functools.cache
def _ids_by_name() -> dict[str, int]:
    return {str(cls.msgname): int(msgid) for msgid, cls in dialect().mavlink_map.items()}


def spec_by_id(msgid: int) -> MessageSpec | None:
    """The spec of a message id, or None when the dialect does not know it."""
    return _spec_of(int(msgid))


def spec_by_name(name: str) -> MessageSpec | None:
    """The spec of a message name (``"RC_CHANNELS"``), or None when the dialect does not know it."""
    msgid = _ids_by_name().get(name)
    return _spec_of(msgid) if msgid is not None else None


def message_name(msgid: int) -> str:
    """The message's name, or ``UNKNOWN_<id>`` (pymavlink's spelling) for ids the dialect lacks."""
    cls = dialect().mavlink_map.get(int(msgid))
    return str(cls.msgname) if cls is not None else f"UNKNOWN_{msgid}"


@functools.cache
def crc_extra_table() -> npt.NDArray[np.int16]:
    """``crc_extra`` per message id (index), -1 where the dialect has no such message."""
    classes = dialect().mavlink_map  # (the classes, not the specs: building every dtype is slow)
    table = np.full(max(classes) + 1, -1, dtype=np.int16)
    for msgid, cls in classes.items():
        table[int(msgid)] = int(cls.crc_extra)
    return table


def enum_name(enum: str, value: int) -> str:
    """The dialect's name of an enum value (``MAV_TYPE``, 1 -> ``"MAV_TYPE_FIXED_WING"``)."""
    entry = dialect().enums.get(enum, {}).get(value)
    return str(entry.name) if entry is not None else f"{enum}({value})"


def mode_name(mav_type: int, autopilot: int, base_mode: int, custom_mode: int) -> str:
    """A flight mode's name as pymavlink spells it (``"QLOITER"``), from HEARTBEAT fields.

    ArduPilot's custom modes by pymavlink's tables. A vehicle that sets no custom mode (no
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED in ``base_mode``; Betaflight, a generic autopilot) is named
    by MAVLink's own MAV_MODE for its flags, without the armed flag: ``"MANUAL"`` (manual input
    only), ``"STABILIZE"``, ``"GUIDED"``, ``"AUTO"``, ``"TEST"``, ``"PREFLIGHT"``. Anything else is
    ``"Mode(N)"`` with the custom mode's number, as pymavlink writes a mode it cannot name.
    """
    mav = dialect()
    if base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        if autopilot == mav.MAV_AUTOPILOT_ARDUPILOTMEGA:
            table = import_mavutil().mode_mapping_bynumber(mav_type)
            if table and custom_mode in table:
                return str(table[custom_mode])
    else:
        entry = mav.enums["MAV_MODE"].get(base_mode & ~mav.MAV_MODE_FLAG_SAFETY_ARMED)
        name = str(entry.name) if entry is not None else ""
        if name == "MAV_MODE_PREFLIGHT" or name.endswith("_DISARMED"):
            return name.removeprefix("MAV_MODE_").removesuffix("_DISARMED")
    return f"Mode({custom_mode})"
