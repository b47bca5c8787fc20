"""PIO-prediction criteria against flown sessions: does the PIO-prone verdict match what flew?

    python benchmarks/eval_criteria_flown.py [--jobs 2] [--write-docs]

For each aircraft below and each of two elevator rate limits, three sessions are flown in JSBSim by
``pio_inspect.fly`` (the McRuer pilot Kp (0.49 s + 1)/(0.6 s + 1) exp(-0.18 s), remnant 0.3 deg,
seed 21, the default sum-of-sines pitch task, 120 s):

1. *calm*: the pilot at a constant low gain. ``analyse`` identifies the vehicle from it (the
   JSON's ``vehicle_model``: stick to pitch rate, delay, actuator lag) and the criteria are computed
   on that model exactly as the report does: the bandwidth criterion (Gibson's phase delay),
   Neal-Smith and Smith-Geddes (``pio_inspect.report.derive``; boundaries UNVERIFIED).
2. *high gain*: the same pilot, seed and actuator, the gain rising to four times the calm gain between
   40 and 50 s, held to 85 s, relaxed by 90 s. It developed a PIO (truth, from the flight, not a
   detector) when its band-passed tracking error in the high-gain window (the truth file's
   ``high_gain``) is at least 1 deg and at least twice the calm window's, or when the session
   departed (the truth's ``stopped``). ``analyse``'s episodes overlapping 40-95 s are shown beside.
3. *mild gain*: the same with the gain rising to twice the calm gain, labelled from its truth only
   (no ``analyse``): a session where the criteria's PIO-prone verdict can be wrong the other way.

PIO-prone verdicts: bandwidth and Neal-Smith when their Level is 2 or worse (outside Level 1);
Smith-Geddes when it predicts an attitude PIO (phase of theta/stick below -180 deg at its criterion
frequency). The table prints the figures, the verdicts, the flown truth and the agreement.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

D = math.pi / 180.0
KT = 1852.0 / 3600.0
#: aircraft, speed [kt], calm gain [rad of surface / rad of attitude error]
AIRCRAFT = (
    ("c172p", 100.0, 1.0),
    ("T37", 200.0, 1.0),
    ("F4N", 300.0, 1.0),
)
#: elevator rate limits [deg/s]: a tight one and a generous one
RATE_LIMITS_DEG_S = (20.0, 80.0)
PILOT = (0.49, 0.6, 0.18)
SEED = 21
SCHEDULE_TIMES_S = (0.0, 40.0, 50.0, 85.0, 90.0)
#: the high-gain factor of the table (fly's documented schedule) and a milder one, flown for truth only
GAIN_FACTOR = 4.0
MILD_GAIN_FACTOR = 2.0
PIO_WINDOW_S = (40.0, 95.0)
DOC = ROOT / "docs" / "pio-criteria.md"
MARKER = "eval-criteria-flown"


@dataclass(frozen=True)
class Pair:
    """One aircraft and actuator: a calm session and a high-gain one."""

    aircraft: str
    speed_kt: float
    kp: float
    rate_limit_deg_s: float
    duration_s: float = 120.0


def pairs() -> list[Pair]:
    """The fixed grid of the table."""
    return [Pair(ac, kt, kp, rl) for ac, kt, kp in AIRCRAFT for rl in RATE_LIMITS_DEG_S]


def spec(pair: Pair, gain_factor: float | None) -> Any:
    """The ``SessionSpec`` of the calm (``gain_factor=None``) or a high-gain session of ``pair``."""
    from pio_inspect.config import ActuatorConfig, InputConfig, PilotConfig
    from pio_inspect.fly import FlightCondition, SessionSpec
    from pio_inspect.sim.tasks import GainSchedule, Remnant

    tl, ti, tau = PILOT
    return SessionSpec(
        aircraft=pair.aircraft,
        condition=FlightCondition(pair.speed_kt * KT, 1524.0),
        pilot=PilotConfig(kp=pair.kp, tl_s=tl, ti_s=ti, tau_s=tau),
        task=InputConfig(
            kind="sines",
            amplitudes_rad=(2 * D, 1.2 * D, 0.6 * D),
            frequencies_rad_s=(0.31, 0.73, 1.57),
            duration_s=pair.duration_s,
        ),
        actuator=ActuatorConfig(time_constant_s=0.05, rate_limit_rad_s=pair.rate_limit_deg_s * D),
        remnant=Remnant(std_rad=0.3 * D, seed=SEED),
        gain_schedule=None
        if gain_factor is None
        else GainSchedule(SCHEDULE_TIMES_S, (1.0, 1.0, gain_factor, gain_factor, 1.0)),
    )


def _analyse(session: Any) -> Any:
    from parsers import read_log
    from parsers.writers.csv import write_csv
    from pio_inspect.analysis import AnalyseOptions, analyse_record
    from pio_inspect.fly.record import history

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "s.csv"
        write_csv(path, history(session))
        rec = read_log(path)
    return analyse_record(rec, AnalyseOptions(whatif=False))


def criteria_of(vehicle_model: dict[str, Any], airspeed_m_s: float | None = None) -> dict[str, Any]:
    """Bandwidth, Neal-Smith and Smith-Geddes of a vehicle as ``analyse``'s JSON gives it.

    Parameters
    ----------
    vehicle_model
        The JSON's ``vehicle_model`` object (``num``, ``den`` [stick to rad/s], ``delay_s`` [s],
        ``actuator_time_constant_s`` [s] or null).
    airspeed_m_s
        The JSON's ``airspeed_m_s`` (the session's airspeed), for the Smith-Geddes phase parameter
        as the report computes it. [m/s]
    """
    import numpy as np

    from pio_inspect.hq.bandwidth import bandwidth_criterion
    from pio_inspect.identify.vehicle import ActuatorFit, VehicleModelFit
    from pio_inspect.loop import Vehicle
    from pio_inspect.report.derive import pio_criteria, vehicle_attitude_response

    tau_a = vehicle_model.get("actuator_time_constant_s")
    summary = VehicleModelFit(
        vehicle=Vehicle(
            num=tuple(float(x) for x in vehicle_model["num"]),
            den=tuple(float(x) for x in vehicle_model["den"]),
            delay_s=float(vehicle_model.get("delay_s") or 0.0),
        ),
        vaf=float(vehicle_model.get("vaf") or math.nan),
        order=vehicle_model.get("order") or "second-order",
        input_signal=str(vehicle_model.get("input") or ""),
        window_s=(math.nan, math.nan),
        used_fraction=math.nan,
        sample_rate_hz=math.nan,
        actuator=None if not tau_a else ActuatorFit(float(tau_a), math.nan, math.nan, math.nan),
    )
    bw = bandwidth_criterion(
        lambda w: vehicle_attitude_response(summary, np.asarray(w, dtype=float)), category="A"
    )
    c = pio_criteria(summary, airspeed_m_s)
    ns, sg = c.neal_smith, c.smith_geddes
    return {
        "bw_rad_s": bw.w_bw_rad_s,
        "tau_p_s": bw.tau_p_s,
        "bw_level": bw.level,
        "bw_reason": "" if bw.applicable else bw.reason,
        "ns_compensation_deg": ns.compensation_deg,
        "ns_peak_db": ns.resonance_peak_db,
        "ns_level": ns.level,
        "ns_reason": "" if ns.applicable else ns.reason,
        "sg_frequency_rad_s": sg.criterion_frequency_rad_s,
        "sg_phase_deg": sg.phase_deg,
        "sg_attitude_pio": sg.attitude_pio,
        "sg_level": sg.level,
        "sg_phase_parameter_deg": sg.phase_parameter_deg,
    }


def flown_pio(truth: dict[str, Any]) -> bool:
    """Whether a high-gain session developed a PIO, from its truth document alone."""
    if truth.get("stopped") is not None:
        return True
    hg, calm = truth["high_gain"], truth["calm"]
    if hg is None or calm is None:
        return False
    return bool(hg["amplitude_deg"] >= 1.0 and hg["amplitude_deg"] >= 2.0 * calm["amplitude_deg"])


def run_pair(pair: Pair) -> dict[str, Any]:
    """Fly both sessions of ``pair``, identify and judge the calm one, label the high-gain one."""
    from pio_inspect.fly import fly
    from pio_inspect.fly.record import truth

    calm = _analyse(fly(spec(pair, None))).to_dict()
    row: dict[str, Any] = {"pair": pair, "vehicle_model": calm.get("vehicle_model")}
    vm = calm.get("vehicle_model")
    row["criteria"] = None if vm is None else criteria_of(vm, calm.get("airspeed_m_s"))
    session = fly(spec(pair, GAIN_FACTOR))
    doc = truth(session)
    mild = truth(fly(spec(pair, MILD_GAIN_FACTOR)))
    row["truth_mild"] = mild
    row["flown_pio_mild"] = flown_pio(mild)
    res = _analyse(session)
    a, b = PIO_WINDOW_S
    eps = [(e.start_s, e.end_s, e.frequency_rad_s) for e in res.episodes]
    row["truth"] = doc
    row["flown_pio"] = flown_pio(doc)
    row["detected"] = any(s < b and e > a for s, e, _ in eps)
    row["episodes"] = eps
    return row


def prone(c: dict[str, Any]) -> dict[str, bool | None]:
    """The three PIO-prone verdicts (None where the criterion gave no Level)."""
    bw = None if c["bw_level"] is None else c["bw_level"] >= 2
    ns = None if c["ns_level"] is None else c["ns_level"] >= 2
    return {"bw": bw, "ns": ns, "sg": bool(c["sg_attitude_pio"])}


def _f(x: float | None, fmt: str) -> str:
    return "-" if x is None or not math.isfinite(x) else format(x, fmt)


def _yn(x: bool | None) -> str:
    return "-" if x is None else ("yes" if x else "no")


def _flown(doc: dict[str, Any], pio: bool) -> str:
    hg, stop = doc["high_gain"], doc.get("stopped")
    osc = "-" if hg is None else f"{hg['amplitude_deg']:.1f} deg @ {_f(hg['frequency_rad_s'], '.2f')}"
    if stop is not None:
        osc += f"; departed at {stop['time_s']:.0f} s"
    return f"{'PIO' if pio else 'no PIO'} ({osc})"


def _agree(v: dict[str, bool | None], pio: bool) -> str:
    return " / ".join("-" if x is None else ("yes" if x == pio else "NO") for x in v.values())


def table(rows: list[dict[str, Any]]) -> str:
    """The markdown table of the rows."""
    g, m = f"{GAIN_FACTOR:g}", f"{MILD_GAIN_FACTOR:g}"
    head = (
        "| aircraft | rate limit deg/s | bandwidth: omega_BW rad/s, tau_p s, Level | "
        "Neal-Smith: compensation deg, peak dB, Level | Smith-Geddes: omega_c rad/s, phase deg "
        "(phase parameter deg), Level | "
        f"PIO-prone (BW / NS / SG) | flown, gain x{g} | detected (x{g}) | agreement x{g} (BW / NS / SG) | "
        f"flown, gain x{m} | agreement x{m} |"
    )
    lines = [head, "| " + " | ".join(["---"] * 11) + " |"]
    for r in rows:
        p: Pair = r["pair"]
        flown = _flown(r["truth"], r["flown_pio"])
        mild = _flown(r["truth_mild"], r["flown_pio_mild"])
        name = f"{p.aircraft} {p.speed_kt:.0f} kt"
        c = r["criteria"]
        if c is None:
            lines.append(
                f"| {name} | {p.rate_limit_deg_s:.0f} | no vehicle identified | - | - | - | {flown} | "
                f"{_yn(r['detected'])} | - | {mild} | - |"
            )
            continue
        v = prone(c)
        lines.append(
            f"| {name} | {p.rate_limit_deg_s:.0f} | "
            f"{_f(c['bw_rad_s'], '.2f')}, {_f(c['tau_p_s'], '.3f')}, {c['bw_level'] or '-'} | "
            f"{_f(c['ns_compensation_deg'], '+.0f')}, {_f(c['ns_peak_db'], '.1f')}, {c['ns_level'] or '-'} | "
            f"{_f(c['sg_frequency_rad_s'], '.2f')}, {_f(c['sg_phase_deg'], '.0f')} "
            f"({_f(c.get('sg_phase_parameter_deg'), '.0f')}), {c['sg_level'] or '-'} | "
            f"{_yn(v['bw'])} / {_yn(v['ns'])} / {_yn(v['sg'])} | {flown} | {_yn(r['detected'])} | "
            f"{_agree(v, r['flown_pio'])} | {mild} | {_agree(v, r['flown_pio_mild'])} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (2)")
    ap.add_argument("--write-docs", action="store_true", help=f"write the table into {DOC.name}")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    grid = pairs()
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        rows = list(pool.map(run_pair, grid))
    text = table(rows)
    wall = time.perf_counter() - t0
    print(text)
    print(f"\n{len(rows)} aircraft/actuator pairs, {3 * len(rows)} sessions, {wall:.0f} s")
    if args.write_docs:
        _write(text)
    return 0


def _write(text: str) -> None:
    doc = DOC.read_text(encoding="utf-8")
    start, end = f"<!-- {MARKER} -->", f"<!-- /{MARKER} -->"
    i, j = doc.find(start), doc.find(end)
    if i < 0 or j < 0:
        raise SystemExit(f"{DOC}: markers {start} ... {end} not found")
    DOC.write_text(doc[: i + len(start)] + "\n" + text + "\n" + doc[j:], encoding="utf-8")


if __name__ == "__main__":
    raise SystemExit(main())
