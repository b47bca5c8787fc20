"""The live rate-saturation check and the live ``control_saturation`` flight events (issue 14).

The watcher runs the offline check, :func:`pio_inspect.identify.saturation.saturation_report`, on
the data it keeps whenever its flight-event finder runs (once a second), so the check had to be
cheap: the plateau search and the interval merge are done on whole arrays. References, each
known independently of the watcher:

- numpy's own ``np.quantile`` (the candidates of the plateau search), and the rule as the module
  states it, one candidate and one saturated sample at a time (the loops below: the search as it
  was written before it was vectorised);
- a rate limiter simulated here, with a known limit and known saturated samples, written as a
  tlog through pymavlink's encoders (the surface as 1 us servo PWM);
- the shipped sample's simulated actuator (6 deg/s over 10 deg of travel: 0.6 travel/s) and the
  offline analysis of the same file.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import numpy as np
import pytest
from deadline_helpers import deadline

from parsers import LogRecord, Signal, read_log
from parsers.writers import FlightHistory
from parsers.writers.tlog import write_tlog
from pio_inspect.detect import Episode
from pio_inspect.events import find_flight_events
from pio_inspect.identify.saturation import (
    SaturationReport,
    estimate_rate_limit,
    finite_rates,
    rate_quantum,
    saturation_report,
    sorted_quantiles,
)
from pio_inspect.watch import LiveConfig, ReplayLink, WatchEvent, WatchOptions, WatchSession
from pio_inspect.watch.flight_events import flight_event_hook

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_logs" / "pio_flight.tlog"
TEST_TIMEOUT_S = 300
LIMIT = 0.6  # the simulated actuator's rate limit [travel/s]
DT = 0.02  # 50 Hz [s]
BURSTS = ((30.0, 36.0), (60.0, 63.0), (90.0, 98.0))  # a fast command the actuator cannot follow [s]


@pytest.fixture(autouse=True)
def _time_limit() -> Iterator[None]:
    with deadline(TEST_TIMEOUT_S):
        yield


# ----------------------------------------------------------------------------- the rule, stated
def _plateau_one_candidate_at_a_time(
    abs_rate: np.ndarray,
    tolerance: float = 0.02,
    min_share: float = 0.01,
    min_contrast: float = 4.0,
    max_above: float = 0.25,
) -> float | None:
    """The plateau search as the module states it: each candidate band in turn, the fullest kept."""
    a = np.sort(abs_rate[np.isfinite(abs_rate)])
    n = a.size
    if n < 50 or a[-1] <= 0:
        return None
    upper = a[a > 0.2 * a[-1]]
    best: tuple[int, float] | None = None
    for c in np.unique(np.quantile(upper, np.linspace(0.0, 1.0, 400))):
        if c <= 0:
            continue
        lo = int(np.searchsorted(a, c * (1 - tolerance), side="left"))
        hi = int(np.searchsorted(a, c * (1 + tolerance), side="right"))
        below = lo - int(np.searchsorted(a, c * (1 - 3 * tolerance), side="left"))
        n_in = hi - lo
        if n_in < max(10, min_share * n) or n_in < min_contrast * below or n - hi > max_above * n_in:
            continue
        if best is None or n_in > best[0]:
            best = (n_in, float(c))
    if best is None:
        return None
    c = best[1]
    return float(np.median(a[(a >= c * (1 - tolerance)) & (a <= c * (1 + tolerance))]))


def _runs_one_sample_at_a_time(
    time_s: np.ndarray, saturated: np.ndarray, merge_s: float = 1.0
) -> tuple[tuple[float, float], ...]:
    """Saturated samples joined one by one across gaps of at most ``merge_s``; single ones dropped."""
    out: list[list[float]] = []
    for t in time_s[saturated]:
        if out and t - out[-1][1] <= merge_s:
            out[-1][1] = float(t)
            out[-1][2] += 1
        else:
            out.append([float(t), float(t), 1])
    return tuple((a, b) for a, b, k in out if k >= 2)


def _rate_limited_history(duration_s: float = 130.0) -> tuple[FlightHistory, np.ndarray, np.ndarray]:
    """A surface driven through a rate limiter of LIMIT travel/s: calm tracking (an irregular
    command well inside the limit), with BURSTS of a fast command it cannot follow. Returns the
    history, the time [s] and the limiter's own saturated flag of each sample."""
    t = np.arange(0.0, duration_s, DT)
    rng = np.random.default_rng(1)
    u = 0.12 * np.sin(0.5 * t) + 0.08 * np.sin(1.3 * t + 1.0) + 0.03 * np.sin(2.9 * t + 2.0)
    u += np.convolve(rng.normal(0.0, 0.01, t.size), np.ones(10) / 10, "same")
    for a, b in BURSTS:
        on = (t >= a) & (t < b)
        u[on] += 0.4 * np.sin(6.0 * (t[on] - a))
    y = np.empty_like(u)
    y[0] = u[0]
    flag = np.zeros(t.size, dtype=bool)
    step = LIMIT * DT
    for k in range(1, t.size):
        d = u[k] - y[k - 1]
        flag[k] = abs(d) > step
        y[k] = y[k - 1] + math.copysign(step, d) if flag[k] else u[k]
    pitch = np.radians(0.5) * np.sin(0.7 * t) + rng.normal(0.0, 1e-3, t.size)
    stick = 0.05 * np.sin(0.7 * t + 0.3)
    history = FlightHistory(t, {"pitch": pitch, "stick_pitch": stick, "elevator_cmd": y})
    return history, t, flag


