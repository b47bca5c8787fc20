"""The PIO part of the ``analyse`` summary and its options: episodes, sample-rate honesty, what-if."""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING, Any, Literal

from . import _output

if TYPE_CHECKING:
    from ..analysis import AnalysisResult
    from ..clock import Clock
    from ..config import PCDConfig

__all__ = [
    "add_pio_arguments",
    "corrector_lines",
    "detection_lines",
    "parse_compensators",
    "parse_pcd",
    "pio_exit_status",
    "whatif_lines",
]


def add_pio_arguments(p: Any) -> None:
    """``--pcd`` and ``--fail-on-pio`` of ``analyse``."""
    p.add_argument(
        "--pcd",
        metavar="T1,T2[,K]|optimise",
        help="corrector of the what-if: time constants in s (and gain), or 'optimise' for the "
        "optimiser's (slow); default the paper's 0.8,0.35",
    )
    p.add_argument(
        "--compensators",
        metavar="LIST",
        help="correctors the what-if replays, comma-separated: pcd, pcd_optimised, "
        "phase_compensated_rate_limiter, command_gain (the default: these four), any other "
        "registered corrector, or all",
    )
    p.add_argument(
        "--no-whatif", action="store_true", help="skip the what-if replay with and without the PCD"
    )
    p.add_argument(
        "--fail-on-pio",
        action="store_true",
        help=f"exit with status {_output.EXIT_PIO} when a PIO episode is found (for scripts)",
    )


def parse_pcd(text: str | None) -> PCDConfig | Literal["optimise"] | None:
    """``"0.8,0.35"`` or ``"0.8,0.35,1"`` to a :class:`PCDConfig`; ``"optimise"``; None.

    Raises
    ------
    UsageError
        For a malformed value (the CLI's status 2).
    """
    from ..config import PCDConfig

    if text is None:
        return None
    if text.strip().lower() in ("optimise", "optimize"):
        return "optimise"
    parts = [s.strip() for s in text.split(",")]
    if len(parts) not in (2, 3):
        raise _output.UsageError(f"--pcd takes T1,T2 or T1,T2,K (seconds, gain), got {text!r}.")
    try:
        values = [float(s) for s in parts]
    except ValueError as exc:
        raise _output.UsageError(f"--pcd takes numbers: T1,T2[,K], got {text!r}.") from exc
    from ..loop.compensator import CompensatorError

    try:
        return PCDConfig(t1_s=values[0], t2_s=values[1], k=values[2] if len(values) == 3 else 1.0)
    except CompensatorError as exc:  # names the parameter: "pcd: t1_s must be greater than zero"
        raise _output.UsageError(
            f"--pcd values must be finite and greater than zero ({str(exc).rstrip('.')}), got {text!r}."
        ) from exc


def parse_compensators(text: str | None) -> tuple[str, ...]:
    """``--compensators``: names of the correctors to replay (default all four).

    Raises
    ------
    UsageError
        For an unknown name (the message lists the known ones).
    """
    from ..whatif.correctors import CORRECTOR_NAMES, known_corrector_names

    if text is None:
        return CORRECTOR_NAMES
    known = known_corrector_names()
    items = [s.strip() for s in text.split(",") if s.strip()]
    if items == ["all"]:
        return known
    bad = [s for s in items if s not in known]
    if bad or not items:
        raise _output.UsageError(
            f"--compensators takes a comma-separated list of {', '.join(known)} (or all), got {text!r}."
        )
    return tuple(dict.fromkeys(items))


def pio_exit_status(args: argparse.Namespace, result: AnalysisResult, status: int) -> int:
    """``--fail-on-pio``: status 4 when an episode was found, else ``status`` unchanged."""
    if getattr(args, "fail_on_pio", False) and result.episodes:
        return _output.EXIT_PIO
    return status


