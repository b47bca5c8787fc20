"""How well the what-if replay re-flies a PIO episode, on simulated sessions with known parameters.

One command: ``python benchmarks/eval_replay.py [--seeds 1 2 3] [--write-docs]``. The sessions are
those of tests/test_replay_episode.py (tests/replay_helpers.py: the sample log's scenario with its
rate limit and PIO gain varied, the pilot holding the PIO gain to the end). For each: the
observed episode (the detector's), the replay of the identified loop and the replay of the true
loop through the same path, as ratios to the observed amplitude and frequency, the pilot's
describing function measured in the episode against the true pilot's, and whether the PCD would
have prevented it according to each. A second table gives each corrector of the what-if
(``pcd``, ``pcd_optimised``, ``phase_compensated_rate_limiter``, ``command_gain``): its suppression
ratio and verdict in the identified replay beside the true loop's, and the corrector each
recommends. ``--write-docs`` replaces the tables between the markers in docs/identification.md and
docs/correctors.md.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from replay_helpers import TAU_S, TI_S, TL_S, simulate_session, truth_replay  # noqa: E402

from pio_inspect.identify import PilotParams, pilot_response  # noqa: E402

CONFIGS = ((6.0, 0.6), (4.0, 0.6), (9.0, 0.6), (6.0, 0.5))
TOL = (0.35, 0.15)
START, END = "<!-- replay-table:start -->", "<!-- replay-table:end -->"
C_START, C_END = "<!-- corrector-replay-table:start -->", "<!-- corrector-replay-table:end -->"
NAMES = ("pcd", "pcd_optimised", "phase_compensated_rate_limiter", "command_gain")


def _cell(w: object, name: str) -> str:
    res = getattr(w, "result", None)
    if res is None:
        return "not run"
    r = res.run_of(name)
    if r is None:
        return "-"
    ratio = "n/a" if r.suppression_ratio is None else f"{r.suppression_ratio:.2f}"
    return f"{ratio} ({'diverged' if r.diverged else 'PIO' if r.pio else 'no PIO'})"


def _ok(amp: float, freq: float) -> bool:
    return abs(amp - 1) <= TOL[0] and abs(freq - 1) <= TOL[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--write-docs", action="store_true")
    args = ap.parse_args(argv)
    rows = [
        "| rate limit deg/s | Kp | seed | episode s | observed deg @ rad/s | identified amp. / freq. ratio "
        "| truth amp. / freq. ratio | pilot gain err % | pilot phase err deg | prevented (id / truth) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    crow = [
        "| rate limit deg/s | Kp | seed | "
        + " | ".join(f"{n} (identified / truth)" for n in NAMES)
        + " | best (identified / truth) |",
        "| --- | --- | --- | " + " | ".join("---" for _ in NAMES) + " | --- |",
    ]
    n_truth = n_both = n_agree = n_best = n_best_both = 0
    t0 = time.perf_counter()
    for rl, kp in CONFIGS:
        for seed in args.seeds:
            s = simulate_session(rl, kp, seed)
            w = s.analysis.whatif
            if w is None or w.episode is None:
                rows.append(f"| {rl:g} | {kp:g} | {seed} | no episode replayed | | | | | | |")
                continue
            tr = truth_replay(s)
            if w.run and tr.result is not None:
                ib = w.result.best if w.result is not None else None
                tb = tr.result.best
                n_best_both += 1
                n_best += ib == tb
            else:
                ib = None if w.result is None else w.result.best
                tb = None if tr.result is None else tr.result.best
            crow.append(
                f"| {rl:g} | {kp:g} | {seed} | "
                + " | ".join(f"{_cell(w, n)} / {_cell(tr, n)}" for n in NAMES)
                + f" | {ib if w.run else 'not run'} / {tb} |"
            )
            e, te = w.episode, tr.episode
            assert te is not None
            t_ok = _ok(te.amplitude_ratio, te.frequency_ratio)
            i_ok = _ok(e.amplitude_ratio, e.frequency_ratio)
            n_truth += t_ok
            n_both += t_ok and i_ok
            n_agree += t_ok and w.prevented == tr.prevented
            gain = phase = "-"
            pt = w.pilot_point
            if pt is not None:
                true = complex(
                    pilot_response(PilotParams(kp, TL_S, TI_S, TAU_S), np.array([pt.frequency_rad_s]))[0]
                )
                gain = f"{100 * (pt.gain / abs(true) - 1):+.0f}"
                err = (pt.phase_deg - math.degrees(np.angle(true)) + 180) % 360 - 180
                phase = f"{err:+.1f}"
            mark = "" if t_ok else " (truth off)"
            rows.append(
                f"| {rl:g} | {kp:g} | {seed} | {e.window_s[0]:.0f}-{e.window_s[1]:.0f} | "
                f"{e.observed_amplitude_deg:.1f} @ {e.observed_frequency_rad_s:.2f} | "
                f"{e.amplitude_ratio:.2f} / {e.frequency_ratio:.2f}{'' if i_ok else ' x'} | "
                f"{te.amplitude_ratio:.2f} / {te.frequency_ratio:.2f}{mark} | {gain} | {phase} | "
                f"{w.prevented} / {tr.prevented} |"
            )
    table = "\n".join(rows)
    summary = (
        f"Where the truth replay reproduces the episode ({n_truth} sessions): the identified replay "
        f"does in {n_both}, the PCD verdicts agree in {n_agree}."
    )
    ctable = "\n".join(crow)
    csummary = (
        f"Where both replays ran ({n_best_both} sessions), the recommended corrector agrees in {n_best}."
    )
    print(table)
    print(summary)
    print()
    print(ctable)
    print(csummary)
    print(f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    if args.write_docs:
        doc = ROOT / "docs" / "identification.md"
        text = doc.read_text(encoding="utf-8")
        a, b = text.index(START) + len(START), text.index(END)
        doc.write_text(text[:a] + "\n" + table + "\n\n" + summary + "\n" + text[b:], encoding="utf-8")
        doc = ROOT / "docs" / "correctors.md"
        text = doc.read_text(encoding="utf-8")
        a, b = text.index(C_START) + len(C_START), text.index(C_END)
        doc.write_text(text[:a] + "\n" + ctable + "\n\n" + csummary + "\n" + text[b:], encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