@pytest.fixture(scope="module")
def rate_limited(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[tuple[float, float]]]:
    """The rate-limited session as a tlog, and its saturated intervals (the limiter's flags,
    merged across 1 s as the check merges them)."""
    history, t, flag = _rate_limited_history()
    path = tmp_path_factory.mktemp("sat") / "rate_limited.tlog"
    write_tlog(path, history, rc_every=1)
    ts = t[flag]
    cut = np.flatnonzero(np.diff(ts) > 1.0) + 1
    truth = [
        (float(ts[a]), float(ts[b]))
        for a, b in zip(np.r_[0, cut], np.r_[cut - 1, ts.size - 1], strict=True)
    ]
    return path, truth


def _elevator_windows(path: Path) -> Iterator[Signal]:
    """The elevator command of ``path`` as the watcher keeps it: up to 120 s, every 5 s."""
    s = read_log(path).signals["elevator_cmd"]
    for end in np.arange(10.0, float(s.time_s[-1]) + 5.0, 5.0):
        keep = (s.time_s >= end - 120.0) & (s.time_s <= end)
        yield Signal(s.name, s.time_s[keep], s.values[keep], s.unit, s.source)


def test_the_candidates_are_numpys_quantiles_value_for_value() -> None:
    rng = np.random.default_rng(0)
    q = np.linspace(0.0, 1.0, 400)
    for n in (1, 2, 3, 50, 399, 400, 401, 2999, 6001):
        for values in (rng.normal(size=n), np.round(rng.exponential(size=n) * 8) / 8):
            a = np.sort(values)
            assert np.array_equal(sorted_quantiles(a, q), np.quantile(a, q))