def _verdict(doc: Any, episode: bool, without: Any = None) -> str:
    """One run's verdict; ``without`` (the run without the PCD) marks the run with it.

    In a replayed episode the run with the PCD is judged by the episode rule (replay.py), not by
    its growth: the line says the rule instead of the growth (the JSON keeps ``growth_ratio``).
    """
    from ..whatif.replay import PCD_PIO_SHARE

    v = doc.verdict
    word = "PIO" if v.pio else "no PIO"
    if not episode:
        return f"{word} (final oscillation {v.amplitude_deg:.2g} deg, growth {v.growth_ratio:.2f})"
    size = f"replayed episode {v.amplitude_deg:.2g} deg at {v.frequency_rad_s:.2f} rad/s"
    if without is None:
        return f"{word} ({size}, growth {v.growth_ratio:.2f})"
    a0 = without.verdict.amplitude_deg
    if not (math.isfinite(a0) and a0 > 0):  # the episode rule could not apply: the growth decided
        return f"{word} ({size}, growth {v.growth_ratio:.2f})"
    if v.diverged:
        return f"PIO: the run diverged ({size})"
    half = f"{PCD_PIO_SHARE:g} of" if PCD_PIO_SHARE != 0.5 else "half"
    if v.pio:
        return f"PIO: the episode is more than {half} that without the PCD ({size})"
    if v.amplitude_deg <= PCD_PIO_SHARE * a0:
        lead = "prevented" if without.verdict.pio else "no PIO"
        return f"{lead}: the episode is at most {half} that without the PCD ({size})"
    return f"no PIO: its oscillation stays under the verdict's threshold ({size})"


def detection_lines(result: AnalysisResult, clock: Clock | None = None) -> list[str]:
    """Lines for the summary: what was found, or why detection was not possible."""
    from ..clock import Clock
    from ..detect.episodes import category_text

    clock = clock or Clock()
    lines: list[str] = []
    safe = _output.terminal_safe
    det = result.detection
    if det is None:
        lines.append("PIO       not examined (see the notes)")
        return lines
    if not det.supported:
        lines.append(f"PIO       cannot tell: {_output.terminal_safe(det.reason, 300)}")
    elif not det.episodes:
        lo, hi = det.band_rad_s or (math.nan, math.nan)
        lines.append(f"PIO       none found ({lo:.3g}-{hi:.3g} rad/s examined)")
    else:
        lines.append(f"PIO       {len(det.episodes)} episode(s)")
        for e in det.episodes:
            cat = f"category {category_text(e.category)}"
            sat = (
                ""
                if math.isnan(e.rate_saturated_fraction)
                else f", rate-saturated {100 * e.rate_saturated_fraction:.0f}%"
            )
            lines.append(
                f"          {clock.span(e.start_s, e.end_s)}  {e.frequency_rad_s:.2f} rad/s  "
                f"{e.amplitude_deg:.1f} deg  phase {e.phase_deg:.0f} deg  {e.severity}, {cat}{sat}"
                f"  [{'+'.join(e.detectors)}]{'' if e.mode is None else '  mode ' + safe(e.mode, 40)}"
            )
            drift = e.frequency_drift
            if drift is not None and (e.category == "II" or abs(drift) >= 0.1):
                growth = e.track[0][1]
                lines.append(
                    f"            frequency {e.onset_frequency_rad_s:.2f} -> {e.frequency_rad_s:.2f} rad/s "
                    f"({100 * drift:+.0f}%) from onset to peak, amplitude {growth:.1f} -> "
                    f"{e.amplitude_deg:.1f} deg over {len(e.track)} track points"
                    + (
                        ": the rate-limited (Category II) signature"
                        if e.category == "II" and drift < 0
                        else ""
                    )
                )
            lines.extend(f"            caveat: {safe(n, 300)}" for n in e.notes)
    for r in det.rejected:
        lines.append(f"          set aside {clock.span(r.start_s, r.end_s)}: {safe(r.reason, 300)}")
    if det.supported and det.reason:
        lines.append(f"          note: {_output.terminal_safe(det.reason, 300)}")
    lines.extend(whatif_lines(result, clock))
    return lines


