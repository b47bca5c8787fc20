"""Flight modes: does the stick command the attitude (so that the pilot closes the attitude loop)?

A pilot-induced oscillation needs the pilot in the attitude loop. In a mode where the stick commands
a velocity or a position (ArduCopter LOITER, PX4 POSCTL), or where the autopilot flies (AUTO, RTL),
an attitude oscillation at the stick's frequency is the autopilot's loop or a deliberate
manoeuvre more than a PIO; an episode there keeps its numbers but carries a caveat.

The tables name modes as the readers spell them (ArduPilot's mode names, PX4's ``nav_state``
names). Sources: the ArduPilot Copter/Plane flight-mode pages and the PX4 flight-mode reference;
axis-dependent modes (ArduPlane FLY_BY_WIRE_B and CRUISE: roll attitude, pitch stick commands a
climb rate) are listed per axis.
"""

from __future__ import annotations

from collections.abc import Sequence

from parsers import Event

__all__ = ["mode_at", "mode_caveat", "mode_name", "mode_qualifier", "stick_commands_attitude"]

#: Modes in which the stick commands an attitude, a body rate, or the surfaces directly.
_ATTITUDE_MODES = frozenset(
    {
        # ArduCopter
        "STABILIZE", "ACRO", "ALT_HOLD", "SPORT", "POSHOLD", "DRIFT", "FLOWHOLD",
        # ArduPlane (MANUAL moves the surfaces; the pilot still closes the attitude loop)
        "MANUAL", "TRAINING", "FLY_BY_WIRE_A", "FBWA", "QSTABILIZE", "QACRO", "QHOVER",
        # PX4
        "ALTCTL", "STAB", "STABILIZED", "RATTITUDE",
    }
)  # fmt: skip

#: Modes whose stick commands the attitude on the roll axis only.
_ROLL_ONLY_MODES = frozenset({"FLY_BY_WIRE_B", "FBWB", "CRUISE"})

#: Modes in which the stick commands a velocity or position, or the autopilot flies.
_OTHER_MODES = frozenset(
    {
        # ArduCopter
        "LOITER", "AUTO", "GUIDED", "GUIDED_NOGPS", "RTL", "CIRCLE", "LAND", "BRAKE", "THROW",
        "AVOID_ADSB", "SMART_RTL", "FOLLOW", "ZIGZAG", "AUTO_RTL", "AUTOTUNE", "SYSTEMID", "FLIP",
        "AUTOROTATE",
        # ArduPlane
        "TAKEOFF", "QLOITER", "QLAND", "QRTL", "QAUTOTUNE", "THERMAL", "LOITER_ALT_QLAND",
        # PX4
        "POSCTL", "AUTO_MISSION", "AUTO_LOITER", "AUTO_TAKEOFF", "AUTO_LAND",
        "AUTO_FOLLOW_TARGET", "AUTO_PRECLAND", "OFFBOARD", "DESCEND", "TERMINATION", "ORBIT",
    }
)  # fmt: skip


def mode_name(text: str) -> str:
    """A mode event's name, upper case, without the number the reader appends (``"LOITER (5)"``)."""
    words = text.strip().split()
    return words[0].upper() if words else ""


def stick_commands_attitude(mode: str, axis: str) -> bool | None:
    """True where the stick commands the attitude on ``axis`` in ``mode``, False where not, None unknown."""
    name = mode_name(mode)
    if name in _ATTITUDE_MODES:
        return True
    if name in _ROLL_ONLY_MODES:
        return axis == "roll"
    if name in _OTHER_MODES:
        return False
    return None


def mode_at(events: Sequence[Event], start_s: float, end_s: float) -> str | None:
    """The mode in force over most of [start, end] (from ``kind == "mode"`` events), or None."""
    changes = sorted((e for e in events if e.kind == "mode"), key=lambda e: e.time_s)
    if not changes:
        return None
    spans: dict[str, float] = {}
    for k, e in enumerate(changes):
        a = max(e.time_s, start_s)
        b = min(changes[k + 1].time_s if k + 1 < len(changes) else end_s, end_s)
        if b > a:
            name = mode_name(e.text)
            spans[name] = spans.get(name, 0.0) + (b - a)
    if not spans:
        before = [e for e in changes if e.time_s <= start_s]
        return mode_name(before[-1].text) if before else None
    return max(spans, key=lambda n: spans[n])


def mode_caveat(mode: str | None, axis: str) -> str:
    """The caveat an episode in ``mode`` carries ("" where the stick commands the attitude)."""
    if mode is None:
        return ""
    known = stick_commands_attitude(mode, axis)
    if known is True:
        return ""
    if known is False:
        return (
            f"in {mode} the {axis} stick does not command the attitude (it commands a velocity or "
            "climb rate, or the autopilot flies): the oscillation may be the autopilot's loop or a "
            "deliberate manoeuvre rather than pilot-induced"
        )
    return (
        f"the tool does not know whether the {axis} stick commands the attitude in mode {mode}; "
        "a PIO needs the pilot in the attitude loop"
    )


def mode_qualifier(mode: str | None, axis: str) -> str:
    """The caveat of :func:`mode_caveat` in a few words, for a verdict that names the mode.

    ``"LOITER (an autopilot mode: not necessarily pilot-induced)"`` where the stick does not
    command the attitude, ``"mode X (not known to the tool: perhaps not pilot-induced)"`` where
    the tool does not know, ``""`` where the stick commands the attitude or no mode is known (the
    oscillation is then named a PIO without a qualifier).
    """
    if mode is None:
        return ""
    known = stick_commands_attitude(mode, axis)
    if known is True:
        return ""
    if known is False:
        return f"{mode} (an autopilot mode: not necessarily pilot-induced)"
    return f"mode {mode} (not known to the tool: perhaps not pilot-induced)"
