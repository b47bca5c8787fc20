"""The Python API: docs/python-api.md's example runs as written, and agrees with the CLI.

The example's code blocks are executed in order in one namespace; each ``# ...`` comment block after
a ``print`` states the output, and the test checks it appears. The CLI's ``analyse --json`` on the
same log must be byte for byte the example's ``json_text(result.to_dict())``. ``to_pandas`` is
checked against the record's own arrays and against a record whose values are known exactly.
"""

from __future__ import annotations

import contextlib
import io
import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pio_inspect
from parsers import LogRecord, Signal
from parsers.record import column_name
from pio_inspect.cli import main
from pio_inspect.errors import PioInspectError

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "python-api.md"


def _blocks(markdown: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", markdown, flags=re.DOTALL)


def _stated_outputs(block: str) -> list[str]:
    """The lines a block says it prints: comment lines (``# text``) that follow code."""
    return [line[2:] for line in block.splitlines() if line.startswith("# ")]


@pytest.fixture(scope="module")
def example(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Any], str, Path]:
    """The namespace and standard output of the page's code, run in a folder holding sample_logs."""
    work = tmp_path_factory.mktemp("api_example")
    (work / "sample_logs").symlink_to(ROOT / "sample_logs")
    ns: dict[str, Any] = {"__name__": "python_api_example"}
    out = io.StringIO()
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(work)
        with contextlib.redirect_stdout(out):
            for block in _blocks(DOC.read_text(encoding="utf-8")):
                exec(compile(block, str(DOC), "exec"), ns)
    return ns, out.getvalue(), work


def test_the_page_has_the_worked_example() -> None:
    blocks = _blocks(DOC.read_text(encoding="utf-8"))
    assert len(blocks) >= 5
    code = "\n".join(blocks)
    for call in ("read_log(", "to_pandas(", "analyse(", "to_dict()", "write_report("):
        assert call in code


def test_every_stated_output_is_printed(example: tuple[dict[str, Any], str, Path]) -> None:
    _, printed, _ = example
    lines = printed.splitlines()
    for block in _blocks(DOC.read_text(encoding="utf-8")):
        for expected in _stated_outputs(block):
            assert expected in lines, f"the page says {expected!r}; the code printed:\n{printed}"


