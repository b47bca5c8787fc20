"""Accuracy on independent physics: detection and identification on sessions flown in JSBSim.

    python benchmarks/eval_jsbsim.py [--set tuning|held-out|all|slow] [--jobs 2] [--write-docs]
    python benchmarks/eval_jsbsim.py --sines [--write-docs]
    python benchmarks/eval_jsbsim.py --whatif [--whatif-seed 12] [--jobs 1] [--write-docs]

Two fixed sets of sessions, flown by ``pio_inspect.fly`` through a rate-limited actuator:

- the **tuning** set: the first grid (five aircraft, two McRuer pilots, remnant seed 11, a calm and
  a PIO session each: 20 sessions, run before the band reached 0.5 rad/s), plus the sessions looked
  at while building the low channel and the tracking rule: the violent slow J3Cub PIO of the
  detector's test (seed 0) and calm sessions with a large target sine (seed 11); six more
  (three aircraft, a 3 deg sine at 2.5 or 3.2 rad/s), added after the held-out set was fixed,
  are in the ``--sines`` table only;
- the **held-out** set, fixed before any of it was flown and never tuned on: seven aircraft (the
  five plus the c182 and the A-4, whose calm gains were chosen from their flown truth), two pilots
  (one new), three new remnant seeds (21, 22, 23) with the rate limit at 1, 0.75 and 1.25 times the
  aircraft's; four violent slow PIOs (J3Cub at 2.5 deg/s, c172p at 4 deg/s, pilot gain x10;
  seeds 21, 22); and calm sessions with a large target sine (4 deg at 1.57 or at 1.2 rad/s) on
  every aircraft.

Sessions: *calm* flies a constant pilot gain (the aircraft's calm gain below); *PIO* the same pilot
whose gain rises to ``gain_factor`` times it between 40 and 50 s, holds to 85 s and relaxes by
90 s (the sample logs' schedule).

Truth comes from the flight, never from a detector: a PIO session is labelled PIO when its
band-passed tracking error in the high-gain window (the truth file's ``high_gain``) is at least
1 deg and twice the calm window's; otherwise it is *marginal* and left out of the rates. A calm
session is labelled calm when its band-passed tracking error (with the target's own lines notched
out, ``fly.record.oscillation``) from 10 s to its end stays under 1 deg; otherwise marginal.
Scoring: a PIO session is detected when an episode overlaps 40-95 s (-120 s for the slow PIOs,
which do not relax); a calm session with any episode is a false alarm. Rates carry two-sided 95%
Clopper-Pearson intervals. Identification: the rate limit (normalised per second, the truth's
``rate_limit_normalised_per_s``) on PIO sessions; the pilot's gain and delay on calm sessions (the
gain in the log's normalised stick per rad: ``Kp / full_scale``), fitted on the plain calm sessions
only (the PIO, slow-PIO and large-sine sessions are analysed without the pilot fit, which detection
does not use and which is most of the analysis's time).

The flown sessions are cached under ``benchmarks/.cache/jsbsim/`` (not committed; ``--fresh``
flies again), and each analysis beside them, keyed by a hash of the analysis code, so that a second
run re-analyses only what changed.
"""

from __future__ import annotations

import argparse
import hashlib
import json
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
#: the held-out set's two more aircraft (calm gains from their flown truth: the A-4 oscillates
#: at 12 deg with a gain of 1.0 and stays under 1 deg at 0.3)
AIRCRAFT_HELD_OUT = (
    *AIRCRAFT,
    ("c182", 120.0, 1.0, 20.0),
    ("A4", 250.0, 0.25, 30.0),
)
PILOTS = ((0.49, 0.6, 0.18), (0.3, 0.8, 0.25))
PILOT_NEW = (0.4, 0.7, 0.22)
SEEDS = (11, 12)
#: held-out seeds and the factor on the aircraft's rate limit each flies with
SEEDS_HELD_OUT = ((21, 1.0), (22, 0.75), (23, 1.25))
SINES = ((2.0, 0.31), (1.2, 0.73), (0.6, 1.57))
LARGE_SINES = (((2.0, 0.31), (1.2, 0.73), (4.0, 1.57)), ((2.0, 0.31), (4.0, 1.2)))
#: tried after the held-out set was fixed (so tuning only): a 3 deg sine where the calm loop's
#: attitude lags the stick by about 100 deg, as in the issue's false alarm
FAST_SINES = (((2.0, 0.31), (3.0, 2.5)), ((2.0, 0.31), (3.0, 3.2)))
PIO_WINDOW_S = (40.0, 95.0)
SLOW_WINDOW_S = (40.0, 120.0)
DOC = ROOT / "docs" / "fly.md"
CACHE = ROOT / "benchmarks" / ".cache" / "jsbsim"


