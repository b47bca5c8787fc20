"""The batch's index page: one table of every log, linking each report (same safety rules as the report).

Jinja2 with autoescape on, every attribute quoted, log strings through
:func:`~pio_inspect.report.safety.display_text`, links only to the file names this tool wrote
(``logs/<safe name>-<hash>.html``), no script, and a Content-Security-Policy allowing exactly the
page's one stylesheet by its hash.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import jinja2
from markupsafe import Markup

from ..errors import PioInspectError
from ..report.safety import content_security_policy, display_text

__all__ = ["PAGE_STYLE", "render_index", "write_index"]

#: The stylesheet of the batch and trainer pages (its hash is in the CSP).
PAGE_STYLE = """
body { font: 14px/1.4 system-ui, sans-serif; margin: 2em; color: #222; }
table { border-collapse: collapse; margin: 1em 0; }
th, td { border: 1px solid #ccc; padding: 0.3em 0.6em; text-align: left; vertical-align: top; }
th { background: #f3f3f3; }
.failed { background: #fde8e8; }
.damaged { background: #fff4d6; }
.warning { color: #8a4b00; font-weight: bold; }
.num { text-align: right; font-variant-numeric: tabular-nums; }
.note { color: #555; max-width: 60em; }
svg { background: #fafafa; border: 1px solid #ddd; }
"""

_TEMPLATE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta http-equiv="Content-Security-Policy" content="{{ csp }}">
<title>pio-inspect batch</title>
<style>{{ style }}</style>
</head>
<body>
<h1>pio-inspect batch</h1>
{% if not total %}<p class="warning">No log was found in the folders given{% if not_logs %} (only
{{ not_logs }} file{{ "" if not_logs == 1 else "s" }} that {{ "is not a log" if not_logs == 1 else "are not logs" }},
listed in summary.json){% endif %}.</p>
{% else %}<p>{{ ok }} analysed ({{ damaged }} of them damaged: the result uses what could be recovered;
{{ not_examined }} not examined for PIO: detection was not possible), {{ failed }} failed, {{ total }}
logs in all.{% if not_logs %} Skipped {{ not_logs }} file{{ "" if not_logs == 1 else "s" }}
that {{ "is not a log" if not_logs == 1 else "are not logs" }} (summary.json lists them).{% endif %}</p>
{% endif %}<table>
<thead><tr><th>log</th><th>status</th><th>format</th><th class="num">duration [s]</th>
<th class="num">PIO episodes</th><th>worst</th><th class="num">score</th><th class="num">PIO rating</th>
<th>reason / note</th><th>report</th></tr></thead>
<tbody>
{% for r in rows %}
<tr class="{{ r.css }}">
<td>{{ r.file }}</td><td>{{ r.status }}</td>
<td>{{ r.format }}</td><td class="num">{{ r.duration }}</td>
{% if r.not_examined %}<td colspan="2">not examined</td>
{% else %}<td class="num">{{ r.episodes }}</td><td>{{ r.worst }}</td>{% endif %}
<td class="num">{{ r.score }}</td>
<td class="num">{{ r.rating }}</td>
<td class="note">{{ r.reason }}</td>
<td>{% if r.report %}<a href="{{ r.report }}">report</a>{% endif %}
{% if r.json %} <a href="{{ r.json }}">JSON</a>{% endif %}</td>
</tr>
{% endfor %}
</tbody>
</table>
</body>
</html>
"""

_OWN_LINK = re.compile(r"^logs/[A-Za-z0-9_.-]+\.(html|json)$")


def _env() -> jinja2.Environment:
    return jinja2.Environment(autoescape=True, undefined=jinja2.StrictUndefined)


def _link(value: Any) -> str | None:
    """A link to one of our own outputs, or None (nothing else ever reaches ``href``)."""
    return value if isinstance(value, str) and _OWN_LINK.match(value) else None


def _fmt(value: Any, digits: int = 1) -> str:
    if isinstance(value, bool) or value is None:
        return "" if value is None else str(value)
    if isinstance(value, float):
        return f"{value:.{digits}f}" if math.isfinite(value) else ""
    if isinstance(value, int):
        return str(value)
    return display_text(value, 40)


def _dash(row: dict[str, Any], key: str) -> str:
    """A score or rating of an analysed log, "-" when it has none (a failed log: empty)."""
    if row.get("status") != "ok":
        return ""
    return _fmt(row.get(key)) or "-"


def _damaged(row: dict[str, Any]) -> bool:
    """An analysed log whose reader recovered it from damage (``damaged`` true, or "True" from CSV)."""
    return row.get("status") == "ok" and str(row.get("damaged")).lower() == "true"


def _status(row: dict[str, Any]) -> str:
    return "damaged" if _damaged(row) else display_text(row.get("status", ""), 10)


def _reason(row: dict[str, Any]) -> str:
    """The one reason a row gives: why it failed, why it was not examined, or its verdict (the
    text's own: an oscillation in LOITER is not called a PIO) and its score's note.

    A score note that only repeats the not-examined reason is not shown twice.
    """
    if row.get("status") == "failed":
        return display_text(row.get("message", "") or "", 300)
    parts = []
    not_examined = str(row.get("not_examined_reason") or "")
    verdict = str(row.get("verdict") or "")
    if verdict and not not_examined:  # where detection could not run, its reason says it once
        parts.append(f"verdict: {verdict}")
    if not_examined:
        parts.append(f"not examined: {not_examined}")
    score_reason = str(row.get("score_reason") or "")
    if score_reason and not (not_examined and not_examined in score_reason):
        parts.append(score_reason)
    if _damaged(row):
        parts.append("damaged: the result uses what could be recovered (its report lists the damage)")
    return display_text("; ".join(parts), 700)


def render_index(rows: list[dict[str, Any]], *, not_logs: int = 0) -> str:
    """The index page of a batch's summary rows (as ``summary.json`` lists them).

    A damaged log (read with recovery) shows "damaged" as its status; a log where detection was
    not possible shows "not examined" in place of its episodes; one column gives each row's
    reason (why it failed, why it was not examined, what its score means). ``not_logs`` is the
    count of files skipped as not logs; a page without any log says so.
    """
    shown = [
        {
            "file": display_text(r.get("file", ""), 160),
            "status": _status(r),
            "format": _fmt(r.get("format")),
            "duration": _fmt(r.get("duration_s")),
            "episodes": _fmt(r.get("episodes")),
            "worst": _fmt(r.get("worst_severity")),
            "not_examined": bool(r.get("not_examined_reason")),
            "score": _dash(r, "score"),
            "rating": _dash(r, "pio_rating"),
            "reason": _reason(r),
            "report": _link(r.get("report")),
            "json": _link(r.get("json")),
            "css": "failed" if r.get("status") == "failed" else ("damaged" if _damaged(r) else "ok"),
        }
        for r in rows
    ]
    return (
        _env()
        .from_string(_TEMPLATE)
        .render(
            csp=content_security_policy([], [PAGE_STYLE]),
            style=Markup(PAGE_STYLE),
            rows=shown,
            total=len(rows),
            ok=sum(r.get("status") == "ok" for r in rows),
            not_examined=sum(bool(r.get("not_examined_reason")) for r in rows),
            damaged=sum(_damaged(r) for r in rows),
            not_logs=int(not_logs),
            failed=sum(r.get("status") == "failed" for r in rows),
        )
    )


def write_index(path: Path, rows: list[dict[str, Any]], *, not_logs: int = 0) -> None:
    """Write :func:`render_index` to ``path``."""
    try:
        path.write_text(render_index(rows, not_logs=not_logs), encoding="utf-8")
    except OSError as exc:
        raise PioInspectError(f"{path}: cannot write the index page ({exc.strerror or exc}).") from exc
