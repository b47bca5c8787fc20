"""Start-up stays cheap, and output paths are checked before any work.

Speed itself is measured in benchmarks/bench_startup.py, never here: these tests check the causes
(which modules a start-up imports, in a fresh interpreter) and the order (a bad output path fails
before the log is read or analysed).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.ndimage import median_filter

import parsers
import pio_inspect
from parsers._tlog_clock import running_median
from pio_inspect.cli import COMMAND_MODULES, main

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_logs" / "pio_flight.csv"
PAPER = ROOT / "docs" / "examples" / "paper_uav.toml"

#: What building the parser must not import (each costs a large part of a second or more).
HEAVY = ("scipy", "control", "numba", "pio_inspect.report", "matplotlib", "pandas")


def _loaded_after(code: str) -> list[str]:
    """The HEAVY modules (and numpy) loaded after ``code`` runs in a fresh interpreter."""
    probe = (
        f"{code}\nimport sys, json\n"
        f"print(json.dumps([m for m in {(*HEAVY, 'numpy')!r} if m in sys.modules]))"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run(
        [sys.executable, "-c", probe], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 0, r.stderr
    loaded: list[str] = json.loads(r.stdout.strip().splitlines()[-1])
    return loaded


@pytest.mark.parametrize(
    "code",
    [
        "import pio_inspect",
        "import parsers",
        "import pio_inspect.cli",
        "import pio_inspect.cli\npio_inspect.cli.build_parser()",
        "from parsers import LogError, ReadOptions",
    ],
)
def test_start_up_imports_nothing_heavy(code: str) -> None:
    loaded = _loaded_after(code)
    assert loaded == [], f"{code!r} imported {loaded}"


def test_help_of_every_command_imports_nothing_heavy() -> None:
    code = (
        "import contextlib, io\nfrom pio_inspect.cli import main, COMMAND_MODULES\n"
        "for name in COMMAND_MODULES:\n"
        "    with contextlib.redirect_stdout(io.StringIO()):\n"
        "        assert main([name, '--help']) == 0\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    assert main(['--version']) == 0"
    )
    assert _loaded_after(code) == []


def test_lazy_names_resolve_and_are_listed() -> None:
    for module in (pio_inspect, parsers):
        for name in module.__all__:
            assert getattr(module, name) is not None, name
            assert name in dir(module)
    with pytest.raises(AttributeError):
        _ = pio_inspect.no_such_name  # type: ignore[attr-defined]
    with pytest.raises(AttributeError):
        _ = parsers.no_such_name  # type: ignore[attr-defined]
    assert pio_inspect.LogRecord is parsers.LogRecord
    assert parsers.read_log.__module__ == "parsers"


def test_running_median_is_scipys_median_filter() -> None:
    rng = np.random.default_rng(7)
    for n in (1, 2, 3, 8, 9, 10, 1001, 600_001):  # 600_001 spans three blocks
        x = rng.normal(size=n) * 1e6
        x[rng.integers(0, n, size=max(1, n // 50))] += 5e7  # outliers, what the median is for
        assert np.array_equal(running_median(x, 9), median_filter(x, size=9, mode="nearest")), n


# --- output paths are checked before the work ------------------------------------------------


def _forbid_work(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make reading a log, analysing and simulating fail loudly: a test then proves the order."""

    def boom(*args: object, **kwargs: object) -> None:
        raise AssertionError("the work started before the output path was checked")

    import pio_inspect.api
    import pio_inspect.config

    # the commands import these inside run(), so the patched ones are what they would call
    monkeypatch.setattr(pio_inspect.api, "analyse", boom)
    monkeypatch.setattr(pio_inspect.api, "read_log", boom)
    monkeypatch.setattr(pio_inspect.config, "load_model_config", boom)


def _one_error_line(err: str, *fragments: str) -> None:
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("pio-inspect: error: ")
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


@pytest.mark.parametrize(
    ("argv", "fragments"),
    [
        (
            ["analyse", str(SAMPLE), "--report", "/nonexistent/dir/r.html"],
            (
                "/nonexistent/dir/r.html: cannot write the report (--report)",
                "the folder /nonexistent/dir does not exist",
            ),
        ),
        (
            ["analyse", str(SAMPLE), "--json", "/nonexistent/dir/a.json"],
            ("cannot write the JSON (--json)", "/nonexistent/dir does not exist"),
        ),
        (["info", str(SAMPLE), "--json", "/nonexistent/i.json"], ("--json", "/nonexistent")),
        (["whatif", str(PAPER), "--csv", "/nonexistent/w.csv"], ("the CSV (--csv)", "/nonexistent")),
        (["hq", str(PAPER), "--json", "/nonexistent/h.json"], ("--json", "/nonexistent")),
        (["optimise", str(PAPER), "--json", "/nonexistent/o.json"], ("--json", "/nonexistent")),
        (
            ["score", str(SAMPLE), "--pilot", "p", "--report", "/nonexistent/s.html"],
            ("--report", "/nonexistent"),
        ),
    ],
)
def test_a_bad_output_path_fails_before_the_work(
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    argv: list[str],
    fragments: tuple[str, ...],
) -> None:
    _forbid_work(monkeypatch)
    assert main(argv) == 1
    cap = capsys.readouterr()
    _one_error_line(cap.err, *fragments)
    assert cap.out == ""


