"""Benchmark: start-up and whole-process speed of the command line, against baselines in the same run.

    python benchmarks/bench_startup.py [--hours 1] [--repeat 3] [--compare DIR] [--skip-analyse]

Every command runs as a whole fresh process (``python -m pio_inspect.cli ...``, as a user types it),
``--repeat`` times after one untimed warm-up (numba's cache and the file cache are then warm), and
the median wall and CPU (user + system) times are kept. The baselines, measured in the same run:

1. ``python -c "import numpy"``: ``--version``, ``--help`` and every ``CMD --help`` against it
   (target: within 2.5x);
2. pymavlink's read-everything loop (``mavlogfile`` + ``recv_match()`` over every message, in
   process, as benchmarks/bench_tlog.py times it) on the 1-hour tlog that bench_tlog.py generates
   (cached under benchmarks/out/), timed right before and right after the ``info`` runs (the lower
   CPU time is the baseline): ``info`` on that tlog as a whole process against it (target: at least
   20x faster);
3. ``analyse sample_logs/pio_flight.csv`` as a whole process, with ``--compare DIR`` also for the
   checkout DIR (e.g. an export of the commit before a change): no slower than before.

It also reports numba's cost in a fresh process beside the warm figure: the sample tlog read as
``info`` reads it (the numpy walk of clean stretches, which must not load numba), ``import numba``,
then the compiled tlog walker (used only for damaged stretches) and the simulator's actuator kernel
loaded from the cache on their first call, against the same call warm. On a shared, loaded machine the CPU times are the fairer comparison; the
targets are judged on them (wall times are printed beside).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_tlog import generate, pymavlink_loop  # noqa: E402

SAMPLE = ROOT / "sample_logs" / "pio_flight.csv"
SAMPLE_TLOG = ROOT / "sample_logs" / "pio_flight.tlog"
COMMANDS = ("info", "analyse", "whatif", "optimise", "hq", "score", "history", "batch")


def _run(argv: list[str], root: Path) -> tuple[float, float]:
    """Run ``argv`` in a fresh process with ``root`` first on the path; its (wall, CPU) seconds."""
    env = {**os.environ, "PYTHONPATH": str(root)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    r = subprocess.run(argv, cwd=root, env=env, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if r.returncode not in (0, 3, 4):
        raise SystemExit(f"{' '.join(argv)} failed ({r.returncode}): {r.stderr.strip()[-400:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def timed(argv: list[str], root: Path, repeat: int) -> tuple[float, float]:
    """Median (wall, CPU) of ``repeat`` runs after one untimed warm-up. [s]"""
    _run(argv, root)
    runs = [_run(argv, root) for _ in range(repeat)]
    return statistics.median(w for w, _ in runs), statistics.median(c for _, c in runs)


def cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "pio_inspect.cli", *args]


def numba_load(root: Path) -> dict[str, float]:
    """numba in a fresh process: import, first (cache-loading) and warm calls of two kernels. [s CPU]

    First the sample tlog is read as ``info`` reads it (the numpy walk: numba must not load), then
    numba is imported, then the compiled tlog walker (``walker="compiled"``, the walk of damaged
    stretches) and the simulator's actuator kernel are called twice each. A checkout whose reader
    has no ``walker`` argument (before the numpy walk) always walks with the compiled walker.
    """
    code = textwrap.dedent(
        f"""
        import inspect, sys, time
        sys.path.insert(0, {str(root)!r})
        import numpy as np
        import pio_inspect  # sets numba's cache folder
        pc = time.process_time  # CPU: on a loaded machine the fairer measure
        from parsers._mavlink_fast import scan_fast
        names = ["ATTITUDE", "RC_CHANNELS", "SERVO_OUTPUT_RAW", "HEARTBEAT"]
        t0 = pc(); scan_fast({str(SAMPLE_TLOG)!r}, names); t1 = pc()
        loaded = "numba" in sys.modules
        t2 = pc(); import numba; t3 = pc()
        kw = {{"walker": "compiled"}} if "walker" in inspect.signature(scan_fast).parameters else {{}}
        t4 = pc(); scan_fast({str(SAMPLE_TLOG)!r}, names, **kw); t5 = pc()
        scan_fast({str(SAMPLE_TLOG)!r}, names, **kw); t6 = pc()
        from pio_inspect.sim.kernel import rate_limited_actuator
        u = np.sin(np.arange(2000) * 0.01)
        t7 = pc(); rate_limited_actuator(u, 0.01, 0.05, 0.5); t8 = pc()
        rate_limited_actuator(u, 0.01, 0.05, 0.5); t9 = pc()
        print(t1 - t0, int(loaded), t3 - t2, t5 - t4, t6 - t5, t8 - t7, t9 - t8)
        """
    )
    _run([sys.executable, "-c", code], root)  # warm-up: compiles into the cache where it is cold
    env = {**os.environ, "PYTHONPATH": str(root)}
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=root, env=env, capture_output=True, text=True, check=True
    )
    auto, loaded, imp, walk_first, walk_warm, act_first, act_warm = (
        float(v) for v in out.stdout.split()
    )
    return {
        "auto": auto,
        "auto_loaded_numba": loaded,
        "import": imp,
        "walk_first": walk_first,
        "walk_warm": walk_warm,
        "act_first": act_first,
        "act_warm": act_warm,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--hours", type=float, default=1.0, help="length of the tlog for info [h]")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs of each command (median)")
    ap.add_argument(
        "--compare",
        metavar="DIR",
        type=Path,
        help="another checkout (e.g. `git archive` of the commit before a change) timed alike",
    )
    ap.add_argument("--skip-analyse", action="store_true", help="skip analyse on the sample")
    args = ap.parse_args()
    roots = [("this checkout", ROOT)]
    if args.compare is not None:
        roots.append((f"compare {args.compare}", args.compare.resolve()))

    tlog = generate(args.hours)
    print(f"tlog: {tlog} ({tlog.stat().st_size / 1e6:.1f} MB)")
    numpy_wall, numpy_cpu = timed([sys.executable, "-c", "import numpy"], ROOT, args.repeat)
    print(f'baseline python -c "import numpy":   {numpy_wall:6.3f} s wall, {numpy_cpu:6.3f} s CPU')
    # each measurement runs on every root in turn, so a change of the machine's load falls on all
    print("\n" + "".join(f"{label:>44}" for label, _ in roots))
    startup = [("--version", cli("--version")), ("--help", cli("--help"))]
    startup += [(f"{c} --help", cli(c, "--help")) for c in COMMANDS]
    worst = dict.fromkeys((label for label, _ in roots), 0.0)
    for name, argv in startup:
        cells = []
        for label, root in roots:
            wall, cpu = timed(argv, root, args.repeat)
            worst[label] = max(worst[label], cpu / numpy_cpu)
            cells.append(f"{wall:6.3f} s, {cpu:6.3f} s CPU = {cpu / numpy_cpu:5.2f}x numpy")
        print(f"{name:<16}" + "".join(f"{c:>44}" for c in cells))
    print(
        "worst start-up  "
        + "".join(f"{f'{w:.2f}x import numpy (CPU)':>44}" for w in worst.values())
        + "   (target <= 2.5x)"
    )
    ok = worst[roots[0][0]] <= 2.5
    # the loop right before and right after the info runs; the lower CPU time (the higher bar)
    # is the baseline, so that a quieter machine during one of them does not flatter the ratio
    loops = [pymavlink_loop(tlog, None)]
    runs = [timed(cli("info", str(tlog)), root, args.repeat) for _, root in roots]
    loops.append(pymavlink_loop(tlog, None))
    t_all, c_all, n_all, _ = min(loops, key=lambda r: r[1])
    print(
        f"baseline pymavlink read-all loop: {t_all:.2f} s wall, {c_all:.2f} s CPU ({n_all} "
        f"messages; the lower of {', '.join(f'{r[1]:.2f}' for r in loops)} s CPU before and after)"
    )
    cells = []
    for (_, root), (wall, cpu) in zip(roots, runs, strict=True):
        cells.append(f"{wall:6.3f} s, {cpu:6.3f} s CPU = {c_all / cpu:5.1f}x loop")
        ok = ok and (root != ROOT or c_all / cpu >= 20)
    print(f"info {args.hours:g} h tlog" + "".join(f"{c:>44}" for c in cells) + "   (target >= 20x)")
    if not args.skip_analyse:
        cells = []
        for _, root in roots:
            wall, cpu = timed(cli("analyse", str(SAMPLE)), root, args.repeat)
            cells.append(f"{wall:6.3f} s, {cpu:6.3f} s CPU")
        print(f"{'analyse sample':<16}" + "".join(f"{c:>44}" for c in cells) + "   (no slower)")
    print(
        "\nthe ratios are of CPU times (user + system; on a loaded machine the fairer measure); the "
        "wall times are printed beside them"
    )
    for label, root in roots:
        n = numba_load(root)
        print(
            f"numba in a fresh process ({label}): the sample tlog read as info reads it "
            f"{n['auto']:.3f} s ({'numba loaded' if n['auto_loaded_numba'] else 'numba not loaded'}); "
            f"import numba {n['import']:.3f} s; compiled tlog walker (damaged stretches) "
            f"{n['walk_first']:.3f} s first call (the kernels from the cache) vs "
            f"{n['walk_warm']:.3f} s warm; actuator kernel {n['act_first']:.3f} s first vs "
            f"{n['act_warm']:.4f} s warm (CPU)"
        )
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
