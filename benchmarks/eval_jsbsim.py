"""Accuracy on independent physics: detection and identification on sessions flown in JSBSim.

    python benchmarks/eval_jsbsim.py [--jobs 2] [--seeds 1|2] [--write-docs]
    python benchmarks/eval_jsbsim.py --whatif [--whatif-seed 12] [--jobs 1] [--write-docs]

The held-out set (nothing in pio-inspect was tuned on it; the grid below is fixed): five JSBSim
aircraft at a cruise condition each, two McRuer pilots (lead, lag, delay), two remnant seeds, and
two sessions per combination, flown by ``pio_inspect.fly`` through a rate-limited actuator:

- *calm*: a constant pilot gain (the aircraft's calm gain below);
- *PIO*: the same pilot whose gain rises to four times the calm gain between 40 and 50 s, holds to
  85 s and relaxes by 90 s (the sample logs' schedule).

Truth comes from the flight, never from a detector: a PIO session is labelled PIO when its
band-passed tracking error in the high-gain window (the truth file's ``high_gain``) is at least
1 deg and twice the calm window's; otherwise it is *marginal* and left out of the rates. Scoring:
a PIO session is detected when an episode overlaps 40-95 s; a calm session with any episode is a
false alarm. Identification: the rate limit (normalised per second, the truth's
``rate_limit_normalised_per_s``) on PIO sessions; the pilot's gain and delay on calm sessions (the
gain in the log's normalised stick per rad: ``Kp / full_scale``).
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

D = math.pi / 180.0
KT = 1852.0 / 3600.0
#: aircraft, speed [kt], calm gain [rad of surface / rad], rate limit [deg/s]
AIRCRAFT = (
    ("c172p", 100.0, 1.0, 20.0),
    ("J3Cub", 60.0, 1.0, 20.0),
    ("T37", 200.0, 1.0, 20.0),
    ("t6texan2", 180.0, 0.7, 25.0),
    ("F4N", 300.0, 1.0, 30.0),
)
PILOTS = ((0.49, 0.6, 0.18), (0.3, 0.8, 0.25))
SEEDS = (11, 12)
SCHEDULE = ((0.0, 40.0, 50.0, 85.0, 90.0), (1.0, 1.0, 4.0, 4.0, 1.0))
PIO_WINDOW_S = (40.0, 95.0)
DOC = ROOT / "docs" / "fly.md"


@dataclass(frozen=True)
class Case:
    aircraft: str
    speed_kt: float
    kp: float
    pilot: tuple[float, float, float]
    rate_limit_deg_s: float
    seed: int
    pio: bool


def cases() -> list[Case]:
    out = []
    for ac, kt, kp, rl in AIRCRAFT:
        for pilot in PILOTS:
            for seed in SEEDS:
                for pio in (False, True):
                    out.append(Case(ac, kt, kp, pilot, rl, seed, pio))
    return out


def run_case(case: Case) -> dict[str, Any]:
    from parsers import read_log
    from parsers.writers.csv import write_csv
    from pio_inspect.analysis import AnalyseOptions, analyse_record
    from pio_inspect.fly import fly
    from pio_inspect.fly.record import history, truth

    tau = case.pilot[2]
    spec = _spec(case, None)
    session = fly(spec)
    doc = truth(session)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "s.csv"
        write_csv(path, history(session))
        rec = read_log(path)
    res = analyse_record(rec, AnalyseOptions(whatif=False))
    eps = [(e.start_s, e.end_s, e.frequency_rad_s) for e in res.episodes]
    row: dict[str, Any] = {"case": case, "truth": doc, "episodes": eps}
    rs = res.rate_saturation
    row["rate_est"] = None if rs is None else rs.rate_limit_per_s
    pm = res.pilot_model
    if pm is not None:
        # the log's stick is normalised by the full nose-up deflection: Kp per rad of error
        true_kp = case.kp / session.full_scale_rad if res.stick_unit == "1" else case.kp
        row["kp_err"] = pm.params.kp / true_kp - 1.0
        row["tau_err_s"] = pm.params.tau_s - tau
        row["vaf"] = pm.vaf
    return row


PAPER_PCD = (0.8, 0.35, 1.0)


def _spec(case: Case, pcd: tuple[float, float, float] | None) -> Any:
    from pio_inspect.config import ActuatorConfig, InputConfig, PCDConfig, PilotConfig
    from pio_inspect.fly import FlightCondition, SessionSpec
    from pio_inspect.sim.tasks import GainSchedule, Remnant

    tl, ti, tau = case.pilot
    return SessionSpec(
        aircraft=case.aircraft,
        condition=FlightCondition(case.speed_kt * KT, 1524.0),
        pilot=PilotConfig(kp=case.kp, tl_s=tl, ti_s=ti, tau_s=tau),
        task=InputConfig(
            kind="sines",
            amplitudes_rad=(2 * D, 1.2 * D, 0.6 * D),
            frequencies_rad_s=(0.31, 0.73, 1.57),
            duration_s=120.0,
        ),
        actuator=ActuatorConfig(time_constant_s=0.05, rate_limit_rad_s=case.rate_limit_deg_s * D),
        remnant=Remnant(std_rad=0.3 * D, seed=case.seed),
        gain_schedule=GainSchedule(*SCHEDULE) if case.pio else None,
        pcd=None if pcd is None else PCDConfig(*pcd),
    )


def run_whatif(case: Case) -> dict[str, Any]:
    """Fly a PIO session without and with the paper's PCD (same pilot, same remnant seed), and
    analyse the one without: what the what-if predicted against what flew."""
    from parsers import read_log
    from parsers.writers.csv import write_csv
    from pio_inspect.analysis import AnalyseOptions, analyse_record
    from pio_inspect.fly import fly
    from pio_inspect.fly.record import history, truth

    without = fly(_spec(case, None))
    with_pcd = fly(_spec(case, PAPER_PCD))
    t0, t1 = truth(without), truth(with_pcd)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "s.csv"
        write_csv(path, history(without))
        rec = read_log(path)
    res = analyse_record(rec, AnalyseOptions(whatif=True))
    wi = res.whatif
    row: dict[str, Any] = {"case": case, "truth": t0, "truth_pcd": t1}
    if wi is None:
        row["whatif"] = None
        return row
    ep = wi.episode
    row["whatif"] = {
        "prevented": wi.prevented,
        "suppression": math.nan if wi.result is None else wi.result.suppression_ratio,
        "episode": None if ep is None else ep.to_dict(),
        "split_at_surface": wi.split_at_surface,
        "pilot": None if wi.pilot is None else (wi.pilot.kp, wi.pilot.tau_s),
        "vehicle": None
        if res.vehicle_model is None
        else (list(res.vehicle_model.num), list(res.vehicle_model.den), res.vehicle_model.delay_s),
    }
    return row


def whatif_table(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| aircraft | flown without PCD (high-gain window) | flown with the PCD | flown suppression | "
        "flown: PCD prevents | predicted: prevents | predicted suppression | replay without PCD | "
        "observed episode |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        c = r["case"]
        a, b = r["truth"]["high_gain"], r["truth_pcd"]["high_gain"]
        calm_b = r["truth_pcd"]["calm"]
        supp = b["amplitude_deg"] / a["amplitude_deg"]
        flown_pio_b = b["amplitude_deg"] >= 1.0 and b["amplitude_deg"] >= 2.0 * calm_b["amplitude_deg"]
        stop = " (departed)" if r["truth_pcd"]["stopped"] else ""
        wi = r["whatif"]
        if wi is None:
            pred = ("not run", "-", "-", "-")
        else:
            ep = wi["episode"]
            rep = (
                "-"
                if ep is None
                else (
                    f"{ep['without_pcd_amplitude_deg']:.1f} deg @ {ep['without_pcd_frequency_rad_s']:.2f}"
                )
            )
            obs = (
                "-"
                if ep is None
                else (f"{ep['observed_amplitude_deg']:.1f} deg @ {ep['observed_frequency_rad_s']:.2f}")
            )
            pred = (str(wi["prevented"]), f"{wi['suppression']:.2f}", rep, obs)
        lines.append(
            f"| {c.aircraft} {c.speed_kt:.0f} kt | {a['amplitude_deg']:.1f} deg @ "
            f"{a['frequency_rad_s'] or math.nan:.2f} | {b['amplitude_deg']:.1f} deg @ "
            f"{b['frequency_rad_s'] or math.nan:.2f}{stop} | {supp:.2f} | {not flown_pio_b} | "
            f"{pred[0]} | {pred[1]} | {pred[2]} | {pred[3]} |"
        )
    return "\n".join(lines)


def label(row: dict[str, Any]) -> str:
    if not row["case"].pio:
        return "calm"
    hg, calm = row["truth"]["high_gain"], row["truth"]["calm"]
    if hg["amplitude_deg"] >= 1.0 and hg["amplitude_deg"] >= 2.0 * calm["amplitude_deg"]:
        return "pio"
    return "marginal"


def detected(row: dict[str, Any]) -> bool:
    a, b = PIO_WINDOW_S
    return any(s < b and e > a for s, e, _ in row["episodes"])


def _pct(x: float | None) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{100 * x:+.0f}"


def table(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| aircraft | pilot TL/TI/tau s | seed | session | truth (high-gain window) | "
        "episodes | detected | freq. err % | rate-limit err % | Kp err % | tau err ms |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        c = r["case"]
        lab = label(r)
        hg = r["truth"]["high_gain"]
        tr = (
            "-"
            if hg is None
            else f"{hg['amplitude_deg']:.1f} deg @ {hg['frequency_rad_s'] or math.nan:.2f}"
        )
        stop = r["truth"]["stopped"]
        if stop is not None:
            tr += f" (stopped {stop['time_s']:.0f} s)"
        eps = ", ".join(f"{s:.0f}-{e:.0f} s @ {w:.2f}" for s, e, w in r["episodes"]) or "none"
        det = detected(r)
        ferr = "-"
        if lab == "pio" and det and hg is not None and hg["frequency_rad_s"]:
            w = next(w for s, e, w in r["episodes"] if s < PIO_WINDOW_S[1] and e > PIO_WINDOW_S[0])
            ferr = _pct(w / hg["frequency_rad_s"] - 1.0)
        true_rl = r["truth"]["actuator"]["rate_limit_normalised_per_s"]
        rerr = "-"
        if c.pio and r["rate_est"] is not None:
            rerr = _pct(r["rate_est"] / true_rl - 1.0)
        elif c.pio:
            rerr = "none found"
        kp = _pct(r.get("kp_err")) if not c.pio else "-"
        tau = f"{1000 * r['tau_err_s']:+.0f}" if not c.pio and "tau_err_s" in r else "-"
        word = {
            "calm": "false alarm" if det or r["episodes"] else "no",
            "pio": "yes" if det else "MISSED",
        }
        lines.append(
            f"| {c.aircraft} {c.speed_kt:.0f} kt | {c.pilot[0]}/{c.pilot[1]}/{c.pilot[2]} | {c.seed} | "
            f"{lab} | {tr} | {eps} | {word.get(lab, 'yes' if det else 'no')} | {ferr} | {rerr} | {kp} | {tau} |"
        )
    return "\n".join(lines)


def summary(rows: list[dict[str, Any]]) -> str:
    pio = [r for r in rows if label(r) == "pio"]
    calm = [r for r in rows if label(r) == "calm"]
    marg = [r for r in rows if label(r) == "marginal"]
    found = sum(detected(r) for r in pio)
    alarms = sum(bool(r["episodes"]) for r in calm)
    rl = [
        abs(r["rate_est"] / r["truth"]["actuator"]["rate_limit_normalised_per_s"] - 1)
        for r in pio
        if r["rate_est"]
    ]
    kp = [abs(r["kp_err"]) for r in calm if "kp_err" in r]
    tau = [abs(r["tau_err_s"]) for r in calm if "tau_err_s" in r]
    med = lambda v: float(np.median(v)) if v else math.nan  # noqa: E731
    return (
        f"| JSBSim (held out) | {len(rows)} | {len(pio)} | {len(calm)} | {len(marg)} | "
        f"{found}/{len(pio)} ({100 * found / max(1, len(pio)):.0f}%) | "
        f"{alarms}/{len(calm)} ({100 * alarms / max(1, len(calm)):.0f}%) | "
        f"{len(rl)}/{len(pio)}, median error {100 * med(rl):.1f}% | "
        f"{100 * med(kp):.0f}% | {1000 * med(tau):.0f} ms |"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--write-docs", action="store_true", help="put the tables into docs/fly.md")
    ap.add_argument(
        "--seeds", type=int, default=len(SEEDS), help=f"use the first N remnant seeds (of {len(SEEDS)})"
    )
    ap.add_argument(
        "--whatif",
        action="store_true",
        help="instead: fly each aircraft's PIO session (first pilot, first seed) again with the "
        "paper's PCD and compare with analyse's what-if",
    )
    ap.add_argument(
        "--whatif-seed",
        type=int,
        default=SEEDS[1],
        choices=SEEDS,
        help="the remnant seed of the --whatif sessions (default %(default)s: the replay's stick "
        "travel limit was found on seed 11, so the table is measured on the other)",
    )
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    if args.whatif:
        subset = [c for c in cases() if c.pio and c.pilot == PILOTS[0] and c.seed == args.whatif_seed]
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            wrows = list(pool.map(run_whatif, subset))
        text = whatif_table(wrows) + "\n"
        print(text)
        for r in wrows:
            print(r["case"].aircraft, r["whatif"])
        print(f"({len(wrows)} cases in {time.perf_counter() - t0:.0f} s)")
        if args.write_docs:
            _write(text, "eval-jsbsim-whatif")
        return 0
    todo = [c for c in cases() if c.seed in SEEDS[: args.seeds]]
    rows: list[dict[str, Any]] = []
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for row in pool.map(run_case, todo):
            rows.append(row)
            c = row["case"]
            print(
                f"  {len(rows)}/{len(todo)} {c.aircraft} {'PIO' if c.pio else 'calm'} "
                f"seed {c.seed}: {label(row)}, episodes {len(row['episodes'])}",
                flush=True,
            )
    head = (
        "| set | sessions | PIO | calm | marginal | PIO detected | false alarms | "
        "rate limit found | pilot Kp median abs. err (calm) | pilot tau median abs. err (calm) |\n"
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    )
    text = f"{head}\n{summary(rows)}\n\n{table(rows)}\n"
    print(text)
    print(f"({len(rows)} sessions in {time.perf_counter() - t0:.0f} s)")
    if args.write_docs:
        _write(text, "eval-jsbsim")
    return 0


def _write(text: str, marker: str) -> None:
    write_section(text, marker, DOC)


def write_section(text: str, marker: str, path: Path) -> None:
    """Replace the text between ``<!-- marker -->`` and ``<!-- /marker -->`` in ``path``."""
    doc = path.read_text(encoding="utf-8")
    new = re.sub(
        rf"(<!-- {marker} -->\n).*?(<!-- /{marker} -->)",
        lambda m: m.group(1) + text + m.group(2),
        doc,
        flags=re.S,
    )
    path.write_text(new, encoding="utf-8")


if __name__ == "__main__":
    raise SystemExit(main())
