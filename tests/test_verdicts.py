"""The verdict, the score and the report say no more than the evidence carries.

- where a kind of flight event was never looked for, the verdict, the events line, the JSON and
  the report say "not examined" and why, never "none";
- an oscillation in a mode where the stick does not command the attitude is not headlined as a
  PIO, not coached in the score, and a loss of control long after it is not joined to it;
- the report's criteria card says when its vehicle fit is indicative, and its pilot card has the
  text's uncertainties.
"""

from __future__ import annotations

import contextlib
import html as html_lib
import io
import json
import math
import re
from pathlib import Path

import pytest

from pio_inspect.cli import main
from pio_inspect.clock import Clock
from pio_inspect.detect import Episode
from pio_inspect.events import EVENT_KINDS, EventsConfig, FlightEvent, FlightEvents
from pio_inspect.events.departure import follow_window_s
from pio_inspect.events.headline import headline
from pio_inspect.hq.identified import identified_criteria
from pio_inspect.score import pio_tendency_score
from pio_inspect.score.subscores import pilot_out_of_loop
from tests.report_corpus import vehicle_fit

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / "shared" / "real_logs"
LOG171 = REAL / "ardupilot-bin" / "log171.bin"
JOY = REAL / "ros2-db3" / "joy_recording"
TALKER = REAL / "mcap" / "talker" / "talker.mcap"


def _episode(start_s: float, end_s: float, mode: str | None, w: float = 1.35) -> Episode:
    return Episode(
        start_s=start_s,
        end_s=end_s,
        frequency_rad_s=w,
        amplitude_deg=9.1,
        phase_deg=-172.0,
        rate_saturated_fraction=math.nan,
        category=None,
        severity="moderate",
        detectors=("scalogram",),
        mode=mode,
    )


def _events(*events: FlightEvent, not_examined: tuple[tuple[str, str], ...] = ()) -> FlightEvents:
    return FlightEvents(
        tuple(events),
        (),
        math.radians(30.0),
        "default",
        None,
        not_examined,  # type: ignore[arg-type]
    )


def _loc(start_s: float) -> FlightEvent:
    return FlightEvent("loss_of_control", start_s, start_s + 5.0, "fail", "control lost", {})


# --- the headline, on inputs whose answer is known by construction -------------------------


def test_a_loss_of_control_within_the_follow_up_is_the_pios_and_beyond_it_is_apart() -> None:
    clock = Clock()
    ep = _episode(100.0, 110.0, "STABILIZE")
    follow = follow_window_s(1.35, EventsConfig())
    assert follow == pytest.approx(2 * 2 * math.pi / 1.35)  # 9.31 s: two cycles, over the 5 s floor
    near = headline([ep], _events(_loc(110.0 + follow - 0.1)), clock).text
    assert near.startswith("PIO at 1.35 rad/s from 100.0 s; control lost at 119.2 s")
    far = headline([ep], _events(_loc(110.0 + follow + 0.1)), clock).text
    assert far.startswith(
        "control lost at 119.4 s, not recovered; earlier and apart from it (9 s before), "
    )
    assert far.endswith("PIO at 1.35 rad/s from 100.0 s")


def test_an_oscillation_in_loiter_is_named_with_the_modes_caveat_not_as_a_pio() -> None:
    clock = Clock()
    loiter = _episode(100.0, 110.0, "LOITER")
    alone = headline([loiter], _events(), clock)
    assert alone.text == (
        "oscillation in LOITER (an autopilot mode: not necessarily pilot-induced): 9.1 deg at "
        "1.35 rad/s from 100.0 s"
    )
    assert alone.level == "warn"
    with_loc = headline([loiter], _events(_loc(227.6)), clock).text
    assert "PIO" not in with_loc
    assert "oscillation in LOITER (an autopilot mode" in with_loc
    # an unknown mode keeps its doubt; a mode where the stick commands the attitude is a PIO
    assert "not known to the tool" in headline([_episode(1, 9, "WEIRD")], _events(), clock).text
    assert headline([_episode(1, 9, "ACRO")], _events(), clock).text.startswith("1 PIO episode")


