"""JSON documents: the one serialisation of every ``--json`` output and of the Python API's.

A document is what a ``to_dict()`` method returns (plain dicts and lists, numbers that may be numpy
scalars or arrays, floats that may be NaN). :func:`json_text` is the text ``--json`` writes;
:func:`to_jsonable` the same document as plain Python values (``json.loads(json_text(d)) ==
to_jsonable(d)``).
"""

from __future__ import annotations

import json
import math
from typing import Any

__all__ = ["json_text", "to_jsonable"]


def to_jsonable(obj: Any) -> Any:
    """Make a document JSON-safe: NaN and infinities become None, numpy values plain numbers/lists."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if hasattr(obj, "tolist") and not isinstance(obj, str):
        return to_jsonable(obj.tolist())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def json_text(doc: Any) -> str:
    """The JSON text of a document, as every ``--json`` writes it (indented, UTF-8, no NaN)."""
    return json.dumps(to_jsonable(doc), indent=2, ensure_ascii=False, allow_nan=False) + "\n"