def test_the_example_agrees_with_the_cli(
    example: tuple[dict[str, Any], str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    ns, _, work = example
    result = ns["result"]
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(work)
        status = main(["analyse", "sample_logs/pio_flight.csv", "--json", "cli.json"])
    assert status == 0
    summary = capsys.readouterr().out
    cli_text = (work / "cli.json").read_text(encoding="utf-8")
    assert cli_text == ns["text"]  # one serialisation of one document
    doc = json.loads(cli_text)
    assert doc == pio_inspect.to_jsonable(result.to_dict())
    # the numbers the page states are those the command line prints
    assert len(doc["episodes"]) == len(result.episodes) == 2
    assert f"PIO       {len(result.episodes)} episode(s)" in summary
    assert [round(e["start_s"], 1) for e in doc["episodes"]] == [49.2, 82.2]
    assert "Kp 1.43" in summary
    assert "suppression ratio 1.09" in summary
    report = work / "pio_flight_report.html"
    assert report.stat().st_size > 10_000
    assert "<html" in report.read_text(encoding="utf-8")[:500].lower()


def test_the_windowed_call_kept_its_options(example: tuple[dict[str, Any], str, Path]) -> None:
    quick = example[0]["quick"]
    assert quick.window_s == (40.0, 100.0)
    assert quick.whatif is None
    assert all(e.start_s >= 40.0 and e.end_s <= 100.0 for e in quick.episodes)


def test_to_pandas_columns_are_the_records_arrays() -> None:
    record = pio_inspect.read_log(ROOT / "sample_logs" / "pio_flight.tlog")
    frames = record.to_pandas()
    # ATTITUDE at 50 Hz is one group, named after it; this sample logs RC_CHANNELS and
    # SERVO_OUTPUT_RAW at the same instants, so they share one group, named by its rate
    assert {"ATTITUDE", "25 Hz"} <= set(frames)  # (and a group per other stream the reader gives)
    att = frames["ATTITUDE"]
    assert list(att.columns) == ["pitch_rad", "roll_rad", "pitch_rate_rad_s", "roll_rate_rad_s"]
    assert set(frames["25 Hz"].columns) == {
        "stick_pitch_norm",
        "stick_roll_norm",
        "elevator_cmd_norm",
        "aileron_cmd_norm",
    }
    seen = set()
    for df in frames.values():
        assert df.index.name == "time_s"
        for col in df.columns:
            name = next(n for n, s in record.signals.items() if column_name(n, s.unit) == col)
            sig = record.signals[name]
            assert np.array_equal(df.index.to_numpy(), sig.time_s)
            assert np.array_equal(df[col].to_numpy(), sig.values)
            assert df.attrs["units"][col] == sig.unit
            assert df.attrs["sources"][col] == sig.source
            seen.add(name)
    assert seen == set(record.signals)
    assert att.shape == (record.signals["pitch"].samples, 4)


def test_column_names_carry_the_units() -> None:
    assert column_name("pitch", "rad") == "pitch_rad"
    assert column_name("pitch_rate", "rad/s") == "pitch_rate_rad_s"
    assert column_name("stick_pitch", "1") == "stick_pitch_norm"
    assert column_name("raw:PIDP.Tar", "") == "raw:PIDP.Tar"
    assert column_name("raw:VFR_HUD.airspeed", "m/s") == "raw:VFR_HUD.airspeed_m_s"


def _known_record() -> LogRecord:
    """pitch = 0.01 t rad at 10 Hz with a dropout 3-6 s; stick = 0.1 at 5 Hz from 1 s."""
    t = np.round(np.concatenate([np.arange(0, 31), np.arange(60, 101)]) * 0.1, 9)
    ts = np.round(np.arange(5, 41) * 0.2, 9)
    signals = {
        "pitch": Signal("pitch", t, 0.01 * t, "rad", "ATT.Pitch"),
        "stick_pitch": Signal("stick_pitch", ts, np.full(ts.size, 0.1), "1", "RCIN.C2"),
    }
    return LogRecord("known.csv", "csv", signals, duration_s=10.0)


def test_resampling_is_exact_on_a_line_and_never_bridges_a_gap() -> None:
    record = _known_record()
    groups = record.rate_groups()
    assert {k: [s.name for s in v] for k, v in groups.items()} == {
        "ATT": ["pitch"],
        "RCIN": ["stick_pitch"],
    }
    df = record.to_pandas(rate_hz=4.0)
    grid = df.index.to_numpy()
    assert grid[0] == 0.0
    assert grid[-1] == 10.0
    assert np.allclose(np.diff(grid), 0.25)
    pitch = df["pitch_rad"].to_numpy()
    in_gap = (grid > 3.0) & (grid < 6.0)
    assert np.isnan(pitch[in_gap]).all()
    assert np.allclose(pitch[~in_gap], 0.01 * grid[~in_gap], rtol=0, atol=1e-15)
    stick = df["stick_pitch_norm"].to_numpy()
    outside = (grid < 1.0) | (grid > 8.0)
    assert np.isnan(stick[outside]).all()
    assert np.allclose(stick[~outside], 0.1)
    # a wider allowed gap bridges the dropout, linearly
    bridged = record.to_pandas(rate_hz=4.0, max_gap_s=5.0)["pitch_rad"].to_numpy()
    assert np.allclose(bridged, 0.01 * grid)


def test_to_pandas_refuses_what_it_cannot_do() -> None:
    record = _known_record()
    with pytest.raises(ValueError, match="rate_hz"):
        record.to_pandas(rate_hz=0.0)
    with pytest.raises(ValueError, match="max_gap_s"):
        record.to_pandas(rate_hz=1.0, max_gap_s=-1.0)
    with pytest.raises(KeyError, match="roll"):
        record.to_pandas(signals=["roll"])
    t = np.array([0.0, 0.1, 1.0e6])  # a clock jump: a grid over it would be huge
    jumped = LogRecord("j.csv", "csv", {"pitch": Signal("pitch", t, t * 0, "rad", "p")})
    with pytest.raises(ValueError, match="more than ten times"):
        jumped.to_pandas(rate_hz=50.0)


def test_analyse_refuses_an_empty_window_and_unknown_options() -> None:
    record = _known_record()
    with pytest.raises(PioInspectError, match="holds no samples"):
        pio_inspect.analyse(record, start_s=50.0, end_s=60.0)
    with pytest.raises(TypeError):
        pio_inspect.analyse(record, no_such_option=1)


def test_read_log_takes_a_map_file_or_a_loaded_map(tmp_path: Path) -> None:
    log = tmp_path / "renamed.csv"
    log.write_text("time_s,theta\n0,1\n1,2\n2,-3\n", encoding="utf-8")
    toml = tmp_path / "map.toml"
    toml.write_text('[signals.pitch]\nsource = "theta"\nunit = "deg"\n', encoding="utf-8")
    from parsers import load_channel_map

    for mapping in (str(toml), toml, load_channel_map(toml)):
        rec = pio_inspect.read_log(log, mapping=mapping)
        np.testing.assert_allclose(rec.signals["pitch"].values, np.radians([1.0, 2.0, -3.0]))
        assert rec.signals["pitch"].source == "theta"
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,pitch_deg\n0,1\n1,x\n2,3\n", encoding="utf-8")
    assert pio_inspect.read_log(bad).damaged
    with pytest.raises(pio_inspect.LogError, match="line 3"):
        pio_inspect.read_log(bad, strict=True)
