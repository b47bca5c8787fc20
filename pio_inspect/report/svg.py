"""Inline SVG charts, drawn in Python: no plotting script, no network, nothing to execute.

Each function returns :class:`markupsafe.Markup` built only from numbers formatted here and texts
passed through :func:`markupsafe.escape`, with every attribute double-quoted. Colours and strokes come
from CSS classes in the report's stylesheet (no ``style`` attributes, which the page's CSP forbids).
Lines break at NaN samples; long series are reduced to per-pixel minimum and maximum so that every
peak survives.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from markupsafe import Markup, escape

from parsers.record import FloatArray

__all__ = ["Band", "ChartFrame", "Series", "line_chart", "nice_ticks", "reduce_minmax"]

MARGIN_LEFT = 64.0
MARGIN_RIGHT = 16.0
MARGIN_TOP = 40.0
MARGIN_BOTTOM = 30.0


@dataclass(frozen=True)
class Series:
    """One line of a chart.

    Attributes
    ----------
    label
        Legend text (escaped when drawn).
    x, y
        Coordinates in the chart's data units; NaN breaks the line.
    style
        CSS class suffix: ``s0`` ... ``s5`` colours, optionally ``" dash"`` for a dashed line.
    markers
        Draw a dot per point instead of a line (for single points such as a criterion's point).
    """

    label: str
    x: FloatArray
    y: FloatArray
    style: str = "s0"
    markers: bool = False


@dataclass(frozen=True)
class Band:
    """A shaded x interval: ``kind`` is ``"episode"`` or ``"loss"`` (full height), ``"saturated"``
    (a strip at the bottom), ``"event-sat"`` / ``"event-track"`` (strips at the top: control
    saturation, attitude tracking failure) or ``"mode"`` (a labelled line at ``x0``)."""

    x0: float
    x1: float
    kind: str
    label: str = ""


@dataclass(frozen=True)
class ChartFrame:
    """Where a chart's data lands in its pixels (for the page's zoom script).

    Attributes
    ----------
    x0, x1
        Data range of the x axis.
    left, width
        Pixel position and width of the plot area.
    """

    x0: float
    x1: float
    left: float
    width: float


def _f(v: float) -> str:
    return f"{v:.1f}"


def nice_ticks(lo: float, hi: float, count: int = 6) -> list[float]:
    """Round tick positions covering [lo, hi] (about ``count`` of them)."""
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        return [lo] if math.isfinite(lo) else []
    raw = (hi - lo) / max(count - 1, 1)
    mag = 10.0 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1.0, 2.0, 2.5, 5.0, 10.0) if m * mag >= raw)
    first = math.ceil(lo / step - 1e-9) * step
    ticks = []
    t = first
    while t <= hi + 1e-9 * step:
        ticks.append(0.0 if abs(t) < 1e-12 * step else t)
        t += step
    return ticks


def _tick_label(v: float) -> str:
    if v == 0:
        return "0"
    a = abs(v)
    if a >= 1000:
        return f"{v:.0f}"
    if a < 0.01:
        return f"{v:.0e}"
    return f"{v:g}"


def reduce_minmax(x: FloatArray, y: FloatArray, buckets: int) -> tuple[FloatArray, FloatArray]:
    """Keep, per bucket of consecutive samples, the minimum and the maximum (in time order).

    A series shorter than ``2 * buckets`` is returned unchanged. A bucket holding non-finite
    samples also keeps its first one, so that the drawn line breaks there.
    """
    n = x.size
    if n <= 2 * buckets:
        return x, y
    k = math.ceil(n / buckets)
    m = math.ceil(n / k)
    pad = m * k - n
    Y = np.concatenate([y, np.full(pad, np.nan)]).reshape(m, k)
    fin = np.isfinite(Y)
    lo = np.where(fin, Y, np.inf).argmin(axis=1)
    hi = np.where(fin, Y, -np.inf).argmax(axis=1)
    any_fin = fin.any(axis=1)
    bad = ~np.isfinite(np.concatenate([y, np.zeros(pad)])).reshape(m, k)
    has_bad = bad.any(axis=1)
    base = np.arange(m) * k
    pos = np.concatenate(
        [
            (base + lo)[any_fin],
            (base + hi)[any_fin & (hi != lo)],
            (base + bad.argmax(axis=1))[has_bad],
        ]
    )
    pos.sort(kind="stable")
    return x[pos], y[pos]


def _finite_range(values: Sequence[FloatArray], log: bool) -> tuple[float, float] | None:
    parts = []
    for v in values:
        v = v[np.isfinite(v)]
        if log:
            v = v[v > 0]
        if v.size:
            parts.append((float(v.min()), float(v.max())))
    if not parts:
        return None
    lo = min(p[0] for p in parts)
    hi = max(p[1] for p in parts)
    if log:
        lo, hi = math.log10(lo), math.log10(hi)
    if hi - lo < 1e-12:
        pad = abs(lo) * 0.1 or 1.0
        lo, hi = lo - pad, hi + pad
    return lo, hi


def line_chart(
    series: Sequence[Series],
    *,
    title: str,
    x_label: str,
    y_label: str,
    width: float = 960.0,
    height: float = 180.0,
    bands: Sequence[Band] = (),
    x_range: tuple[float, float] | None = None,
    y_range: tuple[float, float] | None = None,
    log_x: bool = False,
    log_y: bool = False,
    zero_line: bool = False,
    guide_y: float | None = None,
    extra_points: Sequence[tuple[float, float, str]] = (),
    chart_id: str,
    zoom: bool = False,
    pixels: int = 900,
) -> tuple[Markup, ChartFrame | None]:
    """A chart as inline SVG.

    Parameters
    ----------
    series
        The lines (or markers).
    title, x_label, y_label
        Texts (escaped).
    width, height
        Size in CSS pixels. [px]
    bands
        Shaded x intervals (episodes, saturated intervals).
    x_range, y_range
        Axis ranges in data units; from the data when None (log axes take the range in data units).
    log_x, log_y
        Logarithmic axes.
    zero_line
        Draw y = 0.
    guide_y
        Draw a dashed horizontal guide at this y (data units), e.g. -180 deg on a phase plot.
    extra_points
        (x, y, label) points drawn as labelled crosses (the Nyquist -1 point).
    chart_id
        Unique id of the chart in the page (letters, digits, dashes).
    zoom
        The chart joins the page's shared time-axis zoom.
    pixels
        Buckets for the min-max reduction of long series.

    Returns
    -------
    (Markup, ChartFrame or None)
        The SVG, and its x mapping when ``zoom`` is set.
    """
    left = MARGIN_LEFT
    pw = width - MARGIN_LEFT - MARGIN_RIGHT
    # legend layout: rows of (x, series) under the title, wrapped at the plot's width
    rows: list[list[tuple[float, Series]]] = [[]]
    lx = left
    for s in series:
        w = 6.6 * len(s.label) + 40.0
        if rows[-1] and lx + w > left + pw:
            rows.append([])
            lx = left
        rows[-1].append((lx, s))
        lx += w
    top = MARGIN_TOP + 16.0 * (len(rows) - 1)
    height += top - MARGIN_TOP
    ph = height - top - MARGIN_BOTTOM

    def tx(v: FloatArray) -> FloatArray:
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(v > 0, np.log10(np.where(v > 0, v, 1.0)), np.nan) if log_x else v

    def ty(v: FloatArray) -> FloatArray:
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(v > 0, np.log10(np.where(v > 0, v, 1.0)), np.nan) if log_y else v

    xs_all = [np.asarray(s.x, dtype=float) for s in series]
    ys_all = [np.asarray(s.y, dtype=float) for s in series]
    xr = (
        (math.log10(x_range[0]), math.log10(x_range[1])) if log_x and x_range else x_range
    ) or _finite_range(xs_all, log_x)
    yr = (
        (math.log10(y_range[0]), math.log10(y_range[1])) if log_y and y_range else y_range
    ) or _finite_range(ys_all, log_y)
    parts: list[str] = [
        f'<svg class="chart" xmlns="http://www.w3.org/2000/svg" width="{_f(width)}" '
        f'height="{_f(height)}" viewBox="0 0 {_f(width)} {_f(height)}" role="img" '
        f'aria-label="{escape(title)}"'
        + f' id="{escape(chart_id)}"'
        + (' data-zoom="time"' if zoom else "")
        + ">",
        f'<text class="ctitle" x="{_f(left)}" y="15">{escape(title)}</text>',
    ]
    if xr is None or yr is None:
        parts.append(
            f'<text class="empty" x="{_f(left + pw / 2)}" y="{_f(top + ph / 2)}" '
            'text-anchor="middle">no finite data</text></svg>'
        )
        return Markup("".join(parts)), None
    x0, x1 = xr
    y0, y1 = yr
    if not log_y and y_range is None:
        pad = 0.06 * (y1 - y0)
        y0, y1 = y0 - pad, y1 + pad

    def px(v: FloatArray) -> FloatArray:
        return left + (v - x0) / (x1 - x0) * pw

    def py(v: FloatArray) -> FloatArray:
        return top + (y1 - v) / (y1 - y0) * ph

    clip = f"clip-{chart_id}"
    parts.append(
        f'<defs><clipPath id="{escape(clip)}"><rect x="{_f(left)}" y="{_f(top)}" '
        f'width="{_f(pw)}" height="{_f(ph)}"/></clipPath></defs>'
    )
    parts.append(
        f'<rect class="plotbg" x="{_f(left)}" y="{_f(top)}" width="{_f(pw)}" height="{_f(ph)}"/>'
    )
    # y grid and labels
    for t in nice_ticks(y0, y1, 5):
        yy = float(py(np.asarray(t)))
        label = _tick_label(10.0**t) if log_y else _tick_label(t)
        parts.append(
            f'<line class="grid" x1="{_f(left)}" x2="{_f(left + pw)}" y1="{_f(yy)}" y2="{_f(yy)}"/>'
            f'<text class="tick" x="{_f(left - 6)}" y="{_f(yy + 4)}" text-anchor="end">{escape(label)}</text>'
        )
    # x grid and labels (log: decades)
    if log_x:
        xticks = [float(d) for d in range(math.ceil(x0 - 1e-9), math.floor(x1 + 1e-9) + 1)]
    else:
        xticks = nice_ticks(x0, x1, 9)
    parts.append('<g class="xticks">')
    for t in xticks:
        xx = float(px(np.asarray(t)))
        label = _tick_label(10.0**t) if log_x else _tick_label(t)
        parts.append(
            f'<line class="grid" x1="{_f(xx)}" x2="{_f(xx)}" y1="{_f(top)}" y2="{_f(top + ph)}"/>'
            f'<text class="tick" x="{_f(xx)}" y="{_f(top + ph + 14)}" text-anchor="middle">{escape(label)}</text>'
        )
    parts.append("</g>")
    parts.append(
        f'<text class="alabel" x="{_f(left + pw)}" y="{_f(height - 3)}" text-anchor="end">{escape(x_label)}</text>'
        f'<text class="alabel" x="12" y="{_f(top + ph / 2)}" text-anchor="middle" '
        f'transform="rotate(-90 12 {_f(top + ph / 2)})">{escape(y_label)}</text>'
    )
    parts.append(f'<g clip-path="url(#{escape(clip)})"><g class="zoomable">')
    for b in bands:
        bx = tx(np.asarray([b.x0, b.x1], dtype=float))
        if not np.all(np.isfinite(bx)):
            continue
        a, c = px(bx)
        c = max(c, a + 1.0)
        if b.kind == "mode":
            parts.append(
                f'<line class="mark-mode" x1="{_f(a)}" x2="{_f(a)}" y1="{_f(top)}" y2="{_f(top + ph)}">'
                f"<title>mode {escape(b.label)}</title></line>"
                f'<text class="mode-label" x="{_f(a + 3)}" y="{_f(top + 10)}">{escape(b.label)}</text>'
            )
        elif b.kind in ("episode", "loss"):
            parts.append(
                f'<rect class="band-{escape(b.kind)}" x="{_f(a)}" y="{_f(top)}" width="{_f(c - a)}" height="{_f(ph)}">'
                f"<title>{escape(b.label)}</title></rect>"
            )
        elif b.kind in ("event-sat", "event-track"):
            y = top if b.kind == "event-sat" else top + 6
            parts.append(
                f'<rect class="band-{escape(b.kind)}" x="{_f(a)}" y="{_f(y)}" width="{_f(c - a)}" height="5">'
                f"<title>{escape(b.label)}</title></rect>"
            )
        else:
            parts.append(
                f'<rect class="band-sat" x="{_f(a)}" y="{_f(top + ph - 7)}" width="{_f(c - a)}" height="7">'
                f"<title>{escape(b.label)}</title></rect>"
            )
    if zero_line and y0 < 0 < y1:
        yy = float(py(np.asarray(0.0)))
        parts.append(
            f'<line class="zero" x1="{_f(left - 10 * pw)}" x2="{_f(left + 11 * pw)}" y1="{_f(yy)}" y2="{_f(yy)}"/>'
        )
    if guide_y is not None and y0 < guide_y < y1:
        yy = float(py(np.asarray(guide_y)))
        parts.append(
            f'<line class="guide" x1="{_f(left)}" x2="{_f(left + pw)}" y1="{_f(yy)}" y2="{_f(yy)}"/>'
        )
    for s, xs, ys in zip(series, xs_all, ys_all, strict=True):
        xt, yt = tx(xs), ty(ys)
        if not s.markers:
            xt, yt = reduce_minmax(xt, yt, pixels)
        X, Y = px(xt), py(yt)
        ok = np.isfinite(X) & np.isfinite(Y)
        if s.markers:
            for a, c in zip(X[ok], Y[ok], strict=True):
                parts.append(f'<circle class="pt {escape(s.style)}" cx="{_f(a)}" cy="{_f(c)}" r="5"/>')
            continue
        d: list[str] = []
        pen_down = False
        for a, c, good in zip(X, Y, ok, strict=True):
            if not good:
                pen_down = False
                continue
            d.append(("L" if pen_down else "M") + f"{_f(a)} {_f(c)}")
            pen_down = True
        if d:
            parts.append(f'<path class="ln {escape(s.style)}" d="{" ".join(d)}"/>')
    for xv, yv, label in extra_points:
        a = float(px(np.asarray(xv)))
        c = float(py(np.asarray(yv)))
        if math.isfinite(a) and math.isfinite(c):
            parts.append(
                f'<path class="cross" d="M{_f(a - 6)} {_f(c)}L{_f(a + 6)} {_f(c)}M{_f(a)} {_f(c - 6)}L{_f(a)} {_f(c + 6)}"/>'
                f'<text class="tick" x="{_f(a + 8)}" y="{_f(c - 6)}">{escape(label)}</text>'
            )
    parts.append("</g></g>")
    parts.append(
        f'<rect class="frame" x="{_f(left)}" y="{_f(top)}" width="{_f(pw)}" height="{_f(ph)}"/>'
    )
    # legend under the title
    for i, row in enumerate(rows):
        cy = 28.0 + 16.0 * i
        for lx, s in row:
            if s.markers:
                mark = f'<circle class="pt {escape(s.style)}" cx="{_f(lx + 9)}" cy="{_f(cy)}" r="4"/>'
            else:
                mark = (
                    f'<path class="ln {escape(s.style)}" d="M{_f(lx)} {_f(cy)}L{_f(lx + 18)} {_f(cy)}"/>'
                )
            parts.append(
                mark
                + f'<text class="legend" x="{_f(lx + 22)}" y="{_f(cy + 4)}">{escape(s.label)}</text>'
            )
    parts.append("</svg>")
    frame = ChartFrame(x0=x0, x1=x1, left=left, width=pw) if zoom else None
    return Markup("".join(parts)), frame
