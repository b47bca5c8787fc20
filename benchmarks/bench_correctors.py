"""What the four correctors cost ``analyse``: one command, against ``--compensators pcd`` in the same run.

    python benchmarks/bench_correctors.py [--repeat 3]

Times :func:`pio_inspect.analysis.analyse_record` on the shipped sample
(sample_logs/pio_flight.csv) with the what-if's correctors set to ``pcd`` alone and to all four
(the default: ``pcd``, ``pcd_optimised``, ``phase_compensated_rate_limiter``, ``command_gain``),
alternating, after one warm-up of each (numba's cache loaded, the log read once). Prints the best
and the median of each (CPU and wall time), their difference (the budget: at most 10 s) and the
optimiser's share (the ``pcd_optimised`` search alone, timed on the same loop).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from parsers import read_log  # noqa: E402
from pio_inspect.analysis import AnalyseOptions, analyse_record  # noqa: E402
from pio_inspect.whatif.correctors import CORRECTOR_NAMES, optimised_pcd  # noqa: E402
from pio_inspect.whatif.replay import _config, _loop  # noqa: E402

SAMPLE = ROOT / "sample_logs" / "pio_flight.csv"
BUDGET_S = 10.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    record = read_log(SAMPLE)
    options = {
        "pcd": AnalyseOptions(compensators=("pcd",)),
        "all four": AnalyseOptions(compensators=CORRECTOR_NAMES),
    }
    times: dict[str, list[float]] = {k: [] for k in options}
    cpu: dict[str, list[float]] = {k: [] for k in options}
    for o in options.values():  # warm-up
        analyse_record(record, o)
    result = None
    for _ in range(args.repeat):
        for k, o in options.items():
            t, c = time.perf_counter(), time.process_time()
            result = analyse_record(record, o)
            times[k].append(time.perf_counter() - t)
            cpu[k].append(time.process_time() - c)
    for k, ts in cpu.items():
        print(
            f"analyse, --compensators {k:<9}: CPU best {min(ts):6.2f} s, median {statistics.median(ts):6.2f} s"
        )
    print(
        "added by the other three, CPU: median "
        f"{statistics.median(cpu['all four']) - statistics.median(cpu['pcd']):.2f} s "
        "(wall times below; on a shared machine the CPU time is the steadier measure)"
    )
    for k, ts in times.items():
        print(
            f"analyse, --compensators {k:<9}: best {min(ts):6.2f} s, median {statistics.median(ts):6.2f} s"
        )
    extra = statistics.median(times["all four"]) - statistics.median(times["pcd"])
    best_extra = min(times["all four"]) - min(times["pcd"])
    verdict = "within" if extra <= BUDGET_S else "OVER"
    print(
        f"added by the other three: median {extra:.2f} s, best {best_extra:.2f} s ({verdict} the {BUDGET_S:g} s budget)"
    )
    assert result is not None
    assert result.vehicle_model is not None
    notes: list[str] = []
    loop = _loop(
        record, result.vehicle_model, result.rate_saturation, 1.0, result.stick_full_scale_rad, notes
    )
    w = result.whatif
    assert w is not None
    assert w.pilot is not None
    cfg = _config(loop, w.pilot, 60.0)
    ts = []
    for _ in range(args.repeat):
        t = time.perf_counter()
        optimised_pcd(dataclasses.replace(cfg))
        ts.append(time.perf_counter() - t)
    print(
        f"of which the pcd_optimised search (eq. 5, T1 and T2 free): median {statistics.median(ts):.2f} s"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