def test_the_plateau_search_is_the_rule_one_candidate_at_a_time(
    rate_limited: tuple[Path, list[tuple[float, float]]],
) -> None:
    """The same limit, bit for bit, on every window the watcher would keep of the sample's and of
    the rate-limited session's elevator command (rates over 1 and over 7-10 sample intervals, as
    the check takes them), and on random rates with and without a planted plateau."""
    compared = found = 0
    for path in (SAMPLE, rate_limited[0]):
        for sig in _elevator_windows(path):
            for lag in (1, 7, 10):
                rates = np.abs(finite_rates(sig, lag=lag)[1])
                want = _plateau_one_candidate_at_a_time(rates)
                assert estimate_rate_limit(rates) == want
                compared += 1
                found += want is not None
    rng = np.random.default_rng(4)
    for k in range(300):
        rates = np.abs(rng.normal(0.0, 1.0, int(rng.integers(20, 3000))))
        if k % 2:
            rates[: rates.size // 5] = 1.5 * (1 + rng.normal(0.0, 0.003, rates.size // 5))
        assert estimate_rate_limit(rates) == _plateau_one_candidate_at_a_time(rates)
    assert compared > 100
    assert found > 20  # windows with a plateau, not only "none found" agreeing


def test_the_intervals_are_the_runs_merged_one_sample_at_a_time(
    rate_limited: tuple[Path, list[tuple[float, float]]],
) -> None:
    compared = 0
    for path in (SAMPLE, rate_limited[0]):
        for sig in _elevator_windows(path):
            report = saturation_report(sig)
            if report.rate_limit_per_s is None:
                assert report.intervals_s == ()
                continue
            assert "quantised" in report.notes[0]  # servo PWM: saturated within one rate step
            t, r = finite_rates(sig)
            threshold = report.rate_limit_per_s * (1 - 0.03) - 1.01 * rate_quantum(sig)
            assert report.intervals_s == _runs_one_sample_at_a_time(t, np.abs(r) >= threshold)
            compared += 1
    assert compared > 20


def test_the_check_finds_the_known_limit_and_intervals(
    rate_limited: tuple[Path, list[tuple[float, float]]],
) -> None:
    path, truth = rate_limited
    report = saturation_report(read_log(path).signals["elevator_cmd"])
    assert report.rate_limit_per_s == pytest.approx(LIMIT, rel=0.01)
    assert len(report.intervals_s) == len(truth) == len(BURSTS)
    for (a, b), (ta, tb) in zip(report.intervals_s, truth, strict=True):
        # rates sit at the midpoints of the samples they join: half a sample from the flags
        assert a == pytest.approx(ta, abs=1.5 * DT)
        assert b == pytest.approx(tb, abs=1.5 * DT)


# ----------------------------------------------------------------------------- live
class _Recording:
    """The watcher's flight-event finder, keeping what it was given and what it found."""

    def __init__(self) -> None:
        self.inner = flight_event_hook("pitch")
        assert self.inner is not None
        self.calls: list[tuple[float, Signal | None, SaturationReport | None]] = []

    def __call__(
        self,
        window: LogRecord,
        now_s: float,
        surface: SaturationReport | None = None,
        episodes: Sequence[Episode] = (),
    ) -> Sequence[Mapping[str, object]]:
        self.calls.append((now_s, window.signals.get("elevator_cmd"), surface))
        assert self.inner is not None
        return self.inner(window, now_s, surface, episodes)


def _watch(path: Path, live: LiveConfig | None = None) -> tuple[list[WatchEvent], _Recording]:
    hook = _Recording()
    link = ReplayLink(path, speed=0)
    events: list[WatchEvent] = []
    options = WatchOptions(live=live or LiveConfig())
    WatchSession(link, options, on_event=events.append, flight_events=hook).run()
    link.close()
    return events, hook


def _surface_events(events: list[WatchEvent]) -> list[WatchEvent]:
    return [
        e
        for e in events
        if e.event == "flight_event"
        and e.data["kind"] == "control_saturation"
        and e.data["evidence"]["source"] == "surface rate limit"  # type: ignore[index]
    ]


def _first_visible_s(sig: Signal, start_s: float, end_s: float, min_s: float) -> float:
    """The first time [s] (on 0.02 s steps) at which the check, on the data received so far (the
    last 120 s of it), holds a saturated interval of at least ``min_s`` overlapping
    [start_s, end_s]: the earliest a live report can know of it."""
    for now in np.arange(start_s, end_s + 10.0, DT):
        keep = (sig.time_s >= now - 120.0) & (sig.time_s <= now)
        r = saturation_report(Signal(sig.name, sig.time_s[keep], sig.values[keep], sig.unit, sig.source))
        if any(b - a >= min_s and a <= end_s and b >= start_s for a, b in r.intervals_s):
            return float(now)
    return math.inf


@pytest.mark.parametrize("which", ["sample", "rate_limited"])
def test_live_saturation_events_come_within_a_second_of_the_check_seeing_them(
    which: str, rate_limited: tuple[Path, list[tuple[float, float]]]
) -> None:
    """The finder gets, every second, the offline check run on the very data it is given; each
    saturated stretch of the offline analysis is reported live once, at most one check period
    (1 s) and one hop (0.5 s) after the check on the data received so far can first see it (the
    first stretch of a session waits for enough of its plateau to show a limit), and, once the
    limit is known, within 2 s of the stretch's start (with the check every 5 s, as before, the
    first stretch of each came 5.5-7.5 s after its start)."""
    path = SAMPLE if which == "sample" else rate_limited[0]
    events, hook = _watch(path)
    assert len(hook.calls) > 100
    assert min(np.diff([c[0] for c in hook.calls])) >= 1.0 - 1e-9
    for _, elevator, surface in hook.calls:
        assert elevator is not None
        if elevator.time_s.size >= 16:  # fewer: too few to differentiate, no check
            assert surface == saturation_report(elevator)  # the reference, on the same data
    rec = read_log(path)
    cmd = rec.signals["elevator_cmd"]
    offline = [
        e
        for e in find_flight_events(rec, surface=saturation_report(cmd)).events
        if e.kind == "control_saturation"
    ]
    live = _surface_events(events)
    assert len(live) == len(offline) == (2 if which == "sample" else len(BURSTS))
    min_s = 0.25  # the finder's shortest stretch (EventsConfig.saturation_min_s)
    latencies = []
    for off, on in zip(offline, live, strict=True):
        assert float(on.data["start_s"]) == pytest.approx(off.start_s, abs=0.05)  # type: ignore[arg-type]
        seen = _first_visible_s(cmd, off.start_s, off.end_s, min_s)
        assert seen <= on.detected_at_s <= seen + 1.5 + 1e-6
        latencies.append(on.detected_at_s - off.start_s)
    assert max(latencies[1:]) <= 2.0, latencies
    if which == "rate_limited":
        assert latencies[0] <= 2.0, latencies  # its first plateau shows within half a second


def test_a_stretch_leaving_the_data_kept_is_not_reported_again() -> None:
    """With 50 s kept, the sample's long stretch (53-73 s) leaves the data kept from 103 s on: the
    finder sees it start later and later (at the edge of what is kept). It is the same event,
    not a new one: each stretch is reported once, when it begins, and keeps its first start."""
    events, _ = _watch(SAMPLE, LiveConfig(summary_window_s=50.0))
    live = _surface_events(events)
    assert len(live) == 2
    for k, e in enumerate(live):
        a, b = float(e.data["start_s"]), float(e.data["end_s"])  # type: ignore[arg-type]
        assert e.detected_at_s - a < 10.0  # reported as it happens, not when it leaves
        for f in live[:k]:
            assert a > float(f.data["end_s"]) or b < float(f.data["start_s"])  # type: ignore[arg-type]
    summary = events[-1].data["flight_events"]
    assert len(summary) == len(live)  # type: ignore[arg-type]
    first = summary[0]  # type: ignore[index]
    assert first["start_s"] == pytest.approx(53.0, abs=0.5)
    assert first["end_s"] == pytest.approx(73.3, abs=0.5)
