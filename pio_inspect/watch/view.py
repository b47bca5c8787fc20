"""The live terminal view (rich): link, vehicle, state, sparklines, a PIO warning, the episodes.

:class:`TerminalView` is an event sink with a ``refresh(session)`` called a few times a second; it
draws into a :class:`rich.live.Live` on the given console. Everything from the link (mode names,
status texts) is shown through :class:`rich.text.Text`, never as markup, and through
:func:`pio_inspect.commands._output.terminal_safe`.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from parsers.record import FloatArray

from .events import WatchEvent

if TYPE_CHECKING:
    from .live import LiveConfig, LiveEpisode
    from .session import WatchSession

__all__ = ["TerminalView", "fading_s", "sparkline"]

_BARS = "▁▂▃▄▅▆▇█"
_SPARK_S = 20.0
_SPARK_WIDTH = 60


def sparkline(values: FloatArray, width: int = _SPARK_WIDTH) -> str:
    """The values as a row of block characters (resampled to ``width``), "" when empty."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return ""
    if v.size > width:
        idx = np.linspace(0, v.size - 1, width).round().astype(int)
        v = v[idx]
    lo, hi = float(v.min()), float(v.max())
    if hi - lo <= 1e-12:
        return str(_BARS[0] * int(v.size))
    k = np.clip(((v - lo) / (hi - lo) * (len(_BARS) - 1)).round().astype(int), 0, len(_BARS) - 1)
    return "".join(_BARS[int(i)] for i in k)


def fading_s(episode: LiveEpisode, now_s: float, config: LiveConfig) -> float | None:
    """How long an open episode's oscillation has not been seen, once that is longer than it
    is while the oscillation goes on (two of its cycles, at least the merge gap: the window's
    newest half-cycles are not closed yet); None while it goes on. The episode is over when that
    reaches :meth:`LiveConfig.close_delay_s`. [s]"""
    quiet = now_s - episode.end_s
    cycle = 2 * math.pi / max(episode.latest.frequency_rad_s, 1e-9)
    if not quiet > max(config.detect.merge_gap_s, 2 * cycle):
        return None
    return quiet


def _span(values: FloatArray, unit: str) -> str:
    v = values[np.isfinite(values)]
    return (
        f"{float(v.min()):+.1f} .. {float(v.max()):+.1f} {unit} (last {_SPARK_S:g} s)" if v.size else ""
    )


