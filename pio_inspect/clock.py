"""Times for people: seconds from t = 0, and the log's own clock beside them where it differs.

Every time inside pio-inspect (and in its JSON) is measured from the log's first sample, t = 0.
The log's own clock (the vehicle's boot clock, the recorder's log time) reads
``t + time_origin_s``; a user comparing with the log's messages or with another tool wants that
one. :class:`Clock` formats a time the way the text and the report show it: ``82.7 s (log 94.1 s)``
by default, ``94.1 s`` on the log's clock (``analyse --clock log``); :meth:`Clock.text` shows a
note's times the same way (a :class:`~parsers.timed_text.TimedText` keeps them as numbers).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from parsers.timed_text import TimedText, seconds_span_text, seconds_text

__all__ = ["Clock", "ClockChoice"]

ClockChoice = Literal["record", "log"]


@dataclass(frozen=True)
class Clock:
    """How times are shown.

    Attributes
    ----------
    origin_s
        The log's clock at t = 0, or None when the log has none. [s]
    name
        What that clock is (``"boot clock (TimeMS)"``).
    choice
        ``"record"`` (t = 0 first, the log's clock in brackets) or ``"log"`` (the log's clock).
    """

    origin_s: float | None = None
    name: str = ""
    choice: ClockChoice = "record"

    @property
    def differs(self) -> bool:
        """True when the log's clock is known and not the same as t (an origin away from 0)."""
        return self.origin_s is not None and math.isfinite(self.origin_s) and abs(self.origin_s) >= 5e-4

    @property
    def on_log(self) -> bool:
        """True when times are shown on the log's clock."""
        return self.choice == "log" and self.differs

    def value(self, t_s: float) -> float:
        """The shown number: t, or the log's clock. [s]"""
        return t_s + (self.origin_s or 0.0) if self.on_log else t_s

    def at(self, t_s: float, digits: int = 1) -> str:
        """One time: ``82.7 s (log 94.1 s)``, ``94.1 s`` on the log clock, ``82.7 s`` without one."""
        if not self.differs:
            return seconds_text(t_s, digits)
        log = t_s + (self.origin_s or 0.0)
        if self.on_log:
            return seconds_text(log, digits)
        return f"{seconds_text(t_s, digits)} (log {seconds_text(log, digits)})"

    def span(self, a_s: float, b_s: float, digits: int = 1) -> str:
        """A stretch: ``82.7-90.1 s (log 94.1-101.5 s)``."""
        if not self.differs:
            return seconds_span_text(a_s, b_s, digits)
        o = self.origin_s or 0.0
        if self.on_log:
            return seconds_span_text(a_s + o, b_s + o, digits)
        log = seconds_span_text(a_s + o, b_s + o, digits)
        return f"{seconds_span_text(a_s, b_s, digits)} (log {log})"

    def text(self, note: str | TimedText) -> str:
        """A note as shown: a :class:`TimedText`'s times through :meth:`at` and :meth:`span`; a
        plain string (a note that names no time) as it is."""
        return note if isinstance(note, str) else note.render(self.at, self.span)

    def header(self) -> str:
        """A line saying which clock the times are on ("" when the log has no clock of its own)."""
        if not self.differs:
            return ""
        o = self.origin_s or 0.0
        what = self.name or "the log's clock"
        if self.on_log:
            return f"times on the log's {what}; t = 0 is at {o:.3f} s on it"
        return f"times from t = 0 (the first sample), which is {o:.3f} s on the log's {what}"
