"""One wording for the text and the report (issue 17, 'smaller things'): an unknown category, Kp's unit."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pandas as pd
import pytest

from pio_inspect.cli import main

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def no_surface(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The sample flight without its surface columns: the rate saturation, so the category, is unknown."""
    rows = pd.read_csv(ROOT / "sample_logs" / "pio_flight.csv")
    path = tmp_path_factory.mktemp("wording") / "no_surface.csv"
    rows.drop(columns=["elevator_cmd", "elevator"]).to_csv(path, index=False)
    return path


def test_unknown_category_reads_the_same_in_text_report_and_json(
    no_surface: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    report = tmp_path / "r.html"
    js = tmp_path / "r.json"
    rc = main(["analyse", str(no_surface), "--no-whatif", "--report", str(report), "--json", str(js)])
    assert rc in (0, 4)  # 4: a PIO was found
    text = capsys.readouterr().out
    episodes = json.loads(js.read_text(encoding="utf-8"))["episodes"]
    assert episodes
    assert all(e["category"] is None for e in episodes)
    assert text.count("category unknown") == len(episodes)
    assert "category ?" not in text
    html = report.read_text(encoding="utf-8")
    table = html[html.index("<th>category</th>") :]
    table = table[: table.index("</table>")]
    assert table.count("<td>unknown</td>") == len(episodes)


def test_kp_carries_its_unit_in_the_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    report = tmp_path / "r.html"
    js = tmp_path / "r.json"
    log = ROOT / "sample_logs" / "pio_flight.csv"
    main(["analyse", str(log), "--no-whatif", "--report", str(report), "--json", str(js)])
    text = capsys.readouterr().out
    pilot = json.loads(js.read_text(encoding="utf-8"))["pilot_model"]
    assert pilot["kp_unit"] == "1/rad"  # the sample's stick is normalised
    html = report.read_text(encoding="utf-8")
    cell = re.search(r"<th>Kp</th><td class=\"n\">([^<]+)</td>", html)
    assert cell is not None
    # the value, its one-sigma uncertainty as the text gives it, and the unit
    assert cell.group(1) == f"{pilot['kp']:.3g} ± {pilot['std']['kp']:.2g} /rad"
    assert f"Kp {pilot['kp']:.3g} ± " in text
    assert " /rad  TL" in text
    paper = re.search(r"<th>Kp in the paper&#39;s units</th><td class=\"n\">([0-9.]+) deg/deg", html)
    assert paper is not None
    assert float(paper.group(1)) == pytest.approx(pilot["kp_deg_per_deg"], rel=1e-2)
    assert "Kp [/rad]" in html  # the window chart's axis


def test_a_settled_replay_reads_no_amplitude_not_round_off() -> None:
    """A corrector whose replay settled (1e-13 deg of round-off) is written under the floor the
    simulation verdict uses, not as '7.7e-13 deg 0.85 rad/s'."""
    from types import SimpleNamespace

    from pio_inspect.commands._pio_summary import corrector_lines

    run = SimpleNamespace(
        name="command_gain",
        diverged=False,
        pio=False,
        amplitude_deg=7.7e-13,
        frequency_rad_s=0.85,
        suppression_ratio=0.0,
        tracking_error_ratio=1.1,
        compensator=SimpleNamespace(label="stick gain x0.3"),
        note="",
    )
    line = corrector_lines(SimpleNamespace(runs=[run], best="command_gain", best_reason="r"))[1]
    assert "<0.001 deg" in line
    assert "e-13" not in line
    assert "0.85" not in line
