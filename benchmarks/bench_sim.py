"""Speed of the closed-loop simulator: one command, ratios against baselines measured in the same run.

    python benchmarks/bench_sim.py [--quick]

A 20 s run at 1 ms steps of the paper's loop (docs/examples/paper_uav.toml) is timed as:
(1) the scalar pure-Python loop of the same model (``kernel.run_loop_python``, the reference),
(2) python-control ``forced_response`` on the linear part only (Pade delays, order 6),
(3) the numba kernel, single runs (kernel call alone, and ``simulate()`` end to end),
(4) ``simulate_batch`` over many parameter sets, per run.
It also measures the numba compile cost of a first call, cold (empty cache) and from the cache,
each in a fresh process.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import control as ct
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pio_inspect.config import ModelConfig, load_model_config  # noqa: E402
from pio_inspect.sim import kernel as sim_kernel  # noqa: E402
from pio_inspect.sim import simulate, simulate_batch  # noqa: E402
from pio_inspect.sim.simulate import prepare, run_prepared  # noqa: E402

PAPER = ROOT / "docs" / "examples" / "paper_uav.toml"
DURATION_S = 20.0
DT_S = 0.001


def per_call(fn: Callable[[], object], calls: int, blocks: int) -> float:
    """Seconds per call: the best, over ``blocks`` blocks, of a block's mean over ``calls`` calls.

    Blocks of many calls (rather than the best single call) make single runs comparable with a
    batch, which is one long call, on a machine whose load varies.
    """
    fn()
    best = float("inf")
    for _ in range(blocks):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - t0) / calls)
    return best


def python_loop(config: ModelConfig) -> Callable[[], object]:
    inp = prepare(config, duration_s=DURATION_S, dt_s=DT_S)
    v = inp.vehicle

    def run() -> object:
        return sim_kernel.run_loop_python(
            inp.n, inp.p, inp.ip, v.phi, v.g0, v.g1, v.cq, v.ct, inp.target, inp.kpfac,
            inp.remnant, inp.sos, inp.sos.size // 6, inp.i_a, inp.i_b, step=inp.step, cp=inp.cp,
        )  # fmt: skip

    return run


def control_linear(config: ModelConfig) -> Callable[[], object]:
    s = ct.tf("s")
    p = config.pilot
    t = np.arange(round(DURATION_S / DT_S) + 1) * DT_S
    r = np.full(t.size, config.input.amplitude_rad)

    def run() -> object:
        pilot = p.kp * (p.tl_s * s + 1) / (p.ti_s * s + 1) * ct.tf(*ct.pade(p.tau_s, 6))
        veh = (
            ct.tf(*ct.pade(config.vehicle.delay_s, 6))
            / (config.actuator.time_constant_s * s + 1)
            * ct.tf(list(config.vehicle.num), list(config.vehicle.den))
        )
        return ct.forced_response(ct.ss(ct.feedback(pilot * veh / s, 1)), t, r)

    return run


def batch_configs(base: ModelConfig, count: int) -> list[ModelConfig]:
    rng = np.random.default_rng(1)
    out = []
    for _ in range(count):
        pilot = dataclasses.replace(
            base.pilot,
            kp=float(rng.uniform(0.1, 1.0)),
            tl_s=float(rng.uniform(0.1, 0.9)),
            ti_s=float(rng.uniform(0.1, 0.9)),
            tau_s=float(rng.uniform(0.1, 0.3)),
        )
        assert base.pcd is not None
        pcd = dataclasses.replace(
            base.pcd, t1_s=float(rng.uniform(0.2, 1.0)), t2_s=float(rng.uniform(0.1, 0.5))
        )
        out.append(dataclasses.replace(base, pilot=pilot, pcd=pcd))
    return out


_FIRST_CALL = """
import time, sys
t0 = time.perf_counter()
sys.path.insert(0, {root!r})
from pio_inspect.config import load_model_config
from pio_inspect.sim import simulate
c = load_model_config({paper!r})
t1 = time.perf_counter()
simulate(c, duration_s=1.0)
t2 = time.perf_counter()
simulate(c, duration_s=1.0)
t3 = time.perf_counter()
print(t1 - t0, t2 - t1, t3 - t2)
"""


def first_call(cache_dir: str | None) -> tuple[float, float, float]:
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    code = _FIRST_CALL.format(root=str(ROOT), paper=str(PAPER))
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    ).stdout.split()
    a, b, c = (float(x) for x in out)
    return a, b, c


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer timing blocks, smaller batch")
    ap.add_argument("--batch", type=int, default=None, help="parameter sets in the batch")
    args = ap.parse_args()
    nbatch = args.batch or (500 if args.quick else 2000)
    import numba

    config = load_model_config(PAPER)
    print(f"20 s run at 1 ms steps ({round(DURATION_S / DT_S) + 1} steps), paper's UAV loop with PCD;")
    print(f"numba {numba.__version__}, {numba.get_num_threads()} threads, {os.cpu_count()} CPUs\n")

    blocks = 2 if args.quick else 4
    t_py = per_call(python_loop(config), 2, blocks)
    t_ct = per_call(control_linear(config), 2, blocks)
    inp = prepare(config, duration_s=DURATION_S, dt_s=DT_S)
    t_nb = per_call(lambda: run_prepared(inp), nbatch // 4, blocks)
    t_sim = per_call(lambda: simulate(config, duration_s=DURATION_S, dt_s=DT_S), nbatch // 4, blocks)
    configs = batch_configs(config, nbatch)
    t_batch = (
        per_call(lambda: simulate_batch(configs, duration_s=DURATION_S, dt_s=DT_S), 1, blocks) / nbatch
    )
    rows = [
        ("pure-Python loop (reference)", t_py),
        ("python-control forced_response, linear part", t_ct),
        ("numba kernel, single run (prepared inputs)", t_nb),
        ("simulate(), single run end to end", t_sim),
        (f"simulate_batch, {nbatch} parameter sets, per run", t_batch),
    ]
    print(f"{'':<52}{'ms/run':>10}{'runs/s':>10}{'x Python':>10}")
    for name, t in rows:
        print(f"{name:<52}{t * 1e3:>10.3f}{1 / t:>10.1f}{t_py / t:>10.1f}")
    print()
    print(f"single-run speed-up over the Python loop: {t_py / t_sim:.0f}x end to end "
          f"(target >= 50x), kernel alone {t_py / t_nb:.0f}x")  # fmt: skip
    print(f"batch per run vs single simulate(): {t_sim / t_batch:.2f}x (target >= 1)")

    with tempfile.TemporaryDirectory() as cold:
        imp, cold_first, cold_second = first_call(cold)
        _, warm_first, _ = first_call(cold)  # the same cache directory, now filled
    print(
        f"\nfirst call in a fresh process: {cold_first:.2f} s with an empty numba cache (compile), "
        f"{warm_first:.2f} s from the cache; a second call {cold_second * 1e3:.1f} ms; "
        f"import {imp:.2f} s"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