class TerminalView:
    """Draws the session (see module docstring).

    Parameters
    ----------
    console
        A :class:`rich.console.Console`.
    bell
        Ring the terminal bell at each PIO onset.
    """

    def __init__(self, console: Any, bell: bool = False) -> None:
        from rich.live import Live

        self.console = console
        self.bell = bell
        self._live = Live(console=console, refresh_per_second=4, transient=False, auto_refresh=False)
        self._last = 0.0
        self._log: list[str] = []

    def __enter__(self) -> TerminalView:
        self._live.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        self._live.__exit__(None, None, None)

    def on_event(self, event: WatchEvent) -> None:
        from ..commands._output import terminal_safe

        d = event.to_dict()
        at = d.get("detected_at_s")
        when = f"{at:8.1f} s" if isinstance(at, float) else f"{'-':>8}  "
        if event.event == "pio_onset":
            if self.bell:
                self.console.bell()
            early = " (early warning, to be confirmed)" if d.get("confirmed") is False else ""
            self._log.append(
                f"{when}  PIO onset #{d['episode']}{early}: started {d['start_s']:.1f} s, "
                f"{d['frequency_rad_s']:.2f} rad/s, {d['amplitude_deg']:.1f} deg"
            )
        elif event.event == "pio_update" and d.get("confirmed_at_s") == d.get("detected_at_s"):
            self._log.append(f"{when}  PIO #{d['episode']} confirmed")
        elif event.event == "pio_end" and d.get("confirmed") is False:
            self._log.append(f"{when}  PIO warning #{d['episode']} retracted (not confirmed)")
        elif event.event == "pio_end":
            self._log.append(f"{when}  PIO #{d['episode']} over: {d['start_s']:.1f}-{d['end_s']:.1f} s")
        elif event.event in ("link", "flight_event"):
            text = terminal_safe(str(d.get("text", "")), 120)
            self._log.append(
                f"{when}  {event.event} {terminal_safe(str(d.get('state', d.get('kind', ''))))}: {text}"
            )
        self._log = self._log[-8:]

    def refresh(self, session: WatchSession, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self._last < 0.25:
            return
        self._last = now
        self._live.update(self._render(session), refresh=True)

    def _render(self, session: WatchSession) -> Any:
        from rich.console import Group
        from rich.panel import Panel
        from rich.table import Table
        from rich.text import Text

        from ..commands._output import terminal_safe

        det = session.detector
        stream = session.stream
        t_now = det.now_s
        head = Table.grid(padding=(0, 2))
        head.add_row(
            Text(f"link {session.link_state}"),
            Text(f"vehicle {stream.system_id if stream.system_id is not None else '?'}"),
            Text(f"mode {terminal_safe(stream.mode or '?', 40)}"),
            Text(f"t {t_now:.1f} s" if math.isfinite(t_now) else "t -"),
            Text(f"frames {session.splitter.counts.frames}  damaged {session.splitter.counts.damaged}"),
        )
        parts: list[Any] = [head]
        att_t, att_v = det._att.time_s, det._att.values
        stick_t, stick_v = det._stick.time_s, det._stick.values
        if math.isfinite(t_now):
            a = np.degrees(att_v[att_t >= t_now - _SPARK_S])
            s = stream.normalise(stick_v[stick_t >= t_now - _SPARK_S])
            for label, values, span in (
                (stream.axis, a, _span(a, "deg")),
                ("stick", s, _span(s * 100.0, "% travel")),
            ):
                # as wide as the terminal leaves beside the label and the span (an 80-column
                # terminal gets a shorter line, not a wrapped one)
                width = int(np.clip(self.console.width - 10 - len(span), 10, _SPARK_WIDTH))
                parts.append(Text(f"{label:>6} {sparkline(values, width)}  {span}"))
        open_eps = [e for e in det.episodes if e.open]
        if open_eps:
            e = open_eps[-1]
            quiet_s = fading_s(e, t_now, det.config)
            if quiet_s is None:
                text, style = (
                    f"PIO  {e.latest.frequency_rad_s:.2f} rad/s  {e.latest.amplitude_deg:.1f} deg  "
                    f"since {e.start_s:.1f} s ({e.latest.severity})"
                    + ("" if e.confirmed else "  early warning"),
                    "red",
                )
            else:
                left = det.config.close_delay_s(e.latest.frequency_rad_s) - quiet_s
                text, style = (
                    f"PIO #{e.number} fading: not seen for {quiet_s:.0f} s (since {e.start_s:.1f} s, "
                    f"{e.latest.frequency_rad_s:.2f} rad/s); over if it stays away"
                    + (f" {left:.0f} s more" if left >= 1 else ""),
                    "dark_orange",
                )
            parts.append(Panel(Text(text, style=f"bold white on {style}"), style=style))
        else:
            parts.append(
                Text(
                    f"state: {det.state}"
                    + (f" ({terminal_safe(det.reason, 100)})" if det.reason else "")
                )
            )
        table = Table(title="episodes", expand=False)
        for col in ("#", "start s", "end s", "rad/s", "deg", "severity", "latency s"):
            table.add_column(col)
        for e in det.episodes[-6:]:
            table.add_row(
                str(e.number),
                f"{e.start_s:.1f}",
                "open" if e.open else f"{e.end_s:.1f}",
                f"{e.latest.frequency_rad_s:.2f}",
                f"{e.latest.amplitude_deg:.1f}",
                e.latest.severity,
                f"{e.detected_at_s - e.start_s:.1f}",
            )
        parts.append(table)
        parts.extend(Text(line) for line in self._log)
        return Group(*parts)
