"""pio-inspect: pilot-induced oscillation analysis of flight logs.

The pipeline, one subpackage or module per stage: ``parsers`` (ingestion, a separate package) ->
identification -> rate saturation -> detection -> simulation and what-if -> report. Computation is
pure (arrays and typed records in, typed records out); files and terminals live in ``cli`` and
``commands``.

The Python API (docs/python-api.md) is exported here and loaded on first use, so that importing the
package (and the command line's ``--help``) does not pay for numpy, scipy or numba:

- :func:`read_log` -> :class:`LogRecord` (``record.to_pandas()`` for DataFrames),
- :func:`analyse` -> :class:`AnalysisResult` (``result.to_dict()``, the ``analyse --json`` document),
- :func:`write_report`, the HTML report of one analysis.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from parsers._numba_cache import use_user_cache_dir

if TYPE_CHECKING:
    from parsers import LogError, LogRecord

    from .analysis import AnalyseOptions, AnalysisResult
    from .api import analyse, read_log, write_report
    from .errors import PioInspectError
    from .jsondoc import json_text, to_jsonable

# numba's cache goes to the user's cache folder, not into the installed package (parsers/_numba_cache.py)
use_user_cache_dir()

__version__ = "0.1.0"

__all__ = [
    "AnalyseOptions",
    "AnalysisResult",
    "LogError",
    "LogRecord",
    "PioInspectError",
    "__version__",
    "analyse",
    "json_text",
    "read_log",
    "to_jsonable",
    "write_report",
]

#: Exported name -> the module that defines it (imported on first use).
_LAZY: dict[str, str] = {
    "AnalyseOptions": "pio_inspect.analysis",
    "AnalysisResult": "pio_inspect.analysis",
    "LogError": "parsers",
    "LogRecord": "parsers",
    "PioInspectError": "pio_inspect.errors",
    "analyse": "pio_inspect.api",
    "json_text": "pio_inspect.jsondoc",
    "read_log": "pio_inspect.api",
    "to_jsonable": "pio_inspect.jsondoc",
    "write_report": "pio_inspect.api",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
