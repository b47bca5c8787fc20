"""Benchmark: the regulation fallback's three fits against one, in the same run.

    python benchmarks/bench_pilot_fallback.py [--repeat 3]

The pilot fit of a log without a target is repeated about a slower and a faster reference so that
its uncertainty includes the assumed reference's (docs/identification.md). This times, best of
``--repeat``, on the shipped ``sample_logs/pio_flight.tlog`` (120 s, pitch at 50 Hz, stick at
25 Hz):

1. one output-error fit about the nominal reference (the baseline: what the fallback was),
2. :func:`pio_inspect.identify.fit_pilot_regulation` (the three fits and their spread),
3. the whole analysis without the what-if (``analyse_record``, sliding windows of 30 s),

and prints the ratio of 2 to 1 and the time of 3.
"""

from __future__ import annotations

import argparse
import sys
import timeit
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from parsers import read_log  # noqa: E402
from pio_inspect.analysis import AnalyseOptions, analyse_record  # noqa: E402
from pio_inspect.identify import (  # noqa: E402
    common_grid,
    fit_pilot_regulation,
    fit_pilot_time,
    regulation_errors,
)


def _best(fn: Callable[[], object], repeat: int) -> float:
    """Best wall time of ``repeat`` runs. [s]"""
    return min(timeit.repeat(fn, number=1, repeat=repeat))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per measurement (best kept)")
    args = ap.parse_args(argv)
    record = read_log(ROOT / "sample_logs" / "pio_flight.tlog")
    grid = common_grid({k: record.signals[k] for k in ("stick_pitch", "pitch")})
    stick, dt = grid.values["stick_pitch"], grid.dt_s
    errors = regulation_errors(grid.values["pitch"], dt)
    one = _best(lambda: fit_pilot_time(errors[0], stick, dt, method="regulation-fallback"), args.repeat)
    three = _best(lambda: fit_pilot_regulation(errors, stick, dt), args.repeat)
    whole = _best(lambda: analyse_record(record, AnalyseOptions(whatif=False)), args.repeat)
    print(f"one fit about the nominal reference  {one:7.3f} s")
    print(f"fit_pilot_regulation (three fits)    {three:7.3f} s  ({three / one:.2f}x)")
    print(f"analyse_record, no what-if           {whole:7.3f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
