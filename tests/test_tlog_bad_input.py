"""Bad tlog input (bad-inputs.md): one line and exit 1, or a record with the damage counted."""

from __future__ import annotations

import json
import os
import socket
import stat
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from tlog_helpers import START_UNIX_S, entry, history, write

from parsers import CorruptLogError, read_log
from parsers._mavlink_dialect import dialect
from parsers.writers.tlog import entry_offsets, flip_bit, insert_bytes
from pio_inspect.cli import main


@pytest.fixture(autouse=True)
def no_sockets(monkeypatch: pytest.MonkeyPatch) -> None:
    """Any attempt to open a network connection fails the test."""

    def refuse(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("a socket was opened")

    monkeypatch.setattr(socket.socket, "connect", refuse)
    monkeypatch.setattr(socket.socket, "bind", refuse)


@pytest.fixture(scope="module")
def good(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    return write(tmp_path_factory.mktemp("tlog") / "good.tlog", history(duration_s=4.0)).read_bytes()


def info(path: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, dict[str, Any] | None, str]:
    """Run ``info --json -``; return the exit code, the JSON document (or None) and stderr."""
    code = main(["info", str(path), "--json", "-"])
    out, err = capsys.readouterr()
    return code, (json.loads(out) if out else None), err


def one_line_error(err: str, path: Path) -> None:
    assert err.count("\n") == 1
    assert err.startswith(f"pio-inspect: error: {path}")
    assert "Traceback" not in err


def kinds(doc: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return {d["kind"]: d for d in doc["diagnostics"] if d["damage"]}


def test_missing_directory_empty(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    empty = tmp_path / "empty.tlog"
    empty.write_bytes(b"")
    for path in (tmp_path / "absent.tlog", tmp_path, empty):
        code, doc, err = info(path, capsys)
        assert code == 1
        assert doc is None
        one_line_error(err, path)


def test_noise_with_a_tlog_name(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    noise = tmp_path / "noise.tlog"
    noise.write_bytes(np.random.default_rng(3).integers(0, 256, 20_000, dtype=np.uint8).tobytes())
    code, _, err = info(noise, capsys)
    assert code == 1
    one_line_error(err, noise)


def test_phantom_frames_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # Timestamps and chained MAVLink 2 headers of an id the dialect does not know (209): pymavlink
    # reports such noise as UNKNOWN_209 messages; nothing can be checked, nothing is analysed.
    rng = np.random.default_rng(4)
    data = b""
    for k in range(6):
        payload = rng.integers(0, 256, 20, dtype=np.uint8).tobytes()
        frame = bytes([0xFD, 20, 0, 0, k, 1, 1, 209, 0, 0]) + payload + b"\x00\x00"
        data += struct.pack(">Q", int(START_UNIX_S * 1e6) + k * 1000) + frame
    path = tmp_path / "phantom.tlog"
    path.write_bytes(data)
    with pytest.raises(CorruptLogError, match="no MAVLink frame with a valid checksum"):
        read_log(path)
    code, _, err = info(path, capsys)
    assert code == 1
    one_line_error(err, path)


@pytest.mark.parametrize("fraction", [0.13, 0.5, 0.77, 0.999])
def test_truncation_keeps_the_prefix(
    good: bytes, tmp_path: Path, capsys: pytest.CaptureFixture[str], fraction: float
) -> None:
    offs = entry_offsets(good)
    cut = int(len(good) * fraction)
    if cut in offs:
        cut += 3
    last_whole = max(o for o in offs if o < cut)
    path = tmp_path / "cut.tlog"
    path.write_bytes(good[:cut])
    code, doc, err = info(path, capsys)
    assert code == 3
    assert doc is not None
    trunc = kinds(doc)["truncated"]
    assert trunc["offset"] == last_whole
    assert trunc["count"] == cut - last_whole
    full = read_log(write(tmp_path / "full.tlog", history(duration_s=4.0)))
    kept = sum(1 for o in offs if o < last_whole and good[o + 8 + 7] == 30)  # ATTITUDE entries
    assert doc["signals"]["pitch"]["samples"] == kept
    assert kept <= full.signals["pitch"].samples
    assert "truncated" in err


def test_cut_at_an_entry_boundary_is_clean(
    good: bytes, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    offs = entry_offsets(good)
    path = tmp_path / "cut.tlog"
    path.write_bytes(good[: offs[len(offs) // 2]])
    code, doc, _ = info(path, capsys)
    assert code == 0
    assert doc is not None
    assert not doc["damaged"]


@pytest.mark.parametrize("junk", [b"\x00" * 333, bytes(range(40, 120)) * 3])
def test_garbage_runs_are_skipped_and_counted(
    good: bytes, tmp_path: Path, capsys: pytest.CaptureFixture[str], junk: bytes
) -> None:
    offs = entry_offsets(good)
    at = offs[len(offs) // 3]
    path = tmp_path / "junk.tlog"
    path.write_bytes(insert_bytes(good, at, junk))
    code, doc, _ = info(path, capsys)
    assert code == 3
    assert doc is not None
    skipped = kinds(doc)["skipped-bytes"]
    assert skipped["count"] == len(junk)
    assert skipped["offset"] == at
    ref = read_log(write(tmp_path / "ref.tlog", history(duration_s=4.0)))
    assert doc["signals"]["pitch"]["samples"] == ref.signals["pitch"].samples


def test_bit_flip_fails_one_crc(good: bytes, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    offs = entry_offsets(good)
    k = next(i for i in range(len(offs) // 2, len(offs)) if good[offs[i] + 15] == 30)  # an ATTITUDE
    path = tmp_path / "flip.tlog"
    path.write_bytes(flip_bit(good, offs[k] + 8 + 10 + 5, 3))  # inside its payload
    code, doc, _ = info(path, capsys)
    assert code == 3
    assert doc is not None
    bad = kinds(doc)["bad-frames"]
    assert (bad["count"], bad["offset"]) == (1, offs[k])
    ref = read_log(write(tmp_path / "ref.tlog", history(duration_s=4.0)))
    assert doc["signals"]["pitch"]["samples"] == ref.signals["pitch"].samples - 1


def test_one_frame_tlog_is_a_record(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    mav = dialect()
    path = tmp_path / "one.tlog"
    path.write_bytes(entry(int(START_UNIX_S * 1e6), mav.MAVLink_heartbeat_message(1, 3, 1, 0, 4, 3)))
    code, doc, _ = info(path, capsys)
    assert code == 0
    assert doc is not None
    # the heartbeat's armed flag is the only signal (docs/readers.md); no attitude or stick
    assert set(doc["signals"]) == {"armed"}
    assert doc["signals"]["armed"]["samples"] == 1
    assert any(d["kind"] == "no-signal" for d in doc["diagnostics"])
    assert doc["message_counts"] == {"HEARTBEAT": 1}


@pytest.mark.parametrize("name", ["tcp:127.0.0.1:1", "udpout:127.0.0.1:14550", "udp:0.0.0.0:14550"])
def test_connection_strings_are_plain_file_names(
    good: bytes,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    name: str,
) -> None:
    monkeypatch.chdir(tmp_path)
    Path(name).write_bytes(good)
    code = main(["info", name, "--json", "-"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 0
    assert doc["format"] == "mavlink-tlog"
    assert doc["signals"]["pitch"]["samples"] > 0


def test_connection_string_that_is_no_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    code, _, err = info(Path("tcp:127.0.0.1:1"), capsys)
    assert code == 1
    assert "no such file" in err


def test_executable_and_bin_paths_are_never_run(
    good: bytes, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    marker = tmp_path / "ran"
    script = tmp_path / "bin" / "evil.tlog"
    script.parent.mkdir()
    script.write_text(f"#!/bin/sh\ntouch {marker}\n")
    script.chmod(script.stat().st_mode | stat.S_IXUSR)
    code, _, err = info(script, capsys)
    assert code == 1
    one_line_error(err, script)
    assert not marker.exists()
    exe = tmp_path / "bin" / "flight.elf"
    exe.write_bytes(good)
    exe.chmod(exe.stat().st_mode | stat.S_IXUSR)
    code, doc, _ = info(exe, capsys)
    assert code == 0
    assert doc is not None
    assert doc["format"] == "mavlink-tlog"
    assert os.access(exe, os.X_OK)


def test_json_stdout_holds_only_the_document(
    good: bytes, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "f.tlog"
    path.write_bytes(good[:-5])
    code, doc, err = info(path, capsys)
    assert code == 3
    assert doc is not None
    assert doc["damaged"]
    assert "damaged" in err


def test_strict_turns_damage_into_failure(
    good: bytes, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "cut.tlog"
    path.write_bytes(good[:-5])
    assert main(["info", str(path), "--strict"]) == 1
    one_line_error(capsys.readouterr().err, path)