@dataclass(frozen=True)
class Case:
    aircraft: str
    speed_kt: float
    kp: float
    pilot: tuple[float, float, float]
    rate_limit_deg_s: float
    seed: int
    pio: bool
    set: str = "tuning"
    gain_factor: float = 4.0
    task: tuple[tuple[float, float], ...] = SINES
    kind: str = ""

    @property
    def key(self) -> str:
        """A file name for the session (every field that changes the flight)."""
        task = "_".join(f"{a:g}@{w:g}" for a, w in self.task)
        return (
            f"{self.aircraft}_{self.speed_kt:g}_{self.kp:g}_{'-'.join(f'{x:g}' for x in self.pilot)}_"
            f"{self.rate_limit_deg_s:g}_{self.seed}_{'pio' if self.pio else 'calm'}_"
            f"{self.gain_factor:g}_{task}"
        )

    @property
    def window_s(self) -> tuple[float, float]:
        return SLOW_WINDOW_S if self.kind == "slow" else PIO_WINDOW_S


def tuning_cases() -> list[Case]:
    out = []
    for ac, kt, kp, rl in AIRCRAFT:
        for pilot in PILOTS:
            for pio in (False, True):
                out.append(Case(ac, kt, kp, pilot, rl, SEEDS[0], pio))
    out.append(Case("J3Cub", 60.0, 1.0, PILOTS[0], 2.5, 0, True, gain_factor=10.0, kind="slow"))
    for ac, kt, kp, rl in AIRCRAFT[:3]:
        for task in LARGE_SINES:
            out.append(Case(ac, kt, kp, PILOTS[0], rl, SEEDS[0], False, task=task, kind="large sine"))
    return out


def sine_cases() -> list[Case]:
    """The calm large-sine sessions of both sets, and (tuning, ``--sines`` only) the fast ones."""
    fast = [
        Case(ac, kt, kp, PILOTS[0], rl, SEEDS[0], False, task=task, kind="large sine")
        for ac, kt, kp, rl in AIRCRAFT[:3]
        for task in FAST_SINES
    ]
    return [c for c in cases() if c.kind == "large sine"] + fast


def held_out_cases() -> list[Case]:
    out = []
    for ac, kt, kp, rl in AIRCRAFT_HELD_OUT:
        for pilot in (PILOTS[0], PILOT_NEW):
            for seed, factor in SEEDS_HELD_OUT:
                for pio in (False, True):
                    out.append(Case(ac, kt, kp, pilot, rl * factor, seed, pio, "held-out"))
    for ac, kt, rl in (("J3Cub", 60.0, 2.5), ("c172p", 100.0, 4.0)):
        for seed, _ in SEEDS_HELD_OUT[:2]:
            out.append(Case(ac, kt, 1.0, PILOTS[0], rl, seed, True, "held-out", 10.0, kind="slow"))
    for ac, kt, kp, rl in AIRCRAFT_HELD_OUT:
        for (seed, _), task in zip(SEEDS_HELD_OUT, LARGE_SINES, strict=False):
            out.append(
                Case(ac, kt, kp, PILOTS[0], rl, seed, False, "held-out", task=task, kind="large sine")
            )
    return out


def cases() -> list[Case]:
    return tuning_cases() + held_out_cases()


