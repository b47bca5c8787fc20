"""The trainer report: ranking, trend chart and explanations, with untrusted names kept inert."""

from __future__ import annotations

import re

from hypothesis import given, settings
from hypothesis import strategies as st

from pio_inspect.score import PilotStanding, rank_pilots, render_trainer_report


def _doc(file: str, score: float | None, rating: int | None) -> dict[str, object]:
    return {
        "file": file,
        "score": score,
        "pio_rating": rating,
        "pio_rating_reason": "reason <b>",
        "subscores": {"tracking": 50.0, "pio_tendency": None},
        "evidence": {"tracking": {"value": 50.0, "explanation": "track </li><script>x</script>"}},
    }


def test_ranking_chart_and_words() -> None:
    rows = [("ann", 80.0, 1), ("bob", 40.0, 5), ("ann", 90.0, 1)]
    standings = rank_pilots(rows)
    docs = {"ann": [_doc("a1.csv", 80.0, 1), _doc("a2.csv", 90.0, 1)], "bob": [_doc("b.csv", 40.0, 5)]}
    page = render_trainer_report(standings, docs)
    assert page.index(">ann<") < page.index(">bob<")  # ranked order
    # ann's chart: two points, the second (90) higher on the page (smaller y) than the first (80)
    ann = page[page.index('id="pilot-p0"') :]
    pts = re.search(r'<polyline points="([^"]*)"', ann)
    assert pts is not None
    (x1, y1), (x2, y2) = (tuple(map(float, p.split(","))) for p in pts.group(1).split())
    assert x2 > x1
    assert y2 < y1
    assert "+10.0" in page  # ann's trend: +10 points per session
    assert "<script" not in page
    assert "&lt;script&gt;" in page


def test_the_ranking_shows_what_it_follows() -> None:
    """Each pilot's own mean beside the compared mean the rank follows and the sessions with a
    loss of control (which rank a pilot last): the page's numbers are the standings' own."""
    standings = (
        PilotStanding("ann", 2, 63.6, 2, None, 2, 2, ("pio_tendency",), 73.3, 1),
        PilotStanding("bob", 1, 55.0, 1, None, 3, 1, ("pio_tendency",), 55.0, 0),
    )
    page = render_trainer_report(standings, {"ann": [], "bob": []})
    row = re.search(r">ann</a></td>(.*?)</tr>", page, re.S)
    assert row is not None
    cells = re.findall(r'<td class="num">([^<]*)</td>', row.group(1))
    assert cells[:4] == ["2", "63.6", "73.3", "1"]  # sessions, own mean, compared, control lost
    assert "own mean" in page
    assert 'follows "compared"' in page


def _page(name: str) -> str:
    standings = (PilotStanding(name, 1, 50.0, 1, None, 2),)
    return render_trainer_report(standings, {name: [_doc(name, float("nan"), None)]})


@settings(max_examples=40, deadline=None)
@given(st.text(min_size=1, max_size=40))
def test_any_pilot_name_stays_text(name: str) -> None:
    page = _page(name)
    # the same markup as with a harmless name: the name added no tag, attribute or comment
    assert page.count("<") == _page("x").count("<")
    assert page.count('"') == _page("x").count('"')
    for ch in ("\u202e", "\u2028", "\x00"):
        assert ch not in page
    assert "n/a" in page  # a NaN score is shown as n/a