def test_no_kind_examined_is_never_no_flight_event() -> None:
    clock = Clock()
    every = tuple((k, "no attitude") for k in EVENT_KINDS)
    text = headline(None, _events(not_examined=every), clock).text
    assert text == (
        "PIO not judged (the detection could not run); flight events not examined: the log has "
        "no attitude"
    )
    missing = headline(None, None, clock, events_missing="the analysis window is empty").text
    assert missing.endswith("flight events not examined: the analysis window is empty")
    some = headline([], _events(not_examined=every[2:]), clock).text
    assert some == "no PIO; no flight event found (attitude tracking, log ends in flight not examined)"
    assert headline([], _events(), clock).text == "no PIO and no flight event"


# --- the score ------------------------------------------------------------------------------


def test_the_score_sets_aside_an_episode_where_the_pilot_was_not_in_the_loop() -> None:
    eps = (_episode(10.0, 18.0, "LOITER"), _episode(30.0, 40.0, "STABILIZE"))
    coached, aside = pilot_out_of_loop(eps, "pitch")
    assert [e.mode for e in coached] == ["STABILIZE"]
    assert [e.mode for e in aside] == ["LOITER"]
    only = pio_tendency_score(aside[:0], (0.0, 100.0), set_aside=aside, axis="pitch")
    assert only.value == 100.0  # nothing counted against the pilot
    assert "Easing off" not in only.explanation
    assert only.explanation.startswith(
        "No pilot-induced oscillation counted: 1 oscillation (8 s, in LOITER)"
    )
    assert "in LOITER the pitch stick does not command the attitude" in only.explanation
    both = pio_tendency_score(coached, (0.0, 100.0), set_aside=aside, axis="pitch")
    assert both.evidence["episodes"] == 1
    assert both.evidence["set_aside_episodes"] == 1
    assert both.evidence["time_in_oscillation_s"] == pytest.approx(10.0)


# --- the criteria card ----------------------------------------------------------------------


def test_criteria_on_an_indicative_fit_say_so() -> None:
    # log171's fit: 44.78 s - 11.97 over s^2 + 5.637 s + 63.95, VAF 29%: a zero at +0.267 rad/s
    fit = vehicle_fit((44.78, -11.97), (1.0, 5.637, 63.95), 0.373, vaf=0.29)
    assert fit.indicative
    assert fit.right_half_plane_zeros == pytest.approx((11.97 / 44.78,))
    judged = identified_criteria(fit)
    assert judged.indicative
    assert "explains only 29% of the rate's variance" in judged.caveat
    assert "right half plane (at +0.27 rad/s" in judged.caveat
    good = identified_criteria(vehicle_fit((44.78, 11.97), (1.0, 5.637, 63.95), 0.373, vaf=0.95))
    assert not good.indicative
    assert good.caveat == ""


# --- the command line and the report on real logs ------------------------------------------


def _run(args: list[str]) -> str:
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
        assert main(args) == 0
    return buf.getvalue()


