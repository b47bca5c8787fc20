"""Shared inputs of the report tests: a flight with a known PIO, and hostile strings (bad-inputs.md).

Every payload, if it ever ran, would set ``data-pwned`` on a page element; the browser test looks for
that attribute in the DOM. No payload contains the literal text ``data-pwned``.
"""

from __future__ import annotations

import json
import math
from html.parser import HTMLParser
from typing import Any

import numpy as np
import pytest

from parsers import Diagnostic, Event, LogRecord, Signal
from parsers.writers import FlightHistory
from pio_inspect.identify.pilot import PilotModelFit
from pio_inspect.identify.vehicle import ActuatorFit, VehicleModelFit
from pio_inspect.loop import Pilot, Vehicle

JS = "document.documentElement.dataset.pwned=1"

#: name -> payload, each to be placed wherever a log string lands.
PAYLOADS: dict[str, str] = {
    "script": f"<script>{JS}</script>",
    "close-script-img": f'</script><img src=x onerror="{JS}">',
    "attr-break-img": f"'\"><img src=x onerror={JS}>",
    "comment": "<!--",
    "javascript-url": f"javascript:{JS}",
    "svg-onload": f"<svg onload={JS}>",
    "line-separator": "a\u2028b\u2029c",
    "bidi": "\u202egolf\u202c\u2066x\u2069",
}

#: Strings that must not appear raw anywhere in the HTML (the HTML-active payloads).
RAW_FORBIDDEN = (
    PAYLOADS["script"],
    PAYLOADS["close-script-img"],
    PAYLOADS["attr-break-img"],
    PAYLOADS["svg-onload"],
    "<img",
    "<svg onload",
    "<!--",
    "\u2028",
    "\u2029",
    "\u202e",
    "\u2066",
)

#: PIO truth of :func:`pio_history`.
PIO_START_S, PIO_END_S, PIO_OMEGA_RAD_S, PIO_AMPLITUDE_DEG = 55.0, 86.0, 2.6, 20.0


def pio_history(duration_s: float = 150.0, rate_hz: float = 50.0) -> FlightHistory:
    """A flight with a calm part and a PIO between PIO_START_S and PIO_END_S (known sinusoid)."""
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    ramp = np.clip((t - PIO_START_S) / 5.0, 0.0, 1.0) * np.clip((PIO_END_S - t) / 3.0, 0.0, 1.0)
    env = np.maximum(ramp, 0.05)
    w = PIO_OMEGA_RAD_S
    target = np.deg2rad(2.0) * np.sin(0.3 * t)
    pitch = np.deg2rad(PIO_AMPLITUDE_DEG) * env * np.sin(w * t) + target
    stick = 0.8 * env * np.sin(w * t + 2.9)
    return FlightHistory(
        time_s=t,
        signals={
            "stick_pitch": stick,
            "pitch": pitch,
            "pitch_rate": np.gradient(pitch, t),
            "pitch_target": target,
            "elevator_cmd": np.clip(stick, -0.5, 0.5),
        },
    )


def record_from_history(history: FlightHistory, file: str = "flight.csv", **kw: Any) -> LogRecord:
    """A LogRecord with the history's signals (the shape a reader returns)."""
    from parsers import CANONICAL_SIGNALS

    signals = {
        name: Signal(
            name, history.time_s, np.asarray(v, dtype=float), CANONICAL_SIGNALS[name], f"CSV.{name}"
        )
        for name, v in history.signals.items()
    }
    return LogRecord(
        file=file,
        format=kw.pop("format", "csv"),
        signals=signals,
        duration_s=float(history.time_s[-1] - history.time_s[0]),
        **kw,
    )


def analysis_doc(**overrides: Any) -> dict[str, Any]:
    """An ``analyse --json`` document for :func:`pio_history` (interfaces.md names)."""
    doc: dict[str, Any] = {
        "axis": "pitch",
        "pilot_model": {
            "kp": 0.6,
            "tl_s": 0.49,
            "ti_s": 0.6,
            "tau_s": 0.18,
            "vaf": 0.85,
            "crossover_rad_s": 2.83,
            "phase_margin_deg": -1.0,
            "window_s": [0.0, 50.0],
        },
        "vehicle_model": {
            "num": [29.1, 126.585],
            "den": [1.0, 7.3, 25.6],
            "delay_s": 0.17,
            "actuator_time_constant_s": 0.076,
            "vaf": 0.95,
        },
        "rate_saturation": {
            "rate_limit_deg_s": 6.0,
            "estimated": True,
            "saturated_fraction": 0.14,
            "intervals_s": [[60.0, 70.0], [75.0, 84.9]],
        },
        "episodes": [
            {
                "start_s": PIO_START_S,
                "end_s": PIO_END_S,
                "frequency_rad_s": PIO_OMEGA_RAD_S,
                "amplitude_deg": PIO_AMPLITUDE_DEG,
                "phase_deg": -170.0,
                "rate_saturated_fraction": 0.5,
                "severity": "severe",
                "category": "II",
                "detectors": ["rover", "scalogram"],
            }
        ],
        "whatif": {
            "pcd": {"t1_s": 0.8, "t2_s": 0.35, "k": 1.0},
            "without_pcd": {"pio": True, "amplitude_deg": 1.8},
            "with_pcd": {"pio": False, "amplitude_deg": 0.5},
            "suppression_ratio": 0.3,
        },
    }
    doc.update(overrides)
    return doc


