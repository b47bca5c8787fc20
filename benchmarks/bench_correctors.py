"""What the four correctors cost ``analyse``: one command, against ``--compensators pcd`` in the same run.

    python benchmarks/bench_correctors.py [--repeat 3] [--compare DIR [--cold]]

Times :func:`pio_inspect.analysis.analyse_record` on the shipped sample
(sample_logs/pio_flight.csv) with the what-if's correctors set to ``pcd`` alone and to all four
(the default: ``pcd``, ``pcd_optimised``, ``phase_compensated_rate_limiter``, ``command_gain``),
alternating, after one warm-up of each (numba's cache loaded, the log read once). Prints the best
and the median of each (CPU and wall time), their difference (the budget: at most 10 s) and the
optimiser's share (the ``pcd_optimised`` search alone, timed on the same loop).

``--compare DIR`` also runs ``analyse`` on the sample (all four correctors) as a whole process from
this tree and from another checkout ``DIR`` (e.g. the commit before a change to the compiled loop),
alternating, and prints the CPU time of each and their ratio: warm (numba's on-disk cache of each
tree filled by a first run) and, with ``--cold``, with an empty numba cache each time
(``NUMBA_CACHE_DIR`` set to a fresh folder: every compiled function compiled again).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import resource
import statistics
import subprocess
import sys
import tempfile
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


def _analyse_cpu(root: Path, cache_dir: str | None) -> float:
    """CPU time [s] of one ``analyse`` of the sample, a fresh process run from ``root``."""
    env = dict(os.environ, PYTHONPATH=str(root))
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(
        [sys.executable, "-m", "pio_inspect.cli", "analyse", str(SAMPLE), "--json", os.devnull],
        cwd=root,
        env=env,
        check=False,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def compare(other: Path, repeat: int, cold: bool) -> None:
    """``analyse`` as a process from this tree and from ``other`` (module docstring)."""
    roots = {"this tree": ROOT, f"{other}": other.resolve()}
    modes = [("warm", False)] + ([("cold", True)] if cold else [])
    for root in roots.values():  # fill each tree's cache
        _analyse_cpu(root, None)
    for mode, empty in modes:
        cpu: dict[str, list[float]] = {k: [] for k in roots}
        for _ in range(repeat):
            for k, root in roots.items():
                with tempfile.TemporaryDirectory() as tmp:
                    cpu[k].append(_analyse_cpu(root, tmp if empty else None))
        for k, ts in cpu.items():
            print(f"analyse as a process, {mode}, {k}: CPU median {statistics.median(ts):6.2f} s")
        a, b = (statistics.median(ts) for ts in cpu.values())
        print(f"  ratio this tree / {other}: {a / b:.2f} ({mode})")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--compare", type=Path, metavar="DIR", help="another checkout to time against")
    ap.add_argument("--cold", action="store_true", help="with --compare: also with an empty cache")
    args = ap.parse_args(argv)
    if args.compare is not None:
        compare(args.compare, args.repeat, args.cold)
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