def test_an_output_that_is_a_folder_or_under_a_file_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    _forbid_work(monkeypatch)
    assert main(["analyse", str(SAMPLE), "--report", str(tmp_path)]) == 1
    _one_error_line(capsys.readouterr().err, "it is a folder")
    a_file = tmp_path / "plain.txt"
    a_file.write_text("x", encoding="utf-8")
    assert main(["analyse", str(SAMPLE), "--json", str(a_file / "a.json")]) == 1
    _one_error_line(capsys.readouterr().err, "is not a folder")
    assert main(["batch", str(SAMPLE), "--out", str(a_file / "sub" / "out")]) == 1
    _one_error_line(capsys.readouterr().err, "cannot create the output folder (--out)", "is a file")
    assert main(["batch", str(SAMPLE), "--out", str(a_file)]) == 1
    _one_error_line(capsys.readouterr().err, "(--out): it is a file")
    assert not (a_file.parent / "sub").exists()


def test_an_output_never_overwrites_an_input(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """An output named as the log, the config or the map the command reads (by its path, another
    spelling of it or a symbolic link to it) is refused before any work, and the input is left
    byte for byte as it was; two outputs naming one file are refused too."""
    _forbid_work(monkeypatch)
    log = tmp_path / "flight.tlog"
    log.write_bytes((ROOT / "sample_logs" / "pio_flight.tlog").read_bytes())
    before = log.read_bytes()
    link = tmp_path / "link.tlog"
    link.symlink_to(log)
    config = tmp_path / "paper.toml"
    config.write_bytes(PAPER.read_bytes())
    cases = [
        ["analyse", str(log), "--json", str(log)],
        ["analyse", str(log), "--report", str(link)],
        ["info", str(log), "--json", str(tmp_path / "." / "flight.tlog")],
        ["score", str(log), "--pilot", "p", "--report", str(log)],
        ["batch", str(log), "--out", str(tmp_path / "out"), "--json", str(link)],
        ["watch", "--replay", str(log), "--speed", "0", "--quiet", "--record", str(log)],
        ["watch", "--replay", str(link), "--speed", "0", "--quiet", "--report", str(log)],
        ["whatif", str(config), "--json", str(config)],
        ["optimise", str(config), "--json", str(config)],
        ["hq", str(config), "--json", str(config)],
    ]
    for argv in cases:
        assert main(argv) == 1, argv
        _one_error_line(capsys.readouterr().err, "which this command reads", "choose another path")
    assert log.read_bytes() == before
    assert config.read_bytes() == PAPER.read_bytes()
    twice = str(tmp_path / "out.json")
    assert main(["watch", "--replay", str(log), "--quiet", "--json", twice, "--report", twice]) == 1
    _one_error_line(capsys.readouterr().err, "--json names the same file")


def test_a_good_output_path_still_works(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "info.json"
    assert main(["info", str(SAMPLE), "--json", str(out)]) == 0
    assert json.loads(out.read_text(encoding="utf-8"))["format"] == "csv"
    assert "csv" in capsys.readouterr().out
    assert set(COMMAND_MODULES) >= {"info", "analyse", "batch"}


@pytest.mark.parametrize("sample", ["pio_flight.csv", "pio_flight.bin", "pio_flight.tlog"])
def test_info_loads_numba_only_for_a_format_that_uses_it(sample: str) -> None:
    """A CSV, DataFlash or clean tlog is read without numba's kernels (nor scipy): nothing loads
    unused (a tlog needs the compiled walker only for damaged stretches)."""
    code = (
        "import contextlib, io\nfrom pio_inspect.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        f"    assert main(['info', {str(ROOT / 'sample_logs' / sample)!r}]) == 0"
    )
    loaded = _loaded_after(code)
    assert "numba" not in loaded
    assert "scipy" not in loaded
    assert "pio_inspect.report" not in loaded


def test_simulator_kernels_import_numba_on_first_use() -> None:
    """Importing the simulator's kernels does not import numba; calling one does, and it still runs."""
    assert "numba" not in _loaded_after("import pio_inspect.sim.kernel\nimport pio_inspect.sim")
    loaded = _loaded_after(
        "import numpy as np\nfrom pio_inspect.sim.kernel import rate_limited_actuator\n"
        "y = rate_limited_actuator(np.ones(50), 0.01, 0.05, 1.0)\n"
        "assert abs(y[-1] - 0.49) < 1e-9, y[-1]"  # from rest, the 1 rad/s rate limit binds for 0.49 s
    )
    assert "numba" in loaded


def test_describing_functions_import_numba_on_first_use() -> None:
    """Importing the describing functions does not import numba; a rate-limited one compiles its
    kernel on first use, and the kernel agrees with the vectorised numpy engine beside it."""
    assert "numba" not in _loaded_after("import pio_inspect.freq.describing\nimport pio_inspect.freq")
    loaded = _loaded_after(
        "import numpy as np\nfrom pio_inspect.freq.describing import actuator_df\n"
        "a, w = np.array([0.05, 0.2]), np.array([2.0, 3.0])\n"
        "fast = actuator_df(a, w, 0.05, rate_limit_rad_s=0.3)\n"
        "ref = actuator_df(a, w, 0.05, rate_limit_rad_s=0.3, engine='numpy')\n"
        "assert np.allclose(fast, ref, atol=1e-9), (fast, ref)\n"
        "assert abs(ref[1]) < 0.9 * abs(ref[0]), ref"  # the larger sine is rate limited
    )
    assert "numba" in loaded
