"""The what-if against flown truth, for every corrector: JSBSim sessions flown again with each one.

    python benchmarks/eval_whatif_flown.py [--jobs 2] [--pilots 1|2] [--write-docs]

For each PIO session of the JSBSim evaluation (benchmarks/eval_jsbsim.py: its five aircraft, the
first remnant seed, the first pilot or both; held out: nothing in pio-inspect was tuned on them):

1. fly the session without a corrector and ``analyse`` it (its what-if replays the worst episode
   without and with each of the four correctors, as it does by default);
2. fly the same session again (same pilot, gain schedule and remnant seed) with each corrector the
   what-if set up, between stick and actuator (``fly --compensator``): the PCD and the optimised
   PCD with the what-if's time constants, the command gain with its gain, the phase-compensated
   rate limiter at the what-if's limit converted from normalised stick to rad of surface (so at
   99.9% of the *identified* rate limit, which is what analyse would install);
3. measure every flown session over the observed episode's window exactly as the what-if measures
   its replays (:func:`pio_inspect.whatif.replay.measure_replayed_episode`'s feature layer: the
   90th percentile of the band-passed attitude's instantaneous amplitude, the median half-cycle
   frequency), and judge it with the what-if's rule: a PIO unless the amplitude is under 1 deg or at
   most half the flown one without a corrector.

The table sets the prediction (verdict, suppression ratio, replayed amplitude and frequency) beside
what flew. Nothing is tuned here; the script only measures.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from eval_jsbsim import PILOTS, SEEDS, Case, _spec, cases, write_section  # noqa: E402

DOC = ROOT / "docs" / "correctors.md"
MARKER = "eval-whatif-flown"


def _measure(session: Any, start_s: float, end_s: float) -> tuple[float, float]:
    """Amplitude [deg] and frequency [rad/s] of a flown span, measured as the what-if measures."""
    from pio_inspect.whatif.replay import measure_span

    if session.time_s.size < 10 or session.time_s[-1] < start_s:
        return math.nan, math.nan
    rel = session.attitude_rad - session.attitude_rad[0]
    return measure_span(session.time_s, session.pilot_rad, rel, start_s, end_s)


def _rms_error(session: Any, a: float, b: float) -> float:
    sel = (session.time_s >= a) & (session.time_s < b)
    return float(np.sqrt(np.mean(session.error_rad[sel] ** 2))) if np.any(sel) else math.nan


def _flown_compensator(run: Any, loop_unit: str, full_scale_rad: float) -> Any:
    """The what-if's corrector in the flown loop's units (rad of surface)."""
    from pio_inspect.loop import PhaseCompensatedRateLimiter

    comp = run.compensator
    if isinstance(comp, PhaseCompensatedRateLimiter) and comp.rate_limit_per_s is not None:
        scale = full_scale_rad if loop_unit == "1" else 1.0
        return PhaseCompensatedRateLimiter(comp.rate_limit_per_s * scale)
    return comp  # the PCD and the command gain are homogeneous of degree one: scale-free


def run_session(case: Case) -> dict[str, Any]:
    """Fly, analyse, fly again with each corrector, measure (module docstring)."""
    import dataclasses

    from parsers import read_log
    from parsers.writers.csv import write_csv
    from pio_inspect.analysis import AnalyseOptions, analyse_record
    from pio_inspect.fly import fly
    from pio_inspect.fly.record import history

    spec = _spec(case, None)
    without = fly(spec)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "s.csv"
        write_csv(path, history(without))
        rec = read_log(path)
    res = analyse_record(rec, AnalyseOptions(whatif=True))
    wi = res.whatif
    row: dict[str, Any] = {"case": case, "episodes": len(res.episodes)}
    if wi is None or wi.result is None or wi.episode is None:
        row["missing"] = "no what-if" if wi is None else (wi.reason or "no replayed episode")
        return row
    if not wi.run:  # the what-if refuses to speak; its numbers are still measured against the flight
        row["refused"] = wi.reason
    ep = wi.episode
    a, b = ep.window_s
    lead = max(0.0, a - 20.0)
    a0, f0 = _measure(without, a, b)
    e0 = _rms_error(without, lead, a)
    rate_est = None if res.rate_saturation is None else res.rate_saturation.rate_limit_per_s
    true_rate = case.rate_limit_deg_s * math.pi / 180.0 / without.full_scale_rad
    row.update(
        observed=(ep.observed_amplitude_deg, ep.observed_frequency_rad_s),
        replay_without=(ep.without_pcd_amplitude_deg, ep.without_pcd_frequency_rad_s),
        flown_without=(a0, f0),
        rate_ratio=None if rate_est is None else rate_est / true_rate,
        best=wi.result.best,
        runs=[],
    )
    for r in wi.result.runs:
        comp = _flown_compensator(r, wi.loop_unit, without.full_scale_rad)
        flown = fly(dataclasses.replace(spec, compensator=comp))
        a1, f1 = _measure(flown, a, b)
        flown_pio = bool(a1 >= 1.0 and not (a1 <= 0.5 * a0)) if math.isfinite(a1) else True
        row["runs"].append(
            {
                "name": r.name,
                "label": comp.label,
                "predicted_pio": bool(r.run.verdict.pio),
                "predicted_suppression": r.suppression_ratio,
                "predicted": (r.amplitude_deg, r.frequency_rad_s),
                "predicted_tracking": r.tracking_error_ratio,
                "flown": (a1, f1),
                "flown_pio": flown_pio,
                "flown_suppression": a1 / a0 if a0 > 0 else math.nan,
                "flown_tracking": _rms_error(flown, lead, a) / e0 if e0 > 0 else math.nan,
                "stopped": None if flown.stop is None else flown.stop.text,
            }
        )
    return row


def _af(pair: tuple[float, float] | None) -> str:
    if pair is None:
        return "-"
    amp, freq = pair
    if math.isinf(amp):
        return "diverged"
    return f"{amp:.1f} deg @ {freq:.2f}"


def _f(x: float | None, spec: str = ".2f") -> str:
    return "-" if x is None or not math.isfinite(x) else format(x, spec)


def table(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| session | corrector | predicted | flown | predicted suppression | flown suppression | "
        "replayed episode | flown episode | predicted tracking | flown tracking |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for row in rows:
        c = row["case"]
        name = f"{c.aircraft} {c.speed_kt:.0f} kt, tau {c.pilot[2]:.2f} s"
        if "missing" in row:
            lines.append(f"| {name} | - | no replay: {row['missing']} | | | | | | | |")
            continue
        if "refused" in row:
            name += " (**what-if refused**: its replay misses the episode)"
        lines.append(
            f"| {name} | none | PIO | PIO | 1 | 1 | {_af(row['replay_without'])} | "
            f"{_af(row['flown_without'])} (observed {_af(row['observed'])}) | | |"
        )
        for r in row["runs"]:
            stop = " (departed)" if r["stopped"] else ""
            lines.append(
                f"| | {r['name']} | {'PIO' if r['predicted_pio'] else 'no PIO'} | "
                f"{'PIO' if r['flown_pio'] else 'no PIO'}{stop} | {_f(r['predicted_suppression'])} | "
                f"{_f(r['flown_suppression'])} | {_af(r['predicted'])} | {_af(r['flown'])} | "
                f"{_f(r['predicted_tracking'])} | {_f(r['flown_tracking'])} |"
            )
    return "\n".join(lines)


def summary(rows: list[dict[str, Any]]) -> str:
    """Agreement over the sessions where the what-if speaks (refused ones apart)."""
    spoken = [row for row in rows if "runs" in row and "refused" not in row]
    refused = [row for row in rows if "refused" in row]
    refused_runs = [r for row in refused for r in row["runs"]]
    runs = [r for row in spoken for r in row["runs"]]
    agree = sum(r["predicted_pio"] == r["flown_pio"] for r in runs)
    out = [
        f"where the what-if speaks ({len(spoken)} sessions), the verdict agrees in {agree} of "
        f"{len(runs)} corrector runs"
    ]
    for name in dict.fromkeys(r["name"] for r in runs):
        sub = [r for r in runs if r["name"] == name]
        ok = sum(r["predicted_pio"] == r["flown_pio"] for r in sub)
        errs = [
            abs(r["predicted_suppression"] - r["flown_suppression"])
            for r in sub
            if r["predicted_suppression"] is not None and math.isfinite(r["flown_suppression"])
        ]
        med = f"{float(np.median(errs)):.2f}" if errs else "-"
        out.append(f"{name}: verdict {ok}/{len(sub)}, median |suppression error| {med}")
    best = [(row["best"], {r["name"]: r for r in row["runs"]}) for row in spoken if row["best"]]
    good = sum(1 for name, by in best if not by[name]["flown_pio"])
    out.append(f"the recommended corrector prevents the flown PIO in {good} of {len(best)} sessions")
    if refused:
        ok = sum(r["predicted_pio"] == r["flown_pio"] for r in refused_runs)
        out.append(
            f"in the {len(refused)} refused sessions the numbers it declined to give would have "
            f"agreed in {ok} of {len(refused_runs)}"
        )
    return "; ".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--pilots", type=int, default=1, help=f"the first N pilots (of {len(PILOTS)})")
    ap.add_argument("--aircraft", help="only this aircraft (a quick check)")
    ap.add_argument("--write-docs", action="store_true", help=f"put the table into {DOC.name}")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    todo = [
        c
        for c in cases()
        if c.pio
        and c.seed == SEEDS[0]
        and c.pilot in PILOTS[: args.pilots]
        and (args.aircraft is None or c.aircraft == args.aircraft)
    ]
    rows: list[dict[str, Any]] = []
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for row in pool.map(run_session, todo):
            rows.append(row)
            print(table([row]).splitlines()[-1 - len(row.get("runs", []))], flush=True)
    text = f"{table(rows)}\n\n{summary(rows)}.\n"
    print(text)
    print(f"({len(rows)} sessions in {time.perf_counter() - t0:.0f} s)")
    if args.write_docs:
        write_section(text, MARKER, DOC)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
