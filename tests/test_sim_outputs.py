"""Simulator outputs read without a mapping file: JSBSim CSV (written by JSBSim itself), FlightGear
CSV logs and X-Plane Data.txt (written the way their sources write them), and the CSV variants a
user will have (``;`` with decimal commas, tabs, a ``time`` column with a stated unit)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from parsers import CorruptLogError, read_log
from parsers.sniff import detect_format

D = math.pi / 180.0

_OUTPUT_XML = """<?xml version="1.0"?>
<output name="{name}" type="{kind}" rate="50">
  <rates> ON </rates>
  <position> ON </position>
  <fcs> ON </fcs>
  <aerosurfaces> ON </aerosurfaces>
  <property> attitude/theta-deg </property>
</output>
"""


def _jsbsim_output(tmp_path: Path, kind: str) -> tuple[Path, list[float], float]:
    """Fly c172p trimmed, then pull the stick (JSBSim elevator command -0.1) for 4 s."""
    jsbsim = pytest.importorskip("jsbsim")
    from pio_inspect.fly.engine import quiet

    out = tmp_path / "jsb.csv"
    xml = tmp_path / "out.xml"
    xml.write_text(_OUTPUT_XML.format(name=out, kind=kind))
    thetas: list[float] = []
    with quiet():
        f = jsbsim.FGFDMExec(None)
        f.set_debug_level(0)
        f.load_model("c172p")
        f.set_output_directive(str(xml))
        f["ic/h-sl-ft"] = 5000
        f["ic/vc-kts"] = 100
        f.run_ic()
        f["propulsion/set-running"] = -1
        f.do_trim(1)
        trim_deg = -float(f["fcs/elevator-pos-deg"])  # pio-inspect's sign
        f["fcs/elevator-cmd-norm"] = -0.1
        for _ in range(480):
            f.run()
            thetas.append(float(f["attitude/theta-rad"]))
        del f
    return out, thetas, trim_deg


@pytest.mark.parametrize("kind", ["CSV", "TABULAR"])
def test_jsbsim_output_written_by_jsbsim_reads_without_a_map(tmp_path: Path, kind: str) -> None:
    path, thetas, trim_deg = _jsbsim_output(tmp_path, kind)
    assert detect_format(path) == "csv"
    rec = read_log(path)
    assert {"pitch", "pitch_rate", "stick_pitch", "elevator", "roll"} <= set(rec.signals)
    assert any("Recognised as JSBSim CSV output" in d.message for d in rec.diagnostics)
    pitch = rec.signals["pitch"]
    # the stick pulled: pio-inspect's stick is +0.1 (nose up), the elevator trailing edge up
    assert np.allclose(rec.signals["stick_pitch"].values[2:], 0.1)
    # c172p maps -1..1 to -28..23 deg; the trimmed sum stays on the positive side: 0.1 of 23 deg
    up = rec.signals["elevator"].values[-1] / D - trim_deg
    assert up == pytest.approx(2.3, abs=0.05)
    # and the aircraft pitches up, by what JSBSim itself computed
    assert pitch.values[-1] > pitch.values[0] + 1 * D
    assert pitch.values[-1] == pytest.approx(thetas[-1], abs=2e-3)
    assert rec.duration_s == pytest.approx(4.0, abs=0.05)


def _flightgear(path: Path, delimiter: str) -> None:
    """As FlightGear's logger writes: ``Time``, then the entries (titled by property path)."""
    props = ["/orientation/pitch-deg", "/orientation/pitch-rate-degps", "/controls/flight/elevator"]
    lines = [delimiter.join(["Time", *props])]
    for k in range(200):
        t = 0.05 * k
        pitch = 2.0 * math.sin(1.5 * t)
        rate = 3.0 * math.cos(1.5 * t)
        elev = -0.2 * math.sin(1.5 * t)  # stick back is negative in FlightGear
        lines.append(delimiter.join(f"{v:.6g}" for v in (t, pitch, rate, elev)))
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("delimiter", [",", "\t"])
def test_flightgear_log_reads_with_units_and_sign(tmp_path: Path, delimiter: str) -> None:
    path = tmp_path / "fg_log.csv"
    _flightgear(path, delimiter)
    rec = read_log(path)
    t = rec.signals["pitch"].time_s
    assert np.allclose(rec.signals["pitch"].values, 2.0 * D * np.sin(1.5 * t), atol=1e-6)
    assert np.allclose(rec.signals["pitch_rate"].values, 3.0 * D * np.cos(1.5 * t), atol=1e-6)
    assert np.allclose(rec.signals["stick_pitch"].values, 0.2 * np.sin(1.5 * t), atol=1e-5)
    assert any("FlightGear CSV log" in d.message for d in rec.diagnostics)


def test_xplane_data_txt_reads(tmp_path: Path) -> None:
    tokens = ["_real,_time", "_totl,_time", "____Q,rad/s", "____P,rad/s", "____R,rad/s"]
    tokens += ["pitch,__deg", "_roll,__deg", "hding,_true", "_elev,stick", "ailrn,stick"]
    rows = ["".join(f"{tok:>14}|" for tok in tokens)]
    for k in range(100):
        t = 100.0 + 0.1 * k
        vals = [t, t, 0.01, -0.02, 0.0, 5.0 + k * 0.01, -1.0, 90.0, 0.25, -0.1]
        rows.append("".join(f"{v:>14.5f}|" for v in vals))
    path = tmp_path / "Data.txt"
    path.write_text("\n".join(rows) + "\n")
    assert detect_format(path) == "csv"
    rec = read_log(path)
    assert rec.signals["pitch"].values[-1] == pytest.approx((5.0 + 0.99) * D)
    assert rec.signals["pitch_rate"].values[0] == pytest.approx(0.01)
    assert rec.signals["roll_rate"].values[0] == pytest.approx(-0.02)
    assert rec.signals["stick_pitch"].values[0] == pytest.approx(0.25)
    assert rec.duration_s == pytest.approx(9.9)
    assert any("X-Plane" in d.message for d in rec.diagnostics)