def _num(v: float | None, spec: str) -> str:
    if v is None or math.isnan(v):
        return "n/a"
    if math.isinf(v):
        return "diverged" if v > 0 else "-inf"
    return format(v, spec)


def corrector_lines(whatif: Any, where: str = "outside the episode") -> list[str]:
    """The table of correctors (one line each) and the recommendation, from a what-if result;
    ``where`` says over which span the tracking error is taken."""
    safe = _output.terminal_safe
    runs = whatif.runs
    if not runs:
        return []
    lines = [
        "          correctors: replayed amplitude and frequency; suppression = amplitude with / "
        f"without; tracking = tracking error with / without ({where})"
    ]
    from ..sim.verdict import AMPLITUDE_FLOOR_DEG

    width = max(len(r.name) for r in runs)
    for r in runs:
        state = "diverged" if r.diverged else ("PIO" if r.pio else "no PIO")
        amp, freq = _num(r.amplitude_deg, ".2g"), _num(r.frequency_rad_s, ".2f")
        if r.amplitude_deg < AMPLITUDE_FLOOR_DEG:  # the replay's round-off, not an oscillation
            amp, freq = f"<{AMPLITUDE_FLOOR_DEG:g}", "-"
        lines.append(
            f"            {r.name:<{width}}  {state:<8} {amp:>8} deg "
            f"{freq:>5} rad/s  suppression {_num(r.suppression_ratio, '.2f'):>5}  "
            f"tracking {_num(r.tracking_error_ratio, '.2f'):>5}  {safe(r.compensator.label, 120)}"
            f"{'; ' + safe(r.note, 160) if r.note else ''}"
        )
    best = whatif.best
    lines.append(f"          recommended: {best if best else 'none'} ({safe(whatif.best_reason, 400)})")
    return lines


def whatif_lines(result: AnalysisResult, clock: Clock | None = None) -> list[str]:
    """The what-if's lines: the replay (its times on ``clock``), the PCD's legacy lines, the
    correctors, the notes."""
    from ..clock import Clock

    clock = clock or Clock()
    lines: list[str] = []
    w = result.whatif
    if w is None:
        return lines
    if not w.run or w.result is None:
        lines.append(f"what-if   not run: {_output.terminal_safe(w.reason, 400)}")
        return lines
    if w is not None:
        p = w.pcd
        span = w.pilot_window_s or (math.nan, math.nan)
        task = clock.text(w.task_timed or w.task)
        lines.append(
            f"what-if   replayed pilot ({clock.span(*span, 0)}) and "
            f"vehicle on the {task}; PCD T1 {p.t1_s:g} s, T2 {p.t2_s:g} s, k {p.k:g} ({w.pcd_source})"
        )
        ep = w.episode is not None
        if ep and w.episode is not None:
            lines.append(
                f"          observed episode {w.episode.observed_amplitude_deg:.2g} deg at "
                f"{w.episode.observed_frequency_rad_s:.2f} rad/s"
            )
        lines.append(f"          without the PCD: {_verdict(w.result.without_pcd, ep)}")
        if w.result.with_pcd is not None:
            lines.append(
                f"          with the PCD:    "
                f"{_verdict(w.result.with_pcd, ep, w.result.without_pcd if ep else None)}"
            )
        ratio = w.result.suppression_ratio
        if ratio is not None:
            verdict = {True: "the PCD would have prevented it", False: "", None: ""}[w.prevented]
            lines.append(
                f"          suppression ratio {ratio:.2f} (with / without){'; ' + verdict if verdict else ''}"
            )
        lines.extend(corrector_lines(w.result))
        for n in w.notes:
            lines.append(f"          note: {_output.terminal_safe(n, 300)}")
    return lines
