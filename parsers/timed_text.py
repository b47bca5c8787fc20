"""Sentences that name times, with the times kept as numbers.

A note such as "the log's clock jumps by 3600 s at 41.2 s" is built where the analysis knows the
time (seconds from t = 0, the record's convention), but it is read where the user chose a clock
(``analyse --clock log`` shows the log's own one). A :class:`TimedText` keeps the sentence as text
pieces and :class:`TimeMark` s, so whoever shows it formats each time on that clock
(``pio_inspect.clock.Clock.text``) instead of editing a finished string. ``str()`` of it is the
sentence on t = 0 (``41.2 s``), the text the JSON documents carry.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["TimeMark", "TimedText", "seconds_span_text", "seconds_text", "timed"]


def seconds_text(t_s: float, digits: int = 1) -> str:
    """One time as plain seconds: ``41.2 s``. [s]"""
    return f"{t_s:.{digits}f} s"


def seconds_span_text(a_s: float, b_s: float, digits: int = 1) -> str:
    """A stretch as plain seconds: ``41.2-90.0 s``. [s]"""
    return f"{a_s:.{digits}f}-{b_s:.{digits}f} s"


@dataclass(frozen=True)
class TimeMark:
    """A time named in a sentence.

    Attributes
    ----------
    start_s
        The time, or the stretch's start, from t = 0. [s]
    end_s
        The stretch's end (None: an instant). [s]
    digits
        Decimals shown.
    """

    start_s: float
    end_s: float | None = None
    digits: int = 1


#: Formats an instant: (time [s], digits) -> text.
AtFormat = Callable[[float, int], str]
#: Formats a stretch: (start [s], end [s], digits) -> text.
SpanFormat = Callable[[float, float, int], str]


@dataclass(frozen=True)
class TimedText:
    """A sentence whose times are data: text pieces and :class:`TimeMark` s in reading order."""

    pieces: tuple[str | TimeMark, ...]

    def render(self, at: AtFormat, span: SpanFormat) -> str:
        """The sentence with each instant formatted by ``at`` and each stretch by ``span``."""
        out: list[str] = []
        for p in self.pieces:
            if isinstance(p, str):
                out.append(p)
            elif p.end_s is None:
                out.append(at(p.start_s, p.digits))
            else:
                out.append(span(p.start_s, p.end_s, p.digits))
        return "".join(out)

    def __str__(self) -> str:
        """The sentence on t = 0 in plain seconds (the JSON's text)."""
        return self.render(seconds_text, seconds_span_text)


def timed(*parts: str | TimeMark | TimedText) -> TimedText:
    """One :class:`TimedText` of text, marks and other timed texts, in order."""
    pieces: list[str | TimeMark] = []
    for p in parts:
        pieces.extend(p.pieces if isinstance(p, TimedText) else (p,))
    return TimedText(tuple(pieces))