def _xplane_data_txt(tokens: list[str], rows: list[list[float]]) -> bytes:
    """A Data.txt as X-Plane's "Data Output" writes it to disk: a blank first line; the header's
    tokens each right-aligned in 13 characters and followed by " | "; every row's numbers as
    "%13.5f | "; CRLF line ends. (Checked against public readers of real files, which split the
    lines on "|" and strip the cells, and whose token lists give the names used here, e.g.
    "_elev,stick" for the joystick's pitch ratio and "____Q,deg/s" for X-Plane 12's pitch rate.)"""
    lines = ["", "".join(f"{tok:>13} | " for tok in tokens)]
    lines += ["".join(f"{v:13.5f} | " for v in row) for row in rows]
    return ("\r\n".join(lines) + "\r\n").encode("ascii")


@pytest.mark.parametrize("rate_token", ["____Q,rad/s", "____Q,deg/s"])
def test_xplane_data_txt_in_the_exact_written_format(tmp_path: Path, rate_token: str) -> None:
    tokens = ["_real,_time", "_totl,_time", "missn,_time", "_Vind,_kias", "Vtrue,_ktas"]
    tokens += ["Gload,norml", rate_token, "____P,deg/s" if "deg" in rate_token else "____P,rad/s"]
    tokens += ["pitch,__deg", "_roll,__deg", "hding,_true", "_elev,stick", "ailrn,stick"]
    tokens += ["_elev,_surf", "ailrn,_surf"]
    per_rad = 1.0 if "rad" in rate_token else 180.0 / math.pi
    t = 250.0 + 0.05 * np.arange(400)  # X-Plane's clocks run from when it was started
    w = 1.5
    rows = [
        [
            tk + 3.0,
            tk,
            tk - 200.0,
            110.0,
            118.0,
            1.0,
            per_rad * 0.03 * math.cos(w * tk),
            0.0,
            math.degrees(0.02 * math.sin(w * tk)),
            -1.0,
            90.0,
            0.3 * math.sin(w * tk + 0.4),
            0.0,
            0.25 * math.sin(w * tk + 0.2),
            0.0,
        ]
        for tk in t
    ]
    path = tmp_path / "Data.txt"
    path.write_bytes(_xplane_data_txt(tokens, rows))
    assert detect_format(path) == "csv"
    rec = read_log(path)
    assert rec.duration_s == pytest.approx(0.05 * 399)
    time_s = rec.signals["pitch"].time_s
    assert np.allclose(np.diff(time_s), 0.05, atol=1e-6)
    tt = time_s - time_s[0] + t[0]  # the total time column, from its first row
    assert np.allclose(rec.signals["pitch"].values, 0.02 * np.sin(w * tt), atol=2e-7)
    assert np.allclose(rec.signals["pitch_rate"].values, 0.03 * np.cos(w * tt), atol=1e-5)
    assert np.allclose(rec.signals["stick_pitch"].values, 0.3 * np.sin(w * tt + 0.4), atol=1e-5)
    assert rec.signals["stick_pitch"].unit == "1"
    assert np.allclose(rec.signals["elevator"].values, 0.25 * np.sin(w * tt + 0.2), atol=1e-5)
    assert rec.signals["roll"].values[0] == pytest.approx(math.radians(-1.0))
    # the true airspeed (Vtrue,_ktas) before the indicated one (_Vind,_kias), in m/s
    assert rec.signals["airspeed"].values[0] == pytest.approx(118.0 * 1852.0 / 3600.0)
    assert any("X-Plane" in d.message for d in rec.diagnostics)
    assert not rec.damaged


def test_semicolon_with_decimal_commas(tmp_path: Path) -> None:
    path = tmp_path / "eu.csv"
    path.write_text("time_s;pitch_deg;stick_pitch\n0,0;1,5;0,25\n0,1;2,5;-0,5\n0,2;3,0;0\n")
    rec = read_log(path)
    assert np.allclose(rec.signals["pitch"].values, np.array([1.5, 2.5, 3.0]) * D)
    assert np.allclose(rec.signals["stick_pitch"].values, [0.25, -0.5, 0.0])
    assert rec.duration_s == pytest.approx(0.2)


@pytest.mark.parametrize(
    ("name", "factor"), [("time (s)", 1.0), ("Time [ms]", 1e-3), ("time_sec", 1.0), ("time (us)", 1e-6)]
)
def test_time_column_with_a_stated_unit(tmp_path: Path, name: str, factor: float) -> None:
    path = tmp_path / "t.csv"
    path.write_text(f"{name},pitch_deg\n0,1\n100,2\n200,3\n")
    rec = read_log(path)
    assert rec.duration_s == pytest.approx(200 * factor)


def test_time_without_a_unit_is_refused_saying_what_is_expected(tmp_path: Path) -> None:
    path = tmp_path / "t.csv"
    path.write_text("time,pitch_deg\n0,1\n1,2\n")
    with pytest.raises(CorruptLogError, match=r"'time' does not state its unit; name it time_s"):
        read_log(path)
