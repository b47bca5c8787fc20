"""Speed of the frequency-domain fast paths against their library references, in the same run.

    python benchmarks/bench_freq.py

1. The optimiser's vectorised loop evaluation (one 300-point grid, a population of 60 candidates at
   once) against the reference path: :func:`pio_inspect.freq.loop.analyse_loop` (python-control
   transfer functions, root-refined crossover and peak, adaptive Nyquist) per candidate.
2. The compiled (numba) describing function of the rate-limited actuator against the vectorised
   numpy reference on the harmonic-balance search grid (32 x 28 pairs), and on single points (as
   Newton polishing calls it).
3. Whole runs: ``optimise_pilot`` on the paper's UAV (four parameters, and with ``free_pcd``),
   ``optimise_pcd`` (the same with T1, T2 free, as the what-if's ``pcd_optimised`` calls it) and
   ``predict_limit_cycles`` on the generic transport; wall times (and the optimiser's CPU time, which
   a loaded shared machine disturbs less).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from pio_inspect.config import PilotConfig, load_model_config
from pio_inspect.freq.describing import actuator_df
from pio_inspect.freq.harmonic import predict_limit_cycles
from pio_inspect.freq.loop import analyse_loop
from pio_inspect.optimise import _Evaluator, optimise_pcd, optimise_pilot

ROOT = Path(__file__).resolve().parents[1]


def _best(fn: Callable[[], object], repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    paper = load_model_config(ROOT / "docs/examples/paper_uav.toml")
    transport = load_model_config(ROOT / "docs/examples/generic_transport.toml")
    rng = np.random.default_rng(0)
    s = 60
    x = np.vstack(
        [
            rng.uniform(-1.0, 0.0, s),
            rng.uniform(0.001, 1.0, s),
            rng.uniform(0.001, 1.0, s),
            rng.uniform(0.1, 0.3, s),
        ]
    )
    ev = _Evaluator(paper, None, False, 300)
    ev.metrics(x)
    t_fast = _best(lambda: ev.metrics(x))
    pilots = [PilotConfig(10 ** x[0, i], x[1, i], x[2, i], x[3, i]) for i in range(s)]
    t_ref = _best(lambda: [analyse_loop(paper, use_pcd=False, pilot=p) for p in pilots], repeat=1)
    print(
        f"loop evaluation, {s} candidates: fast {t_fast * 1e3:.1f} ms, reference {t_ref * 1e3:.0f} ms, "
        f"ratio {t_ref / t_fast:.0f}x"
    )

    rate = math.radians(6.0)
    W, R = np.meshgrid(
        np.logspace(math.log10(0.5), math.log10(30), 32), np.logspace(0, 2.5, 28), indexing="ij"
    )
    A = R * rate / W
    actuator_df(A, W, 0.076, rate)  # compile / load the cache
    t_nb = _best(lambda: actuator_df(A, W, 0.076, rate, steps_per_period=256))
    t_np = _best(lambda: actuator_df(A, W, 0.076, rate, steps_per_period=256, engine="numpy"), repeat=1)
    print(
        f"actuator DF, {A.size} pairs: numba {t_nb * 1e3:.0f} ms, numpy {t_np * 1e3:.0f} ms, "
        f"ratio {t_np / t_nb:.1f}x"
    )
    t_nb1 = _best(lambda: actuator_df(0.1, 3.0, 0.076, rate))
    t_np1 = _best(lambda: actuator_df(0.1, 3.0, 0.076, rate, engine="numpy"))
    print(
        f"actuator DF, one pair: numba {t_nb1 * 1e3:.2f} ms, numpy {t_np1 * 1e3:.0f} ms, "
        f"ratio {t_np1 / t_nb1:.0f}x"
    )

    for label, kw in (
        ("optimise (4 parameters)", {"use_pcd": False}),
        ("optimise --free-pcd", {"free_pcd": True}),
    ):
        t0, c0 = time.perf_counter(), time.process_time()
        r = optimise_pilot(paper, **kw)  # type: ignore[arg-type]
        print(
            f"{label}: {time.perf_counter() - t0:.2f} s (cpu {time.process_time() - c0:.2f} s), "
            f"omega_c {r.loop.crossover_rad_s:.3f} rad/s"
        )
    t0, c0 = time.perf_counter(), time.process_time()
    r = optimise_pcd(paper.vehicle, paper.actuator)
    print(
        f"optimise_pcd (paper vehicle): {time.perf_counter() - t0:.2f} s "
        f"(cpu {time.process_time() - c0:.2f} s), omega_c {r.loop.crossover_rad_s:.3f} rad/s, "
        f"converged {r.converged}"
    )
    t0 = time.perf_counter()
    cycles = predict_limit_cycles(transport, use_pcd=False)
    print(f"predict_limit_cycles (transport): {time.perf_counter() - t0:.2f} s, {len(cycles)} cycle(s)")


if __name__ == "__main__":
    main()
