"""Speed of ``fly``: a 120 s session at 100 Hz against JSBSim's bare loop, in the same run.

    python benchmarks/bench_fly.py [--aircraft c172p] [--repeats 3]

Times, each the best of ``--repeats``:
(1) JSBSim's bare loop: the same aircraft loaded and trimmed at the same condition, then
    ``FGFDMExec.run()`` 12 000 times with the stick fixed (the floor no session can beat);
(2) the flown session alone (:func:`pio_inspect.fly.fly_open`: pilot, PCD, actuator and JSBSim);
(3) the whole session (:func:`pio_inspect.fly.fly`: load, trim, fly) and its truth document;
(4) the command end to end (``pio-inspect fly ... --out s.csv``) in a fresh process, once;
(5) the flown session loop with each corrector of the what-if between stick and actuator (its own
    step, called as plain Python each JSBSim step), against (2).
Prints wall and CPU seconds and the ratios to (1). Target (the issue): (3) under 2 s.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pio_inspect.config import ActuatorConfig, InputConfig, PilotConfig  # noqa: E402
from pio_inspect.fly import FlightCondition, SessionSpec, fly, fly_open, open_aircraft  # noqa: E402
from pio_inspect.fly.record import truth  # noqa: E402
from pio_inspect.sim.tasks import GainSchedule, Remnant  # noqa: E402

D = math.pi / 180.0
DURATION_S = 120.0
DT_S = 0.01


def best(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    """Best wall and CPU seconds of ``repeats`` calls."""
    wall = cpu = math.inf
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall = min(wall, time.perf_counter() - w0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--aircraft", default="c172p")
    ap.add_argument("--speed-kt", type=float, default=100.0)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    cond = FlightCondition(speed_m_s=args.speed_kt * 1852 / 3600, altitude_m=1524.0)
    spec = SessionSpec(
        aircraft=args.aircraft,
        condition=cond,
        pilot=PilotConfig(kp=1.0, tl_s=0.49, ti_s=0.6, tau_s=0.18),
        task=InputConfig(
            kind="sines",
            amplitudes_rad=(2 * D, 1.2 * D, 0.6 * D),
            frequencies_rad_s=(0.31, 0.73, 1.57),
            duration_s=DURATION_S,
        ),
        actuator=ActuatorConfig(time_constant_s=0.05, rate_limit_rad_s=20 * D),
        remnant=Remnant(std_rad=0.3 * D, seed=1),
        gain_schedule=GainSchedule((40.0, 50.0, 85.0, 90.0), (1.0, 4.0, 4.0, 1.0)),
        dt_s=DT_S,
    )
    steps = round(DURATION_S / DT_S)

    def bare() -> None:
        ac = open_aircraft(args.aircraft, cond, dt_s=DT_S)
        run = ac.fdm.run
        t0 = time.perf_counter()
        for _ in range(steps + 1):
            run()
        bare_loop.append(time.perf_counter() - t0)

    def session_only() -> None:
        ac = open_aircraft(args.aircraft, cond, dt_s=DT_S)
        t0 = time.perf_counter()
        fly_open(ac, spec)
        loop.append(time.perf_counter() - t0)

    def whole() -> None:
        truth(fly(spec))

    bare_loop: list[float] = []
    loop: list[float] = []
    open_w, open_c = best(lambda: open_aircraft(args.aircraft, cond, dt_s=DT_S), args.repeats)
    best(bare, args.repeats)
    best(session_only, args.repeats)
    whole_w, whole_c = best(whole, args.repeats)
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "pio_inspect.cli", "fly", args.aircraft, "--rate-limit", "20"]
        cmd += ["--gain-schedule", "40:1,50:4,85:4,90:1", "--out", str(Path(tmp) / "s.csv")]
        w0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, cwd=ROOT)
        cli_w = time.perf_counter() - w0
    from pio_inspect.loop import PCD, CommandGain, PhaseCompensatedRateLimiter

    comps = {
        "pcd": PCD(0.8, 0.35),
        "command_gain": CommandGain(0.5),
        "phase_compensated_rate_limiter": PhaseCompensatedRateLimiter.for_actuator(20 * D),
    }
    with_comp: dict[str, float] = {}
    for name, comp in comps.items():
        runs: list[float] = []
        cspec = dataclasses.replace(spec, compensator=comp)
        for _ in range(args.repeats):
            ac = open_aircraft(args.aircraft, cond, dt_s=DT_S)
            t0 = time.perf_counter()
            fly_open(ac, cspec)
            runs.append(time.perf_counter() - t0)
        with_comp[name] = min(runs)
    b = min(bare_loop)
    s = min(loop)
    print(
        f"{args.aircraft}, {DURATION_S:.0f} s at {1 / DT_S:.0f} Hz ({steps} steps), best of {args.repeats}"
    )
    print(f"  load + trim                      {open_w:6.3f} s wall  {open_c:6.3f} s CPU")
    print(f"  (1) JSBSim bare loop             {b:6.3f} s wall  ratio 1.00")
    print(f"  (2) flown session loop           {s:6.3f} s wall  ratio {s / b:4.2f}")
    print(
        f"  (3) fly() + truth (load, trim)   {whole_w:6.3f} s wall  {whole_c:6.3f} s CPU  ratio {whole_w / b:4.2f}"
    )
    print(f"  (4) pio-inspect fly --out (CLI)  {cli_w:6.3f} s wall (fresh process, imports included)")
    for name, t in with_comp.items():
        print(f"  (5) flown loop with {name:<31} {t:6.3f} s wall  ratio to (2) {t / s:4.2f}")
    verdict = "meets" if whole_w < 2.0 else "misses"
    print(f"  target: (3) under 2 s: {verdict} ({whole_w:.2f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
