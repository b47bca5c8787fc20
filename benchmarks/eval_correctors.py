"""The four correctors on the paper's loop at 1, 3, 5 and 10 deg steps, three ways.

For each step and each corrector: the simulator (pio_inspect.sim, first-order-hold kernel at 1 ms),
a second simulation path written here from python-control's zero-order-hold discretisation of
each linear block at 0.5 ms (:func:`second_path`), and the describing-function prediction of the
oscillation it settles into (harmonic balance: :func:`pio_inspect.freq.harmonic.predict_limit_cycles`
for the loop with the plain actuator; for the phase-compensated rate limiter, whose describing
function is real, the balance at the linear loop's phase crossover,
:func:`pio_inspect.loop.rate_limiter.pcrl_limit_cycle`).
Both simulations are measured the same way: the half peak-to-peak pitch over the last 20 s, and
the frequency from its zero crossings.

Run: ``PYTHONPATH=. python3 benchmarks/eval_correctors.py`` (about a minute); prints the Markdown
table of docs/correctors.md.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import control
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pio_inspect.config import ModelConfig, load_model_config
from pio_inspect.freq.harmonic import predict_limit_cycles
from pio_inspect.loop import PCD, CommandGain, Compensator, PhaseCompensatedRateLimiter
from pio_inspect.loop.rate_limiter import pcrl_limit_cycle, pcrl_step
from pio_inspect.whatif import build_correctors, whatif

DEG = math.pi / 180.0
DURATION_S = 60.0
TAIL_S = 20.0


def _zoh(num: list[float], den: list[float], dt: float) -> tuple[np.ndarray, ...]:
    d = control.sample_system(control.ss(control.tf(num, den)), dt, method="zoh")
    return (
        np.asarray(d.A),
        np.asarray(d.B).ravel(),
        np.asarray(d.C).ravel(),
        float(np.asarray(d.D).ravel()[0]),
    )


def second_path(config: ModelConfig, comp: Compensator | None, dt: float = 0.0005) -> np.ndarray:
    """Pitch [rad] of a step run: each linear block sampled with a zero-order hold by
    python-control, delays as whole steps, the compensator's own definition, the actuator's
    output rate clipped."""
    n = round(DURATION_S / dt) + 1
    p, a, v = config.pilot, config.actuator, config.vehicle
    pa, pb, pc, pd = _zoh([p.kp * p.tl_s, p.kp], [p.ti_s, 1.0], dt)
    veh = control.tf(list(v.num), list(v.den)) * control.tf([1.0], [1.0, 0.0])
    d = control.sample_system(control.ss(veh), dt, method="zoh")
    va, vb, vc = np.asarray(d.A), np.asarray(d.B).ravel(), np.asarray(d.C).ravel()
    w = None
    if isinstance(comp, PCD):
        w = _zoh([comp.t1_s, 1.0], [comp.t2_s, 1.0], dt)
    tau_n, vd_n = round(p.tau_s / dt), round(v.delay_s / dt)
    xp = np.zeros(pa.shape[0])
    xv = np.zeros(va.shape[0])
    xw = np.zeros(1 if w is None else w[0].shape[0])
    pilot_buf = np.zeros(n)
    cmd_buf = np.zeros(n)
    y = 0.0
    yc = 0.0
    x_prev = 0.0
    rate = math.inf if a.rate_limit_rad_s is None else a.rate_limit_rad_s
    lag = 1.0 - math.exp(-dt / a.time_constant_s)
    theta = np.zeros(n)
    target = config.input.amplitude_rad
    for k in range(n):
        th = float(vc @ xv)
        theta[k] = th
        e = target - th
        pilot_buf[k] = float(pc @ xp) + pd * e
        xp = pa @ xp + pb * e
        x = pilot_buf[k - tau_n] if k >= tau_n else 0.0
        if w is None:
            c = x
        else:
            wx = float(w[2] @ xw) + w[3] * x
            xw = w[0] @ xw + w[1] * x
            c = comp.k * abs(x) * (1.0 if wx > 0 else (-1.0 if wx < 0 else 0.0))  # type: ignore[union-attr]
        if isinstance(comp, CommandGain):
            c = comp.gain * x
        if isinstance(comp, PhaseCompensatedRateLimiter):
            yc = pcrl_step(yc, x, x_prev, (comp.rate_limit_per_s or math.inf) * dt)
            c = yc
        x_prev = x
        cmd_buf[k] = c
        u = cmd_buf[k - vd_n] if k >= vd_n else 0.0
        step = lag * (u - y)
        y += max(-rate * dt, min(rate * dt, step))
        xv = va @ xv + vb * y
    return theta


def measure(t: np.ndarray, pitch: np.ndarray) -> tuple[float, float]:
    """Half peak-to-peak [deg] and zero-crossing frequency [rad/s] of the last TAIL_S seconds."""
    sel = t >= t[-1] - TAIL_S
    if not np.all(np.isfinite(pitch[sel])):
        return math.inf, math.nan
    z = pitch[sel] - np.mean(pitch[sel])
    amp = 0.5 * float(np.ptp(z)) / DEG
    cross = np.nonzero((z[:-1] < 0) & (z[1:] >= 0))[0]
    if cross.size < 2 or amp < 1e-3:
        return amp, math.nan
    period = (t[sel][cross[-1]] - t[sel][cross[0]]) / (cross.size - 1)
    return amp, 2 * math.pi / period


def predicted(config: ModelConfig, name: str, comp: Compensator | None) -> str:
    if isinstance(comp, PhaseCompensatedRateLimiter):
        lc = pcrl_limit_cycle(config, comp)
        return (
            "none"
            if lc is None
            else f"{lc.pitch_amplitude_rad / DEG:.2g} deg at {lc.frequency_rad_s:.2f}"
        )
    cfg, use = config, False
    if isinstance(comp, PCD):
        cfg, use = dataclasses.replace(config, pcd=comp), True
    if isinstance(comp, CommandGain):
        cfg = dataclasses.replace(
            config, pilot=dataclasses.replace(config.pilot, kp=config.pilot.kp * comp.gain)
        )
    cycles = [c for c in predict_limit_cycles(cfg, use_pcd=use) if c.stable]
    if not cycles:
        return "none"
    c = max(cycles, key=lambda c: c.pitch_amplitude_rad)
    return f"{c.pitch_amplitude_rad / DEG:.2g} deg at {c.frequency_rad_s:.2f}"


def main() -> None:
    paper = load_model_config(Path(__file__).resolve().parents[1] / "docs/examples/paper_uav.toml")
    built, _ = build_correctors(
        ("pcd", "pcd_optimised", "phase_compensated_rate_limiter", "command_gain"), paper, pcd=paper.pcd
    )
    rows = [("none", None)] + [(c.name, c.compensator) for c in built]
    print(
        "| step | corrector | simulator: PIO, pitch amplitude, frequency | tracking error ratio "
        "| second path | describing function |"
    )
    print("| --- | --- | --- | --- | --- | --- |")
    for deg in (1.0, 3.0, 5.0, 10.0):
        cfg = dataclasses.replace(
            paper, input=dataclasses.replace(paper.input, amplitude_rad=deg * DEG, duration_s=DURATION_S)
        )
        res = whatif(cfg, compensators=built)
        for name, comp in rows:
            entry = res.run_of(name)
            run = res.without_pcd if entry is None else entry.run
            cost = "1" if entry is None else f"{entry.tracking_error_ratio:.2f}"
            a1, f1 = measure(run.time_s, run.pitch_rad)
            t2 = np.arange(round(DURATION_S / 0.0005) + 1) * 0.0005
            a2, f2 = measure(t2, second_path(cfg, comp))
            label = name if comp is None else f"{name} ({comp.label})"
            print(
                f"| {deg:g} deg | {label} | {'PIO' if run.verdict.pio else 'no PIO'}, {a1:.2g} deg, "
                f"{f1:.2f} rad/s | {cost} | {a2:.2g} deg, {f2:.2f} rad/s | {predicted(cfg, name, comp)} |"
            )


if __name__ == "__main__":
    main()
