"""``watch --map``: a channel map (the offline commands' ``--map`` TOML file) on a live link.

The file is read by :func:`parsers.mapping.load_channel_map`, the offline reader's loader, so the
same file serves ``analyse --map`` and ``watch --map``. The watcher uses the entries it reads live:

- ``stick_<axis>``: the stick, from any MAVLink ``MESSAGE.field``, e.g.
  ``MANUAL_CONTROL.x`` (a ground station's joystick: accepted from the ground station when it is
  addressed to the vehicle, its ``target`` field) or ``RC_CHANNELS.chan3_raw``;
- ``<axis>``: the attitude, from a message that carries ``time_boot_ms`` (it then also chooses
  the vehicle: the first system sending it; its clock is the stream clock);
- ``elevator_cmd`` / ``aileron_cmd``: the surface command of the axis.

Values are converted by the offline reader's rule: with ``pwm`` the calibration given; a
``chanN_raw`` / ``servoN_raw`` field with unit ``"1"`` the vehicle's own RCn_ / SERVOn_
calibration; otherwise the unit's factor to SI times ``scale``. A sample's time is the message's
``time_boot_ms`` (``time_usec`` / 1000 where it has that instead) on the stream clock, or, for a
message without a time field (MANUAL_CONTROL), the newest attitude's time (within one attitude
interval of its arrival). Other entries of the file are not read live (named in
:attr:`LiveMap.unused`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from parsers._mavlink_dialect import spec_by_name
from parsers.errors import MappingError
from parsers.mapping import ArduPilotChannels, SignalMap, load_channel_map, normalise_pwm, unit_factor
from parsers.record import FloatArray

__all__ = ["LiveMap", "MappedSource", "load_live_map"]

_CHANNEL_FIELD = re.compile(r"^(chan|servo)(\d+)_raw$")
_TIME_FIELDS = ("time_boot_ms", "time_usec")


@dataclass(frozen=True)
class MappedSource:
    """One canonical signal read from ``message.field``.

    Attributes
    ----------
    canonical
        The canonical signal (``stick_pitch``, ``pitch``, ``elevator_cmd``, ...).
    message, field
        Where it is read.
    time_field
        ``time_boot_ms``, ``time_usec`` or ``""`` (no time field: the newest attitude's time).
    spec
        The map's entry (unit, scale, pwm).
    """

    canonical: str
    message: str
    field: str
    time_field: str
    spec: SignalMap

    @property
    def source(self) -> str:
        return f"{self.message}.{self.field}"

    def unit(self) -> str:
        """The SI unit of the converted values."""
        if self.spec.pwm is not None or (_CHANNEL_FIELD.match(self.field) and self.spec.unit == "1"):
            return "1"
        return unit_factor(self.spec.unit)[1]

    def convert(self, raw: FloatArray, channels: ArduPilotChannels) -> FloatArray:
        """Raw field values to SI (or [-1, 1]), as the offline reader converts them."""
        values = np.asarray(raw, dtype=np.float64)
        match = _CHANNEL_FIELD.match(self.field)
        if self.spec.pwm is not None:
            out = normalise_pwm(values, self.spec.pwm)
        elif match and self.spec.unit == "1":
            n = int(match.group(2))
            cal = channels.rc_range(n) if match.group(1) == "chan" else channels.servo_range(n)
            out = normalise_pwm(values, cal)
        else:
            out = values * unit_factor(self.spec.unit)[0]
        return np.asarray(out * self.spec.scale, dtype=np.float64)


@dataclass(frozen=True)
class LiveMap:
    """The entries of a ``--map`` file the watcher reads for one axis.

    Attributes
    ----------
    stick, attitude, surface
        The axis's stick, attitude and surface command, where the file maps them.
    unused
        Canonical signals of the file the watcher does not read live.
    path
        The file.
    """

    stick: MappedSource | None
    attitude: MappedSource | None
    surface: MappedSource | None
    unused: tuple[str, ...]
    path: str


def _source(canonical: str, sm: SignalMap, where: Path, need_time: bool) -> MappedSource:
    msg, _, fld = sm.source.partition(".")
    spec = spec_by_name(msg)
    if spec is None or not fld:
        raise MappingError(
            where,
            f"[signals.{canonical}] source {sm.source!r} is not MESSAGE.field of a MAVLink message "
            "(e.g. 'MANUAL_CONTROL.x'); a live link carries MAVLink messages only.",
        )
    if fld not in spec.fields or spec.dtype[fld].kind == "S":
        raise MappingError(
            where,
            f"[signals.{canonical}] message {msg} has no numeric field {fld!r}; its fields are "
            f"{list(spec.fields)}.",
        )
    time_field = next((f for f in _TIME_FIELDS if f in spec.fields), "")
    if need_time and time_field != "time_boot_ms":
        raise MappingError(
            where,
            f"[signals.{canonical}] {msg} has no time_boot_ms: the watched attitude must carry the "
            "vehicle's clock (ATTITUDE, AHRS2 and the like do not all; ATTITUDE does).",
        )
    return MappedSource(canonical, msg, fld, time_field, sm)


def load_live_map(path: str | Path, axis: str) -> LiveMap:
    """Read a ``--map`` file for watching ``axis`` (raises :class:`parsers.MappingError`)."""
    where = Path(path)
    cmap = load_channel_map(where)
    surface_name = "elevator_cmd" if axis == "pitch" else "aileron_cmd"
    wanted = {f"stick_{axis}", axis, surface_name}
    sig = cmap.signals
    stick = sig.get(f"stick_{axis}")
    att = sig.get(axis)
    surf = sig.get(surface_name)
    return LiveMap(
        stick=None if stick is None else _source(f"stick_{axis}", stick, where, False),
        attitude=None if att is None else _source(axis, att, where, True),
        surface=None if surf is None else _source(surface_name, surf, where, False),
        unused=tuple(sorted(set(sig) - wanted)),
        path=str(where),
    )