def _code_hash() -> str:
    """A hash of the analysis code (pio_inspect/ and parsers/): a cached analysis is reused only
    while it is unchanged."""
    h = hashlib.sha256()
    for folder in ("pio_inspect", "parsers"):
        for f in sorted((ROOT / folder).rglob("*.py")):
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _flown(case: Case, fresh: bool) -> tuple[Path, dict[str, Any], dict[str, Any] | None, float]:
    """The session's CSV, truth, whole-session truth oscillation (calm sessions) and the stick's
    full scale, flown once and cached."""
    from parsers.writers.csv import write_csv
    from pio_inspect.fly import fly
    from pio_inspect.fly.record import history, oscillation, truth

    CACHE.mkdir(parents=True, exist_ok=True)
    csv = CACHE / f"{case.key}.csv"
    meta = CACHE / f"{case.key}.truth.json"
    if csv.exists() and meta.exists() and not fresh:
        doc = json.loads(meta.read_text(encoding="utf-8"))
        return csv, doc["truth"], doc["whole"], doc["full_scale_rad"]
    session = fly(_spec(case, None))
    write_csv(csv, history(session))
    doc = truth(session)
    end = float(session.time_s[-1])
    whole = None if case.pio or end <= 20.0 else oscillation(session, 10.0, end).to_dict()
    meta.write_text(
        json.dumps({"truth": doc, "whole": whole, "full_scale_rad": session.full_scale_rad}),
        encoding="utf-8",
    )
    return csv, doc, whole, session.full_scale_rad


def run_case(job: tuple[Case, bool, str]) -> dict[str, Any]:
    case, fresh, code = job
    from parsers import read_log
    from pio_inspect.analysis import AnalyseOptions, analyse_record

    csv, doc, whole, full_scale = _flown(case, fresh)
    cached = CACHE / f"{case.key}.{code}.row.json"
    if cached.exists() and not fresh:
        row = json.loads(cached.read_text(encoding="utf-8"))
        row["case"] = case
        return row
    import pio_inspect.analysis as analysis

    fit_pilot = analysis._pilot
    if case.pio or case.kind:
        # the pilot is scored on the plain calm sessions only, and detection does not use the
        # pilot fit (it is the what-if's): the other sessions skip it, most of the analysis's time
        analysis._pilot = lambda *a, **k: (None, ())  # type: ignore[assignment]
    try:
        res = analyse_record(read_log(csv), AnalyseOptions(whatif=False))
    finally:
        analysis._pilot = fit_pilot  # type: ignore[assignment]
    eps = [(e.start_s, e.end_s, e.frequency_rad_s) for e in res.episodes]
    row: dict[str, Any] = {"truth": doc, "whole": whole, "episodes": eps}
    rs = res.rate_saturation
    row["rate_est"] = None if rs is None else rs.rate_limit_per_s
    pm = res.pilot_model
    if pm is not None:
        # the log's stick is normalised by the full nose-up deflection: Kp per rad of error
        true_kp = case.kp / full_scale if res.stick_unit == "1" else case.kp
        row["kp_err"] = pm.params.kp / true_kp - 1.0
        row["tau_err_s"] = pm.params.tau_s - case.pilot[2]
        row["vaf"] = pm.vaf
    cached.write_text(json.dumps(row), encoding="utf-8")
    row["case"] = case
    return row


def run_sines(job: tuple[Case, bool]) -> dict[str, Any]:
    """A calm large-sine session's detection (the detectors alone), with and without its
    target, and its whole-session truth."""
    from parsers import read_log
    from pio_inspect.detect import detect_in_record

    case, fresh = job
    csv, doc, whole, _ = _flown(case, fresh)
    eps = [(e.start_s, e.end_s, e.frequency_rad_s) for e in detect_in_record(read_log(csv)).episodes]
    return {"case": case, "truth": doc, "whole": whole, "with": eps, "without": _without_target(csv)}