def _words(page: str) -> str:
    body = re.sub(r"<svg.*?</svg>|<script.*?</script>|<style.*?</style>", "", page, flags=re.S)
    return html_lib.unescape(re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", body)))


def _line(text: str, head: str) -> str:
    return next(ln for ln in text.splitlines() if ln.startswith(head))


@pytest.mark.parametrize(
    ("log", "why"),
    [(JOY, "the log lacks the signals they need"), (TALKER, "the analysis window is empty")],
)
def test_text_json_and_report_agree_that_events_were_not_examined(
    tmp_path: Path, log: Path, why: str
) -> None:
    if not log.exists():
        pytest.skip("the shared real logs are not available")
    out, page = tmp_path / "a.json", tmp_path / "a.html"
    text = _run(["analyse", str(log), "--no-whatif", "--json", str(out), "--report", str(page)])
    verdict = _line(text, "verdict")
    assert verdict.endswith(f"flight events not examined: {why}")
    assert "no flight event" not in text
    assert _line(text, "events").startswith("events    not examined: ")
    doc = json.loads(out.read_text(encoding="utf-8"))
    assert doc["flight_events"] == []
    assert [d["kind"] for d in doc["flight_events_not_examined"]] == list(EVENT_KINDS)
    html = page.read_text(encoding="utf-8")
    assert 'id="no-flight-events"' not in html
    assert 'id="flight-events-not-examined"' in html
    assert "No flight event" not in _words(html)


@pytest.fixture(scope="module")
def log171(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, dict[str, object], str]:
    if not LOG171.is_file():
        pytest.skip("the shared real logs are not available")
    d = tmp_path_factory.mktemp("l171")
    out, page = d / "a.json", d / "a.html"
    text = _run(["analyse", str(LOG171), "--no-whatif", "--json", str(out), "--report", str(page)])
    return text, json.loads(out.read_text(encoding="utf-8")), page.read_text(encoding="utf-8")


def test_log171_report_headline_and_criteria(log171: tuple[str, dict[str, object], str]) -> None:
    text, doc, html = log171
    words = _words(html)
    m = re.search(r'id="verdict">(.*?)</p>', html, re.S)
    assert m
    verdict = html_lib.unescape(m.group(1))
    assert verdict.startswith("Loss of control: control lost at 227.6 s (log 239.1 s), not recovered;")
    assert "oscillation in LOITER (an autopilot mode: not necessarily pilot-induced)" in verdict
    assert "PIO at" not in verdict
    assert verdict == f"Loss of control: {_line(text, 'verdict')[len('verdict   ') :]}."  # one verdict
    # the criteria: in the JSON, indicative; the card says so and predicts nothing
    crit = doc["pio_criteria"]
    assert isinstance(crit, dict)
    assert crit["indicative"] is True
    sg = crit["smith_geddes"]
    assert isinstance(sg, dict)
    assert f"phase {sg['phase_deg']:.0f}° at {sg['criterion_frequency_rad_s']:.2f} rad/s" in words
    assert "attitude PIO would be predicted" in words
    assert "attitude PIO predicted" not in words
    assert "Indicative only: computed on a vehicle fit that explains only 29%" in words


def test_log171_score_does_not_coach_on_the_loiter_oscillation(tmp_path: Path) -> None:
    if not LOG171.is_file():
        pytest.skip("the shared real logs are not available")
    out = tmp_path / "s.json"
    args = ["score", str(LOG171), "--pilot", "A", "--db", str(tmp_path / "h.db"), "--json", str(out)]
    text = _run(args)
    assert "Easing off" not in text
    (s,) = json.loads(out.read_text(encoding="utf-8"))["sessions"]
    tendency = s["evidence"]["pio_tendency"]
    assert tendency["evidence"]["episodes"] == 0
    assert tendency["evidence"]["set_aside_episodes"] == 1
    assert tendency["evidence"]["set_aside_modes"] == "LOITER"
    assert "set aside, not counted as yours" in tendency["explanation"]
    assert "1 oscillation in LOITER set aside" in s["pio_rating_reason"]
    assert s["score"] == pytest.approx(20.0)  # still capped by the loss of control


def test_the_pilot_card_carries_the_texts_uncertainties(tmp_path: Path) -> None:
    page = tmp_path / "p.html"
    text = _run(
        ["analyse", str(ROOT / "sample_logs" / "pio_flight.csv"), "--no-whatif", "--report", str(page)]
    )
    m = re.search(r"pilot +Kp (\S+ ± \S+ /rad) .* tau (\S+ ± \S+ s)", _line(text, "pilot"))
    assert m, _line(text, "pilot")
    words = _words(page.read_text(encoding="utf-8"))
    card = words[words.index("Pilot model Fit confidence") :][:800]
    assert f"Kp {m.group(1)}" in card
    assert f"τ (delay) {m.group(2)}" in card
    assert "the fitted response within ±" in card


def test_the_batch_row_carries_the_verdict(tmp_path: Path) -> None:
    if not LOG171.is_file():
        pytest.skip("the shared real logs are not available")
    from pio_inspect.analysis import AnalyseOptions
    from pio_inspect.batch import run_batch

    folder = tmp_path / "in"
    folder.mkdir()
    (folder / "log171.bin").write_bytes(LOG171.read_bytes())
    out = tmp_path / "out"
    run_batch([folder], out, report=False, options=AnalyseOptions(whatif=False))
    (row,) = json.loads((out / "summary.json").read_text(encoding="utf-8"))["logs"]
    text = _run(["analyse", str(LOG171), "--no-whatif"])
    assert row["verdict"] == _line(text, "verdict")[len("verdict   ") :]
    page = html_lib.unescape((out / "index.html").read_text(encoding="utf-8"))
    assert "verdict: control lost at 227.6 s (log 239.1 s), not recovered; earlier and apart" in page
    assert "oscillation in LOITER (an autopilot mode: not necessarily pilot-induced)" in page