def hostile_record() -> LogRecord:
    """The PIO flight with a payload in every string a record carries, and NaN in the data."""
    history = pio_history(duration_s=40.0, rate_hz=20.0)
    names = list(PAYLOADS.values())
    file = "/tmp/" + "".join(names) + ".csv"
    base = record_from_history(history, file=file)
    signals = dict(base.signals)
    pitch = signals["pitch"]
    values = pitch.values.copy()
    values[10:30] = math.nan
    values[31] = math.inf
    signals["pitch"] = Signal("pitch", pitch.time_s, values, "rad", PAYLOADS["close-script-img"])
    for p in names:
        signals[f"raw:{p}"] = Signal(f"raw:{p}", pitch.time_s, values, p, p)
    return LogRecord(
        file=base.file,
        format=base.format,
        signals=signals,
        events=tuple(Event(float(i), p[:12] or "text", p, p) for i, p in enumerate(names)),
        parameters={p: float(i) for i, p in enumerate(names)} | {"NAN_PARAM": math.nan},
        diagnostics=tuple(Diagnostic("bad-cells", p, 1, line=2) for p in names)
        + tuple(Diagnostic("note", p, damage=False) for p in names),
        duration_s=base.duration_s,
        vehicle=PAYLOADS["attr-break-img"],
    )


def hostile_doc() -> dict[str, Any]:
    """An analysis document whose strings carry payloads and whose numbers include NaN."""
    doc = analysis_doc()
    doc["episodes"] = [
        dict(
            doc["episodes"][0],
            severity=PAYLOADS["script"],
            category=PAYLOADS["comment"],
            detectors=list(PAYLOADS.values()),
            phase_deg=math.nan,
        ),
    ]
    doc["pilot_model"] = dict(doc["pilot_model"], vaf=math.nan)
    doc["diagnostics"] = [{"kind": "note", "message": p} for p in PAYLOADS.values()]
    return doc


class _Collect(HTMLParser):
    """Every start tag with its attributes, and the text of each <script>/<style> element."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.blocks: list[tuple[str, dict[str, str | None], str]] = []
        self._open: tuple[str, dict[str, str | None]] | None = None
        self._text: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append((tag, dict(attrs)))
        if tag in ("script", "style"):
            self._open = (tag, dict(attrs))
            self._text = []

    def handle_data(self, data: str) -> None:
        if self._open is not None:
            self._text.append(data)

    def handle_endtag(self, tag: str) -> None:
        if self._open is not None and tag == self._open[0]:
            self.blocks.append((self._open[0], self._open[1], "".join(self._text)))
            self._open = None


def parse_html(html: str) -> _Collect:
    p = _Collect()
    p.feed(html)
    p.close()
    return p


def check_safe_html(html: str) -> None:
    for bad in RAW_FORBIDDEN:
        assert bad not in html, f"raw {bad!r} in the report"
    parsed = parse_html(html)
    allowed_tags = {
        "html",
        "head",
        "meta",
        "title",
        "style",
        "body",
        "header",
        "main",
        "section",
        "footer",
        "h1",
        "h2",
        "h3",
        "p",
        "span",
        "b",
        "strong",
        "div",
        "ul",
        "li",
        "table",
        "thead",
        "tbody",
        "tr",
        "th",
        "td",
        "button",
        "details",
        "summary",
        "script",
        "svg",
        "defs",
        "clippath",
        "rect",
        "line",
        "text",
        "g",
        "path",
        "circle",
    }
    for tag, attrs in parsed.tags:
        assert tag in allowed_tags, f"unexpected element <{tag}>"
        for name, value in attrs.items():
            assert not name.startswith("on"), f"event handler {name} on <{tag}>"
            assert name not in ("href", "src", "action", "formaction", "srcdoc", "style")
            assert "javascript:" not in (value or "").lower()
    scripts = [b for b in parsed.blocks if b[0] == "script"]
    # exactly our data block and our script
    assert [s[1].get("type") for s in scripts] == ["application/json", None]
    data = json.loads(scripts[0][2], parse_constant=lambda c: pytest.fail(f"{c} in JSON"))
    assert isinstance(data, dict)
    for tag, attrs in parsed.tags:
        if tag == "path":
            assert "nan" not in str(attrs.get("d")).lower()
            assert "inf" not in str(attrs.get("d")).lower()


def vehicle_fit(
    num: tuple[float, ...],
    den: tuple[float, ...],
    delay_s: float = 0.0,
    actuator_time_constant_s: float | None = None,
    vaf: float = 1.0,
) -> VehicleModelFit:
    """A vehicle fit of known coefficients (and, where given, a first-order actuator [s])."""
    return VehicleModelFit(
        vehicle=Vehicle(num, den, delay_s),
        vaf=vaf,
        order="second-order" if len(den) > 2 else "first-order",
        input_signal="stick_pitch",
        window_s=(0.0, 1.0),
        used_fraction=1.0,
        sample_rate_hz=50.0,
        actuator=None
        if actuator_time_constant_s is None
        else ActuatorFit(actuator_time_constant_s, 0.0, 1.0, 1.0),
    )


def pilot_window(start_s: float, end_s: float, kp: float, confidence: str = "low") -> PilotModelFit:
    """A sliding-window pilot fit with the given span [s], gain and confidence word."""
    nan = math.nan
    return PilotModelFit(
        params=Pilot(kp, 0.0, 0.0, 0.2),
        std=Pilot(nan, nan, nan, nan),
        covariance=(),
        vaf=0.5,
        window_s=(start_s, end_s),
        method="time-domain",
        confidence=confidence,  # type: ignore[arg-type]
        response_std_db=nan,
        response_std_deg=nan,
    )
