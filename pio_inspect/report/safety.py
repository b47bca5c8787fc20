"""Safe output of untrusted strings and data into HTML (see docs/report.md, "Safety").

- :func:`display_text` caps a log string's length (at a word boundary) and makes invisible or reordering characters
  (controls, bidi overrides, line and paragraph separators) visible as ``\\uXXXX``; HTML escaping
  itself is the template engine's job (autoescape on).
- :func:`script_json` serialises data for a ``<script type="application/json">`` block: JSON with
  ``<``, ``>``, ``&``, ``'`` and every non-ASCII character (U+2028/9 included) escaped, NaN as null.
- :func:`csp_hash` and :func:`content_security_policy` build a hash-based CSP from the exact script and
  style texts the generator emits, never from the finished page.
"""

from __future__ import annotations

import base64
import hashlib
import json
import math
import unicodedata
from collections.abc import Iterable
from typing import Any

__all__ = [
    "DISPLAY_LIMIT",
    "content_security_policy",
    "csp_hash",
    "display_text",
    "jsonable",
    "script_json",
]

#: Default length cap of a log string shown in the report. [characters]
DISPLAY_LIMIT = 120

_JSON_ESCAPES = {"<": "\\u003c", ">": "\\u003e", "&": "\\u0026", "'": "\\u0027"}


def display_text(text: object, limit: int = DISPLAY_LIMIT) -> str:
    """A log string made safe to show: visible escapes for invisible characters, length-capped.

    Parameters
    ----------
    text
        Any value; converted with ``str``.
    limit
        Maximum length of the result, the ellipsis included. [characters]

    Returns
    -------
    str
        Plain text (still to be HTML-escaped by the template). A text over the cap is cut at its
        last word boundary within it (mid-word only when one word fills most of the cap) and
        ends in an ellipsis.
    """
    out: list[str] = []
    for ch in str(text):
        cat = unicodedata.category(ch)
        # C* = controls, format characters (bidi overrides, zero-width), surrogates, unassigned;
        # Zl/Zp = U+2028/U+2029.
        if ch != " " and (cat[0] == "C" or cat in ("Zl", "Zp")):
            code = ord(ch)
            out.append(f"\\u{code:04x}" if code <= 0xFFFF else f"\\U{code:08x}")
        else:
            out.append(ch)
        if len(out) > limit:
            break
    s = "".join(out)
    if len(s) <= limit:
        return s
    head = s[: max(limit - 1, 0)]
    # cut at the last word boundary, unless that would drop more than half the text kept
    cut = head.rstrip().rfind(" ")
    if cut > len(head) // 2 and s[len(head)] != " ":
        head = head[:cut]
    return head.rstrip() + "…"


def jsonable(obj: Any) -> Any:
    """Plain JSON types: NaN and infinities become None, numpy arrays and scalars plain values."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if hasattr(obj, "tolist") and not isinstance(obj, str):
        return jsonable(obj.tolist())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def script_json(data: Any) -> str:
    """JSON safe to place inside ``<script type="application/json">`` in an HTML page.

    Every ``<``, ``>``, ``&`` and ``'`` and every non-ASCII character (U+2028, U+2029 and bidi
    controls included) is written as a ``\\uXXXX`` escape, so the text can neither close the script
    element nor open a comment; non-finite numbers become ``null``.
    """
    text = json.dumps(jsonable(data), ensure_ascii=True, allow_nan=False, separators=(",", ":"))
    return "".join(_JSON_ESCAPES.get(ch, ch) for ch in text)


def csp_hash(source: str) -> str:
    """The CSP source expression ``'sha256-<base64>'`` of one inline script or style text."""
    digest = hashlib.sha256(source.encode("utf-8")).digest()
    return "'sha256-" + base64.b64encode(digest).decode("ascii") + "'"


def content_security_policy(scripts: Iterable[str], styles: Iterable[str]) -> str:
    """A CSP allowing exactly the given inline scripts and styles and nothing from anywhere else.

    Parameters
    ----------
    scripts, styles
        The exact texts of the ``<script>`` and ``<style>`` elements the generator emits.
    """
    script_src = " ".join(sorted({csp_hash(s) for s in scripts})) or "'none'"
    style_src = " ".join(sorted({csp_hash(s) for s in styles})) or "'none'"
    return (
        "default-src 'none'; "
        f"script-src {script_src}; "
        f"style-src {style_src}; "
        "img-src 'none'; font-src 'none'; connect-src 'none'; object-src 'none'; "
        "base-uri 'none'; form-action 'none'"
    )