def sines_table(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| set | aircraft | target sines deg @ rad/s | seed | truth (tracking error, lines notched) | "
        "episodes, target logged | episodes, no target |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]

    def eps(v: list[tuple[float, float, float]]) -> str:
        return ", ".join(f"{s:.0f}-{e:.0f} s @ {w:.2f}" for s, e, w in v) or "none"

    for r in rows:
        c, w = r["case"], r["whole"]
        tr = (
            "-"
            if w is None
            else f"{w['amplitude_deg']:.2f} deg @ {w['frequency_rad_s'] or math.nan:.2f}"
        )
        task = ", ".join(f"{a:g}@{x:g}" for a, x in c.task)
        lines.append(
            f"| {c.set} | {c.aircraft} {c.speed_kt:.0f} kt | {task} | {c.seed} | {tr} | "
            f"{eps(r['with'])} | {eps(r['without'])} |"
        )
    n = len(rows)
    lines.append(
        f"| all | {n} sessions | | | | {sum(bool(r['with']) for r in rows)} with an episode | "
        f"{sum(bool(r['without']) for r in rows)} with an episode |"
    )
    return "\n".join(lines)


def _without_target(csv: Path) -> list[tuple[float, float, float]]:
    """The episodes of the session read as a log without its target (a tlog carries none):
    the detectors alone (``detect_in_record``), the target's column dropped."""
    from dataclasses import replace

    from parsers import read_log
    from pio_inspect.detect import detect_in_record

    rec = read_log(csv)
    bare = replace(rec, signals={k: v for k, v in rec.signals.items() if k != "pitch_target"})
    return [(e.start_s, e.end_s, e.frequency_rad_s) for e in detect_in_record(bare).episodes]


PAPER_PCD = (0.8, 0.35, 1.0)


def _spec(case: Case, pcd: tuple[float, float, float] | None) -> Any:
    from pio_inspect.config import ActuatorConfig, InputConfig, PCDConfig, PilotConfig
    from pio_inspect.fly import FlightCondition, SessionSpec
    from pio_inspect.sim.tasks import Remnant

    tl, ti, tau = case.pilot
    return SessionSpec(
        aircraft=case.aircraft,
        condition=FlightCondition(case.speed_kt * KT, 1524.0),
        pilot=PilotConfig(kp=case.kp, tl_s=tl, ti_s=ti, tau_s=tau),
        task=InputConfig(
            kind="sines",
            amplitudes_rad=tuple(a * D for a, _ in case.task),
            frequencies_rad_s=tuple(w for _, w in case.task),
            duration_s=120.0,
        ),
        actuator=ActuatorConfig(time_constant_s=0.05, rate_limit_rad_s=case.rate_limit_deg_s * D),
        remnant=Remnant(std_rad=0.3 * D, seed=case.seed),
        gain_schedule=_schedule(case) if case.pio else None,
        pcd=None if pcd is None else PCDConfig(*pcd),
    )


def _schedule(case: Case) -> Any:
    from pio_inspect.sim.tasks import GainSchedule

    if case.kind == "slow":  # the gain rises and stays: the slow limit cycle is not left
        return GainSchedule((0.0, 40.0, 50.0), (1.0, 1.0, case.gain_factor))
    g = case.gain_factor
    return GainSchedule((0.0, 40.0, 50.0, 85.0, 90.0), (1.0, 1.0, g, g, 1.0))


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
        whole = row.get("whole")
        if whole is not None and (whole["amplitude_deg"] or 0.0) >= 1.0:
            return "marginal"
        return "calm"
    hg, calm = row["truth"]["high_gain"], row["truth"]["calm"]
    if hg is None or hg["amplitude_deg"] is None:
        return "pio" if row["truth"]["stopped"] is not None else "marginal"
    if hg["amplitude_deg"] >= 1.0 and hg["amplitude_deg"] >= 2.0 * calm["amplitude_deg"]:
        return "pio"
    return "marginal"


def detected(row: dict[str, Any]) -> bool:
    a, b = row["case"].window_s
    return any(s < b and e > a for s, e, _ in row["episodes"])


def clopper_pearson(k: int, n: int) -> tuple[float, float]:
    """Two-sided 95% Clopper-Pearson (exact binomial) interval of a rate of k in n."""
    from scipy.stats import binomtest

    if n == 0:
        return (math.nan, math.nan)
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
    return (float(ci.low), float(ci.high))


def _pct(x: float | None) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{100 * x:+.0f}"


def _rate(k: int, n: int) -> str:
    lo, hi = clopper_pearson(k, n)
    if n == 0:
        return "0/0"
    return f"{k}/{n} ({100 * k / n:.1f}%; 95% CI {100 * lo:.1f}-{100 * hi:.1f}%)"


def table(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| set | aircraft | pilot TL/TI/tau s | rate limit deg/s | seed | session | truth (high-gain window) | "
        "episodes | detected | freq. err % | rate-limit err % | Kp err % | tau err ms |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        c = r["case"]
        lab = label(r)
        hg = r["truth"]["high_gain"] if c.pio else r.get("whole")
        tr = (
            "-"
            if hg is None or hg["amplitude_deg"] is None
            else f"{hg['amplitude_deg']:.1f} deg @ {hg['frequency_rad_s'] or math.nan:.2f}"
        )
        stop = r["truth"]["stopped"]
        if stop is not None:
            tr += f" (stopped {stop['time_s']:.0f} s)"
        eps = ", ".join(f"{s:.0f}-{e:.0f} s @ {w:.2f}" for s, e, w in r["episodes"]) or "none"
        det = detected(r)
        ferr = "-"
        a, b = c.window_s
        if lab == "pio" and det and c.pio and hg is not None and hg["frequency_rad_s"]:
            w = next(w for s, e, w in r["episodes"] if s < b and e > a)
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
            "calm": "false alarm" if r["episodes"] else "no",
            "pio": "yes" if det else "MISSED",
        }
        kind = f" ({c.kind})" if c.kind else ""
        lines.append(
            f"| {c.set} | {c.aircraft} {c.speed_kt:.0f} kt | {c.pilot[0]}/{c.pilot[1]}/{c.pilot[2]} | "
            f"{c.rate_limit_deg_s:g} | {c.seed} | {lab}{kind} | {tr} | {eps} | "
            f"{word.get(lab, 'yes' if det else 'no')} | {ferr} | {rerr} | {kp} | {tau} |"
        )
    return "\n".join(lines)


def _median_p90(v: list[float], scale: float, unit: str) -> str:
    if not v:
        return "-"
    return f"{scale * float(np.median(v)):.0f}{unit} / {scale * float(np.percentile(v, 90)):.0f}{unit}"


def summary(rows: list[dict[str, Any]], name: str) -> str:
    pio = [r for r in rows if label(r) == "pio"]
    calm = [r for r in rows if label(r) == "calm"]
    marg = [r for r in rows if label(r) == "marginal"]
    found = sum(detected(r) for r in pio)
    alarms = sum(bool(r["episodes"]) for r in calm)
    sines = [r for r in calm if r["case"].kind == "large sine"]
    slow = [r for r in pio if r["case"].kind == "slow"]
    return (
        f"| {name} | {len(rows)} | {len(pio)} | {len(calm)} | {len(marg)} | "
        f"{_rate(found, len(pio))} | {_rate(alarms, len(calm))} | "
        f"{sum(detected(r) for r in slow)}/{len(slow)} | "
        f"{sum(bool(r['episodes']) for r in sines)}/{len(sines)} |"
    )


def identification(rows: list[dict[str, Any]], name: str) -> str:
    pio = [r for r in rows if label(r) == "pio"]
    calm = [r for r in rows if label(r) == "calm"]
    rl = [
        abs(r["rate_est"] / r["truth"]["actuator"]["rate_limit_normalised_per_s"] - 1)
        for r in pio
        if r["rate_est"]
    ]
    within = sum(e <= 0.05 for e in rl)
    kp = [abs(r["kp_err"]) for r in calm if "kp_err" in r]
    tau = [abs(r["tau_err_s"]) for r in calm if "tau_err_s" in r]
    fast = [abs(r["tau_err_s"]) for r in calm if "tau_err_s" in r and r["case"].pilot[2] < 0.2]
    return (
        f"| {name} | {len(rl)}/{len(pio)} found, {within} within 5%, median error "
        f"{100 * float(np.median(rl)) if rl else math.nan:.1f}% | {len(kp)}/{len(calm)} | "
        f"{_median_p90(kp, 100, '%')} | {_median_p90(tau, 1000, ' ms')} | "
        f"{_median_p90(fast, 1000, ' ms')} |"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--write-docs", action="store_true", help="put the tables into docs/fly.md")
    ap.add_argument(
        "--set",
        choices=("tuning", "held-out", "all", "slow"),
        default="all",
        help="which sessions (slow: the violent slow PIOs of both sets)",
    )
    ap.add_argument("--fresh", action="store_true", help="fly and analyse again (ignore the cache)")
    ap.add_argument(
        "--analyses-of",
        metavar="HASH",
        help="use the analyses cached for this code hash (printed by the run that made them), "
        "e.g. to re-render the tables after a merge that did not touch detection",
    )
    ap.add_argument(
        "--sines",
        action="store_true",
        help="instead: the calm sessions with a large target sine, detection only "
        "(detect_in_record), read with and without their target",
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
        # each aircraft's PIO session of the first grid (first pilot) at the --whatif seed
        subset = [Case(ac, kt, kp, PILOTS[0], rl, args.whatif_seed, True) for ac, kt, kp, rl in AIRCRAFT]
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
    todo = {
        "tuning": tuning_cases(),
        "held-out": held_out_cases(),
        "all": cases(),
        "slow": [c for c in cases() if c.kind == "slow"],
    }[args.set]
    if args.sines:
        sines = sine_cases()
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            srows = list(pool.map(run_sines, [(c, args.fresh) for c in sines]))
        text = sines_table(srows) + "\n"
        print(text)
        print(f"({len(srows)} sessions in {time.perf_counter() - t0:.0f} s)")
        if args.write_docs:
            _write(text, "eval-jsbsim-sines")
        return 0
    code = args.analyses_of or _code_hash()
    if args.analyses_of:
        print(f"(the analyses cached for code hash {code}, not the present code's)")
    rows: list[dict[str, Any]] = []
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for row in pool.map(run_case, [(c, args.fresh, code) for c in todo]):
            rows.append(row)
            c = row["case"]
            print(
                f"  {len(rows)}/{len(todo)} {c.set} {c.aircraft} {'PIO' if c.pio else 'calm'} "
                f"{c.kind} seed {c.seed}: {label(row)}, episodes {len(row['episodes'])}",
                flush=True,
            )
    head = (
        "| set | sessions | PIO | calm | marginal | PIO detected | false alarms | "
        "slow PIOs detected | large-sine calm sessions with an episode |\n"
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    )
    id_head = (
        "| set | rate limit (PIO sessions) | pilot fits (calm) | pilot Kp abs. err median / p90 | "
        "pilot tau abs. err median / p90 | tau, the 0.18 s pilot only |\n"
        "| --- | --- | --- | --- | --- | --- |"
    )
    sets = [s for s in ("held-out", "tuning") if any(r["case"].set == s for r in rows)]
    by = {s: [r for r in rows if r["case"].set == s] for s in sets}
    text = (
        f"{head}\n"
        + "\n".join(summary(by[s], f"JSBSim {s}") for s in sets)
        + f"\n\n{id_head}\n"
        + "\n".join(identification(by[s], f"JSBSim {s}") for s in sets)
        + f"\n\n{table(rows)}\n"
    )
    if args.set == "slow":
        text = f"{table(rows)}\n"
    text += f"\n(analyses of code hash {code})\n"
    print(text)
    print(f"({len(rows)} sessions in {time.perf_counter() - t0:.0f} s)")
    if args.write_docs:
        _write(text, "eval-jsbsim-slow" if args.set == "slow" else "eval-jsbsim")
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
