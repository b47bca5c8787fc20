"""An estimate on the PIO rating scale (1-6) from what the log shows.

The scale (MIL-STD-1797; docs/sources.md, recalled outline): 1 no tendency; 2 undesirable motions that
technique prevents; 3 undesirable motions easily induced; 4 oscillations, the pilot must reduce
gain or abandon the task; 5 divergent oscillations, the pilot must open the loop; 6 divergent with
normal control. A rating is the pilot's own judgement; this estimate maps the log's evidence onto
the scale with rules of ours (docs/scoring.md), and the literature warns that grading severity from
data is hard (a wavelet classifier reached 53% mean accuracy).
"""

from __future__ import annotations

from ..detect import Episode
from .subscores import severity_weight

__all__ = ["pio_rating"]


def pio_rating(
    episodes: tuple[Episode, ...],
    window_s: tuple[float, float],
    *,
    phase_margin_deg: float | None,
    saturated_fraction: float | None,
) -> tuple[int, str]:
    """The rating estimate and the reason, in words.

    Rules, first match wins:

    - 6: severe oscillation for half the session or more (it did not stop while flying normally);
    - 5: a severe episode;
    - 4: moderate episodes covering 10% of the session or more;
    - 3: any episode;
    - 2: no episode, but the loop was close to oscillating (phase margin under 30 deg) or the
      surface touched its rate limit for over 2% of the time;
    - 1: otherwise.
    """
    length = max(window_s[1] - window_s[0], 1e-9)
    severe = [e for e in episodes if e.severity == "severe"]
    severe_share = sum(e.end_s - e.start_s for e in severe) / length
    moderate_share = (
        sum(e.end_s - e.start_s for e in episodes if severity_weight(e.severity) >= 0.75) / length
    )
    if severe and severe_share >= 0.5:
        return 6, (
            f"severe oscillation for {100 * severe_share:.0f}% of the session: it kept going in "
            "normal flying (divergent with normal control)"
        )
    if severe:
        return 5, "a severe oscillation: the kind a pilot stops only by letting go of the loop"
    if moderate_share >= 0.1:
        return 4, (
            f"moderate oscillations for {100 * moderate_share:.0f}% of the session: the task had "
            "to be flown with reduced gain"
        )
    if episodes:
        return 3, "short oscillations appeared: undesirable motions were easily induced"
    near = phase_margin_deg is not None and phase_margin_deg < 30.0
    limited = saturated_fraction is not None and saturated_fraction > 0.02
    if near or limited:
        why = "the loop was close to oscillating" if near else "the surface touched its rate limit"
        return 2, f"no oscillation, but {why}: undesirable motions that technique kept away"
    return 1, "no tendency to oscillate"
