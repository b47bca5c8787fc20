"""Flight-simulator text outputs read as CSV without a mapping file: recognised from the header.

Three simulators write flight histories as delimited text; each is recognised from its header (never
its file name) and its columns are mapped to canonical signals with their units and signs:

- **JSBSim** ``<output type="CSV">`` (or ``TABULAR``, tab-separated): the first column is ``Time``
  (simulation seconds); the output groups write titled columns (``Theta (deg)``, ``Q (deg/s)``,
  ``Elevator Command (norm)``, ``Elevator Position (deg)``) and each ``<property>`` a column named by
  its full path (``/fdm/jsbsim/attitude/theta-rad``). JSBSim's elevator command and position are
  positive nose down: their sign is flipped (pio-inspect's positive is nose up).
- **FlightGear** ``/logging/log``: the first column is ``Time`` (simulation seconds), then one column
  per logged property, titled by its path unless the user gave a title (``/orientation/pitch-deg``,
  ``/controls/flight/elevator``); the delimiter is the log's own (``,`` by default). FlightGear's
  ``/controls/flight/elevator`` is -1 with the stick fully back (nose up): flipped.
- **X-Plane** "Data Output" to ``Data.txt``: a blank first line, then a header of ``name,unit``
  tokens padded with underscores to 5+5 characters (``_real,_time``, ``pitch,__deg``,
  ``____Q,rad/s``, ``_elev,stick``), each right-aligned in 13 characters and followed by ``" | "``;
  every row the same, numbers as ``%13.5f | `` (so each line ends in ``"| "``), CRLF line ends. The
  reader first rewrites such a file into plain CSV (same lines, tokens as ``name unit``, e.g.
  ``pitch deg``), then maps it. X-Plane's stick ratio is taken as positive pulled (nose up); the
  surface ratio's sign is X-Plane's own (the analysis does not depend on it: the what-if takes the
  sign from the fitted actuator gain).

:func:`recognise` returns the :class:`SimulatorProfile` of a header, or None.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from .mapping import ChannelMap, SignalMap

__all__ = ["SimulatorProfile", "looks_like_xplane", "recognise", "xplane_to_csv"]


@dataclass(frozen=True)
class SimulatorProfile:
    """How one simulator's header maps to canonical signals.

    Attributes
    ----------
    name
        ``"jsbsim"``, ``"flightgear"`` or ``"xplane"``.
    title
        For messages (``"JSBSim CSV output"``).
    time_column
        Index of the time column in the header.
    time_factor
        Its unit in seconds. [s]
    mapping
        The canonical signals found, as a channel map (column name, unit, sign).
    """

    name: str
    title: str
    time_column: int
    time_factor: float
    mapping: ChannelMap


# canonical signal -> candidate columns (name as the header has it, unit, scale), first found wins
_JSBSIM: dict[str, tuple[tuple[str, str, float], ...]] = {
    "pitch": (
        ("Theta (deg)", "deg", 1.0),
        ("/fdm/jsbsim/attitude/theta-rad", "rad", 1.0),
        ("/fdm/jsbsim/attitude/theta-deg", "deg", 1.0),
    ),
    "roll": (
        ("Phi (deg)", "deg", 1.0),
        ("/fdm/jsbsim/attitude/phi-rad", "rad", 1.0),
        ("/fdm/jsbsim/attitude/phi-deg", "deg", 1.0),
    ),
    "pitch_rate": (
        ("Q (deg/s)", "deg/s", 1.0),
        ("/fdm/jsbsim/velocities/q-rad_sec", "rad/s", 1.0),
        ("/fdm/jsbsim/velocities/q-deg_sec", "deg/s", 1.0),
    ),
    "roll_rate": (
        ("P (deg/s)", "deg/s", 1.0),
        ("/fdm/jsbsim/velocities/p-rad_sec", "rad/s", 1.0),
        ("/fdm/jsbsim/velocities/p-deg_sec", "deg/s", 1.0),
    ),
    "stick_pitch": (
        ("Elevator Command (norm)", "1", -1.0),
        ("/fdm/jsbsim/fcs/elevator-cmd-norm", "1", -1.0),
    ),
    "stick_roll": (
        ("Aileron Command (norm)", "1", 1.0),
        ("/fdm/jsbsim/fcs/aileron-cmd-norm", "1", 1.0),
    ),
    "elevator": (
        ("Elevator Position (deg)", "deg", -1.0),
        ("/fdm/jsbsim/fcs/elevator-pos-rad", "rad", -1.0),
        ("/fdm/jsbsim/fcs/elevator-pos-deg", "deg", -1.0),
    ),
    "aileron": (
        ("Left Aileron Position (deg)", "deg", 1.0),
        ("/fdm/jsbsim/fcs/left-aileron-pos-rad", "rad", 1.0),
        ("/fdm/jsbsim/fcs/left-aileron-pos-deg", "deg", 1.0),
    ),
    # the true airspeed: the velocities group's V_{Total}, else the vt-fps property
    "airspeed": (
        ("V_{Total} (ft/s)", "ft/s", 1.0),
        ("/fdm/jsbsim/velocities/vt-fps", "ft/s", 1.0),
    ),
}

_FLIGHTGEAR: dict[str, tuple[tuple[str, str, float], ...]] = {
    "pitch": (("/orientation/pitch-deg", "deg", 1.0), *_JSBSIM["pitch"][1:]),
    "roll": (("/orientation/roll-deg", "deg", 1.0), *_JSBSIM["roll"][1:]),
    "pitch_rate": (("/orientation/pitch-rate-degps", "deg/s", 1.0), *_JSBSIM["pitch_rate"][1:]),
    "roll_rate": (("/orientation/roll-rate-degps", "deg/s", 1.0), *_JSBSIM["roll_rate"][1:]),
    "stick_pitch": (("/controls/flight/elevator", "1", -1.0), *_JSBSIM["stick_pitch"][1:]),
    "stick_roll": (("/controls/flight/aileron", "1", 1.0), *_JSBSIM["stick_roll"][1:]),
    "elevator": (("/surface-positions/elevator-pos-norm", "1", -1.0), *_JSBSIM["elevator"][1:]),
    "aileron": (("/surface-positions/left-aileron-pos-norm", "1", 1.0), *_JSBSIM["aileron"][1:]),
    "airspeed": (("/velocities/airspeed-kt", "kt", 1.0), *_JSBSIM["airspeed"][1:]),
}

#: X-Plane tokens after :func:`xplane_token` (``pitch,__deg`` -> ``pitch deg``); units from the token.
#: Body rates are ``____Q,rad/s`` in older versions and ``____Q,deg/s`` in X-Plane 12; the
#: "Joystick" data set writes the stick as ``_elev,stick`` / ``ailrn,stick`` (ratio, -1..1) and the
#: control-surface set the surface as ``_elev,_surf`` (ratio) or ``elev1,__deg``.
_XPLANE: dict[str, tuple[tuple[str, str, float], ...]] = {
    "pitch": (("pitch deg", "deg", 1.0),),
    "roll": (("roll deg", "deg", 1.0),),
    "pitch_rate": (("Q rad/s", "rad/s", 1.0), ("Q deg/s", "deg/s", 1.0)),
    "roll_rate": (("P rad/s", "rad/s", 1.0), ("P deg/s", "deg/s", 1.0)),
    "stick_pitch": (("elev stick", "1", 1.0),),
    "stick_roll": (("ailrn stick", "1", 1.0),),
    "elevator": (("elev surf", "1", 1.0),),
    "aileron": (("ailrn surf", "1", 1.0),),
    "airspeed": (("Vtrue ktas", "kt", 1.0), ("Vind kias", "kt", 1.0)),
}
_XPLANE_TIME = ("totl time", "real time", "missn time")

_JSBSIM_MARKS = frozenset(
    c for cands in _JSBSIM.values() for c, _, _ in cands if not c.startswith("/")
) | {"Altitude ASL (ft)", "Alpha (deg)", "V_{Total} (ft/s)", "q bar (psf)"}


def xplane_token(token: str) -> str:
    """``"____Q,rad/s"`` -> ``"Q rad/s"``: the padding underscores and spaces dropped."""
    parts = [p.strip().strip("_").strip() for p in token.split(",")]
    return " ".join(p for p in parts if p)


_XPLANE_CELL = re.compile(r"^[ _]*[A-Za-z0-9-]*[A-Za-z][A-Za-z0-9/_-]*,[ _]*[A-Za-z0-9/*_-]+")


def looks_like_xplane(first_line: str) -> bool:
    """True for a Data.txt header: ``|``-separated ``name,unit`` tokens, one of them a time."""
    if "|" not in first_line:
        return False
    tokens = [t for t in first_line.split("|") if t.strip()]
    if len(tokens) < 2 or not all(_XPLANE_CELL.match(t.strip()) for t in tokens[:3]):
        return False
    return any(xplane_token(t).endswith(" time") for t in tokens)


_XP_SPLIT = re.compile(rb"[ \t]*\|[ \t]*")
_XP_LEAD = re.compile(rb"(?m)^[ \t]+")
_XP_TRAIL = re.compile(rb"(?m),*[ \t]*(?=\r?$)")


def xplane_to_csv(data: bytes, header_start: int, header_end: int) -> bytes:
    """An X-Plane Data.txt as plain CSV, line for line (the header's tokens as ``name unit``).

    Parameters
    ----------
    data
        The file's bytes.
    header_start, header_end
        Byte offsets of the header line (without its line break).
    """
    head = data[header_start:header_end].decode("utf-8", errors="replace")
    names = [xplane_token(t) for t in head.split("|") if t.strip()]
    body = data[header_end:]
    body = _XP_LEAD.sub(b"", _XP_SPLIT.sub(b",", body))
    body = _XP_TRAIL.sub(b"", body)
    return data[:header_start] + ",".join(names).encode() + body


def _pick(header: list[str], table: dict[str, tuple[tuple[str, str, float], ...]]) -> ChannelMap:
    index = {h: i for i, h in reversed(list(enumerate(header)))}
    signals: dict[str, SignalMap] = {}
    for signal, candidates in table.items():
        for column, unit, scale in candidates:
            if column in index:
                signals[signal] = SignalMap(source=column, unit=unit, scale=scale)
                break
    return ChannelMap(signals=signals)


def recognise(header: list[str], xplane: bool = False) -> SimulatorProfile | None:
    """The simulator profile of a (split) header, or None for any other CSV.

    ``xplane`` says the header came from :func:`xplane_to_csv`.
    """
    if xplane:
        for name in _XPLANE_TIME:
            if name in header:
                return SimulatorProfile(
                    "xplane", "X-Plane Data.txt", header.index(name), 1.0, _pick(header, _XPLANE)
                )
        return None
    if not header or header[0] != "Time":
        return None
    if any(h in _JSBSIM_MARKS for h in header):
        return SimulatorProfile("jsbsim", "JSBSim CSV output", 0, 1.0, _pick(header, _JSBSIM))
    fg = _pick(header, _FLIGHTGEAR)
    if fg.signals and any(h.startswith("/") for h in header[1:]):
        jsb_only = all(h.startswith("/fdm/jsbsim/") for h in header[1:])
        if jsb_only:
            return SimulatorProfile("jsbsim", "JSBSim CSV output", 0, 1.0, fg)
        return SimulatorProfile("flightgear", "FlightGear CSV log", 0, 1.0, fg)
    return None
