"""Render one :class:`ReportInput` into one self-contained HTML page.

The page is a Jinja2 template with autoescape on; its stylesheet and script are package files
(``templates/report.css``, ``templates/report.js``) inlined verbatim, and the Content-Security-Policy
allows exactly those two texts by their SHA-256 hashes, computed here from the same strings that are
written into the page. Data reaches the script only through a ``<script type="application/json">``
block written by :func:`~pio_inspect.report.safety.script_json`.
"""

from __future__ import annotations

import os
from dataclasses import asdict
from functools import lru_cache
from importlib import resources
from pathlib import Path

import jinja2
from markupsafe import Markup

from .content import build_content
from .model import ReportInput
from .safety import content_security_policy, script_json

__all__ = ["asset_texts", "render_report", "write_report"]

_TEMPLATE = "report.html.j2"


@lru_cache(maxsize=1)
def asset_texts() -> tuple[str, str]:
    """The exact stylesheet and script texts the page inlines (also what the CSP hashes)."""
    base = resources.files("pio_inspect.report") / "templates"
    style = (base / "report.css").read_text(encoding="utf-8")
    script = (base / "report.js").read_text(encoding="utf-8")
    for name, text, closer in (("report.css", style, "</style"), ("report.js", script, "</script")):
        if closer in text.lower():
            raise RuntimeError(f"the report asset {name} contains {closer!r} and cannot be inlined")
    return style, script


@lru_cache(maxsize=1)
def _environment() -> jinja2.Environment:
    base = resources.files("pio_inspect.report") / "templates"
    source = (base / _TEMPLATE).read_text(encoding="utf-8")
    env = jinja2.Environment(
        loader=jinja2.DictLoader({_TEMPLATE: source}),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=False,
        lstrip_blocks=False,
    )
    return env


def render_report(inp: ReportInput) -> str:
    """The report as one HTML document.

    Parameters
    ----------
    inp
        What to show; sections it lacks say "not available: <reason>".

    Returns
    -------
    str
        A complete, self-contained HTML page (UTF-8 text).
    """
    content = build_content(inp)
    style, script = asset_texts()
    frames = {k: asdict(v) for k, v in content.evidence.frames.items()}
    data = {
        "frames": frames,
        "episodes": [[round(a, 2), round(b, 2)] for a, b in content.episode_bounds_s],
        "duration_s": next(iter(frames.values()))["x1"] if frames else 0.0,
        "log_offset_s": content.log_offset_s,
    }
    html = (
        _environment()
        .get_template(_TEMPLATE)
        .render(
            c=content,
            csp=content_security_policy([script], [style]),
            style_text=Markup(style),
            script_text=Markup(script),
            data_json=Markup(script_json(data)),
        )
    )
    return html


def write_report(inp: ReportInput, path: str | os.PathLike[str]) -> Path:
    """Render and write the report to ``path`` (UTF-8); return the path written."""
    out = Path(path)
    out.write_text(render_report(inp), encoding="utf-8")
    return out
