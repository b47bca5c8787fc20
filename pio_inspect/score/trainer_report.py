"""The trainer report: the ranking across pilots, each pilot's trend and sessions, the explanations.

Same safety rules as the analysis report (docs/report.md, "Safety"), with its machinery
(:mod:`pio_inspect.report.safety`): Jinja2 with autoescape on, every attribute quoted, names and
file names through ``display_text``, no script at all, no log string in ``href``/``src``, and a
Content-Security-Policy allowing exactly the page's one stylesheet by its hash. The trend charts
are inline SVG built from numbers only.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import jinja2
from markupsafe import Markup

from ..errors import PioInspectError
from ..report.safety import content_security_policy, display_text
from .model import SUBSCORE_NAMES, WEIGHTS, PilotStanding

__all__ = ["TRAINER_STYLE", "render_trainer_report", "write_trainer_report"]

TRAINER_STYLE = """
body { font: 14px/1.4 system-ui, sans-serif; margin: 2em; color: #222; max-width: 70em; }
table { border-collapse: collapse; margin: 1em 0; }
th, td { border: 1px solid #ccc; padding: 0.3em 0.6em; text-align: left; vertical-align: top; }
th { background: #f3f3f3; }
.num { text-align: right; font-variant-numeric: tabular-nums; }
.note { color: #555; }
svg { background: #fafafa; border: 1px solid #ddd; }
"""

_TEMPLATE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta http-equiv="Content-Security-Policy" content="{{ csp }}">
<title>pio-inspect trainer report</title>
<style>{{ style }}</style>
</head>
<body>
<h1>Trainer report</h1>
<p class="note">Scores are 0-100, higher is better; the PIO rating estimate runs 1 (no tendency) to
6 (divergent oscillation in normal control). Composite weights: {{ weights }}. A PIO rating of 4 or
worse caps the score (50, 35, 20 at 4, 5, 6).</p>
<h2>Ranking</h2>
<p class="note">"own mean" is the mean of each pilot's sessions as they were scored. The ranking
follows "compared"{% if basis %}: every scored session recomputed on the sub-scores all of them have
({{ basis }}){% endif %}; a pilot who lost control in a session ranks below every pilot who did
not. Sessions without a score are counted but not averaged.</p>
<table>
<thead><tr><th class="num">rank</th><th>pilot</th><th class="num">sessions</th>
<th class="num">own mean</th><th class="num">compared</th><th class="num">control lost [sessions]</th><th class="num">trend [points/session]</th><th class="num">worst PIO rating</th></tr></thead>
<tbody>
{% for p in ranking %}
<tr><td class="num">{{ p.rank }}</td><td><a href="#pilot-{{ p.anchor }}">{{ p.name }}</a></td>
<td class="num">{{ p.sessions }}</td><td class="num">{{ p.mean }}</td><td class="num">{{ p.compared }}</td><td class="num">{{ p.lost }}</td><td class="num">{{ p.trend }}</td>
<td class="num">{{ p.worst }}</td></tr>
{% endfor %}
</tbody>
</table>
{% for p in pilots %}
<h2 id="pilot-{{ p.anchor }}">{{ p.name }}</h2>
<svg width="{{ p.chart.width }}" height="{{ p.chart.height }}" viewBox="0 0 {{ p.chart.width }} {{ p.chart.height }}" role="img" aria-label="score by session">
<line x1="40" y1="{{ p.chart.y0 }}" x2="{{ p.chart.width - 10 }}" y2="{{ p.chart.y0 }}" stroke="#999" stroke-width="1"></line>
<line x1="40" y1="{{ p.chart.y100 }}" x2="{{ p.chart.width - 10 }}" y2="{{ p.chart.y100 }}" stroke="#ddd" stroke-width="1"></line>
<text x="4" y="{{ p.chart.y0 }}" font-size="11">0</text><text x="4" y="{{ p.chart.y100 + 10 }}" font-size="11">100</text>
<polyline points="{{ p.chart.points }}" fill="none" stroke="#1f5fa8" stroke-width="2"></polyline>
{% for c in p.chart.dots %}<circle cx="{{ c[0] }}" cy="{{ c[1] }}" r="3" fill="#1f5fa8"></circle>{% endfor %}
</svg>
<table>
<thead><tr><th class="num">#</th><th>log</th><th class="num">score</th><th class="num">PIO rating</th>
{% for n in subscore_names %}<th class="num">{{ n }}</th>{% endfor %}</tr></thead>
<tbody>
{% for s in p.sessions %}
<tr><td class="num">{{ s.n }}</td><td>{{ s.file }}</td><td class="num">{{ s.score }}{% if s.reason %} <span class="note">({{ s.reason }})</span>{% endif %}</td><td class="num">{{ s.rating }}</td>
{% for v in s.subs %}<td class="num">{{ v }}</td>{% endfor %}</tr>
{% endfor %}
</tbody>
</table>
{% if p.latest %}
<h3>The latest session, in words</h3>
<ul>
<li>{% if p.latest.rating == "n/a" %}PIO rating: {{ p.latest.reason }}{% else %}PIO rating {{ p.latest.rating }}: {{ p.latest.reason }}{% endif %}</li>
{% for e in p.latest.explanations %}<li><strong>{{ e[0] }}</strong>{% if e[1] %} ({{ e[1] }}){% endif %}: {{ e[2] }}</li>{% endfor %}
</ul>
{% endif %}
{% endfor %}
</body>
</html>
"""


def _num(v: Any, digits: int = 1) -> str:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        return "n/a"
    return f"{v:.{digits}f}"


def _chart(scores: Sequence[float | None], width: int = 420, height: int = 140) -> dict[str, Any]:
    y0, y100 = height - 15, 10
    finite = [
        (i, float(s)) for i, s in enumerate(scores) if isinstance(s, int | float) and math.isfinite(s)
    ]
    n = max(len(scores) - 1, 1)
    dots = [
        (
            round(40 + (width - 60) * i / n, 1),
            round(y0 - (y0 - y100) * min(max(s, 0.0), 100.0) / 100.0, 1),
        )
        for i, s in finite
    ]
    return {
        "width": width,
        "height": height,
        "y0": y0,
        "y100": y100,
        "points": " ".join(f"{x},{y}" for x, y in dots),
        "dots": dots,
    }


def render_trainer_report(
    standings: Sequence[PilotStanding], sessions: Mapping[str, Sequence[Mapping[str, Any]]]
) -> str:
    """The trainer report as one HTML page.

    Parameters
    ----------
    standings
        The ranking (:func:`~pio_inspect.score.rank_pilots`).
    sessions
        Pilot -> that pilot's session documents (``SessionScore.to_dict()``), oldest first.
    """
    anchors = {s.pilot: f"p{i}" for i, s in enumerate(standings)}
    ranking = [
        {
            "rank": s.rank,
            "name": display_text(s.pilot, 60),
            "anchor": anchors[s.pilot],
            "sessions": s.sessions,
            "mean": _num(s.mean_score),
            "compared": _num(s.common_score),
            "lost": s.losses_of_control,
            "trend": "n/a" if s.trend_per_session is None else f"{s.trend_per_session:+.1f}",
            "worst": "n/a" if s.worst_pio_rating is None else s.worst_pio_rating,
        }
        for s in standings
    ]
    pilots = []
    for s in standings:
        docs = list(sessions.get(s.pilot, ()))
        rows = []
        for i, d in enumerate(docs, 1):
            subs = d.get("subscores", {}) if isinstance(d.get("subscores"), dict) else {}
            rows.append(
                {
                    "n": i,
                    "file": display_text(d.get("file", ""), 80),
                    "score": _num(d.get("score")),
                    "reason": display_text(d.get("score_reason", "") or "", 200),
                    "rating": _num(d.get("pio_rating"), 0),
                    "subs": [_num(subs.get(n)) for n in SUBSCORE_NAMES],
                }
            )
        latest = None
        if docs:
            last = docs[-1]
            ev = last.get("evidence", {}) if isinstance(last.get("evidence"), dict) else {}
            latest = {
                "rating": _num(last.get("pio_rating"), 0),
                "reason": display_text(last.get("pio_rating_reason", ""), 300),
                "explanations": [
                    (
                        n.replace("_", " "),
                        _num(ev[n].get("value")) if isinstance(ev.get(n), dict) else "",
                        display_text(ev[n].get("explanation", ""), 500),
                    )
                    for n in SUBSCORE_NAMES
                    if isinstance(ev.get(n), dict)
                ],
            }
        pilots.append(
            {
                "name": display_text(s.pilot, 60),
                "anchor": anchors[s.pilot],
                "chart": _chart([d.get("score") for d in docs]),
                "sessions": rows,
                "latest": latest,
            }
        )
    env = jinja2.Environment(autoescape=True, undefined=jinja2.StrictUndefined)
    weights = ", ".join(f"{k.replace('_', ' ')} {100 * v:.0f}%" for k, v in WEIGHTS.items())
    return env.from_string(_TEMPLATE).render(
        csp=content_security_policy([], [TRAINER_STYLE]),
        style=Markup(TRAINER_STYLE),
        ranking=ranking,
        pilots=pilots,
        subscore_names=[n.replace("_", " ") for n in SUBSCORE_NAMES],
        weights=weights,
        basis=", ".join(
            n.replace("_", " ") for n in next((s.score_basis for s in standings if s.score_basis), ())
        ),
    )


def write_trainer_report(
    path: str | os.PathLike[str],
    standings: Sequence[PilotStanding],
    sessions: Mapping[str, Sequence[Mapping[str, Any]]],
) -> Path:
    """Render :func:`render_trainer_report` to ``path``; return the path."""
    out = Path(path)
    try:
        out.write_text(render_trainer_report(standings, sessions), encoding="utf-8")
    except OSError as exc:
        raise PioInspectError(
            f"{out}: cannot write the trainer report ({exc.strerror or exc}); choose a writable path."
        ) from exc
    return out
