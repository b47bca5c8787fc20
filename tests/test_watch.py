"""pio-inspect watch: connections, framing, the live detector against the offline one, bad links.

The reference for every detection here is the offline analysis of the same frames
(:func:`pio_inspect.detect.detect_in_record` on the file), and the shipped sample's simulated truth
(a PIO between about 50 and 90 s, none in the calm session). Only loopback addresses are used;
every socket read has a timeout and every test a bound.
"""

from __future__ import annotations

import json
import os
import socket
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from deadline_helpers import deadline

from parsers import read_log
from parsers._mavlink_dialect import dialect
from parsers._mavlink_fast import x25_crc
from parsers.writers import FlightHistory
from parsers.writers.tlog import write_tlog
from pio_inspect.detect import detect_in_record
from pio_inspect.watch import (
    Connection,
    FrameSplitter,
    ReplayLink,
    WatchError,
    WatchEvent,
    WatchOptions,
    WatchSession,
    open_link,
    parse_connection,
    tlog_entries,
    x25,
)
from pio_inspect.watch.view import TerminalView, sparkline

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_logs" / "pio_flight.tlog"
CALM = ROOT / "sample_logs" / "calm_flight.csv"
TEST_TIMEOUT_S = 240


@pytest.fixture(autouse=True)
def _time_limit() -> Iterator[None]:
    """Every test here is bounded: SIGALRM fails it after TEST_TIMEOUT_S."""
    with deadline(TEST_TIMEOUT_S):
        yield


class ListLink:
    """A link that hands out prepared datagrams, then reports the end (for in-process tests)."""

    datagram = True

    def __init__(self, datagrams: list[bytes]) -> None:
        self.connection = Connection("udpin", host="test", port=1)
        self._items = iter(datagrams)
        self.finished = False
        self.sent: list[bytes] = []

    def read(self, timeout_s: float) -> bytes:
        try:
            return next(self._items)
        except StopIteration:
            self.finished = True
            return b""

    def write(self, data: bytes) -> None:
        self.sent.append(data)

    def close(self) -> None:
        pass


def _frames(path: Path) -> list[bytes]:
    return [frame for _, frame in tlog_entries(path)]


def _run(datagrams: list[bytes], **options: object) -> tuple[list[dict[str, object]], WatchSession]:
    events: list[dict[str, object]] = []
    link = ListLink(datagrams)
    session = WatchSession(link, WatchOptions(**options), on_event=lambda e: events.append(e.to_dict()))  # type: ignore[arg-type]
    session.run()
    return events, session


def _offline(path: Path) -> list[tuple[float, float, float]]:
    return [(e.start_s, e.end_s, e.frequency_rad_s) for e in detect_in_record(read_log(path)).episodes]


def _by_kind(events: list[dict[str, object]], kind: str) -> list[dict[str, object]]:
    return [e for e in events if e["event"] == kind]


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _assert_consistent(
    events: list[dict[str, object]], offline: list[tuple[float, float, float]]
) -> None:
    """The live episodes are the offline ones: same count, same bounds, warned no earlier."""
    ends = _by_kind(events, "pio_end")
    onsets = _by_kind(events, "pio_onset")
    assert len(ends) == len(onsets) == len(offline), (ends, offline)
    for onset, end, (a, b, w) in zip(onsets, ends, offline, strict=True):
        assert float(end["start_s"]) == pytest.approx(a, abs=0.5)  # type: ignore[arg-type]
        assert float(end["end_s"]) == pytest.approx(b, abs=0.5)  # type: ignore[arg-type]
        assert float(end["frequency_rad_s"]) == pytest.approx(w, rel=0.03)  # type: ignore[arg-type]
        # no clairvoyance: the warning comes after the offline start, and within 4 cycles of it
        at = float(onset["detected_at_s"])  # type: ignore[arg-type]
        assert a <= at <= a + 4 * 2 * np.pi / w
        assert float(onset["start_s"]) >= a - 0.5  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- connections
@pytest.mark.parametrize(
    ("text", "want"),
    [
        ("udpin:0.0.0.0:14550", Connection("udpin", host="0.0.0.0", port=14550)),
        ("udpout:127.0.0.1:14551", Connection("udpout", host="127.0.0.1", port=14551)),
        ("tcp:localhost:5760", Connection("tcp", host="localhost", port=5760)),
        ("tcp:[::1]:5760", Connection("tcp", host="::1", port=5760)),
        ("serial:/dev/ttyUSB0:57600", Connection("serial", device="/dev/ttyUSB0", baud=57600)),
    ],
)
def test_connection_strings(text: str, want: Connection) -> None:
    assert parse_connection(text) == want


@pytest.mark.parametrize(
    "text",
    [
        "/etc/passwd",
        "sample_logs/pio_flight.tlog",
        "udp:1.2.3.4:1",
        "udpin:0.0.0.0:0",
        "tcp:host:99999",
        "tcp:host:http",
        "udpin::14550",
        "serial:/dev/ttyS0",
        "echo hi|sh",
        "",
    ],
)
def test_a_connection_string_is_never_a_file_or_a_program(text: str) -> None:
    with pytest.raises(WatchError) as err:
        parse_connection(text)
    assert "\n" not in str(err.value)


def test_port_in_use_is_one_clear_error() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as holder:
        holder.bind(("127.0.0.1", 0))
        port = holder.getsockname()[1]
        with pytest.raises(WatchError, match=f"port {port} is already in use"):
            open_link(parse_connection(f"udpin:127.0.0.1:{port}"))
        cli = subprocess.run(
            [sys.executable, "-m", "pio_inspect.cli", "watch", f"udpin:127.0.0.1:{port}"],
            capture_output=True,
            text=True,
            timeout=60,
            cwd=ROOT,
            env={**os.environ, "PYTHONPATH": str(ROOT)},
        )
    assert cli.returncode == 1
    assert cli.stderr.count("\n") == 1
    assert cli.stderr.startswith("pio-inspect: error: udpin:127.0.0.1:")


def test_missing_serial_device_is_one_clear_error() -> None:
    with pytest.raises(WatchError, match="/dev/pio-inspect-no-such-device"):
        open_link(parse_connection("serial:/dev/pio-inspect-no-such-device:57600"))


def test_refused_tcp_is_one_clear_error() -> None:
    port = _free_port()
    with pytest.raises(WatchError, match="cannot connect"):
        open_link(parse_connection(f"tcp:127.0.0.1:{port}"))


# ----------------------------------------------------------------------------- framing
def test_checksum_equals_the_file_readers() -> None:
    rng = np.random.default_rng(5)
    for n in (0, 1, 7, 31, 255):
        data = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
        for extra in (-1, 0, 50, 255):
            assert x25(data, extra) == x25_crc(data, extra)


def test_frames_survive_garbage_split_reads_and_bad_checksums() -> None:
    frames = _frames(SAMPLE)[:200]
    junk = bytes(range(256)) * 2  # holds both start markers
    bad = bytearray(frames[10])
    bad[-3] ^= 0xFF  # payload byte: checksum no longer matches
    stream = b"".join(frames[:10]) + junk + bytes(bad) + b"".join(frames[11:])
    sp = FrameSplitter()
    got = []
    for i in range(0, len(stream), 37):  # a byte stream in arbitrary pieces
        got += sp.feed(stream[i : i + 37])
    assert [f.raw for f in got] == frames[:10] + frames[11:]
    assert sp.counts.frames == 199
    assert sp.counts.bad_checksum >= 1
    assert sp.counts.garbage_bytes >= len(junk)


def test_a_frame_cut_off_at_a_datagram_end_is_dropped_and_counted() -> None:
    frames = _frames(SAMPLE)[:3]
    sp = FrameSplitter()
    got = sp.feed(frames[0] + frames[1][:-5], datagram=True) + sp.feed(frames[2], datagram=True)
    assert [f.raw for f in got] == [frames[0], frames[2]]
    assert sp.counts.truncated == 1


# ----------------------------------------------------------------------------- live vs offline
@pytest.fixture(scope="module")
def sample_events() -> list[dict[str, object]]:
    events, _ = _run(_frames(SAMPLE))
    return events


def test_replayed_sample_gives_the_offline_episodes(sample_events: list[dict[str, object]]) -> None:
    offline = _offline(SAMPLE)
    assert len(offline) == 2
    assert 45 < offline[0][0] < 55
    _assert_consistent(sample_events, offline)
    kinds = [e["event"] for e in sample_events]
    assert kinds[0] == "link"
    assert kinds[-1] == "summary"
    summary = sample_events[-1]
    assert summary["pio"] is True
    assert summary["system_id"] == 1
    assert summary["time_origin_s"] == 10.0


def test_updates_at_most_once_a_second(sample_events: list[dict[str, object]]) -> None:
    for n in (1, 2):
        times = [
            float(e["detected_at_s"]) for e in _by_kind(sample_events, "pio_update") if e["episode"] == n
        ]  # type: ignore[arg-type]
        assert times
        assert min(np.diff(times), default=1.0) >= 1.0 - 1e-9


def test_calm_session_never_warns() -> None:
    link = ReplayLink(CALM, speed=0)
    events: list[WatchEvent] = []
    WatchSession(link, on_event=events.append).run()
    link.close()
    assert not [e for e in events if e.event.startswith("pio")]
    assert events[-1].data["pio"] is False
    assert events[-1].data["analyses"] > 150


def test_the_live_state_says_where_slow_oscillations_are_watched() -> None:
    # the offline detector says of the 30 s window that slower oscillations cannot be seen;
    # live, the slow pass's 54 s window watches them down to the band's 0.5 rad/s edge
    link = ReplayLink(CALM, speed=0)
    reasons: dict[float, str] = {}

    def tick() -> None:
        reasons[round(session.stream.last_time_s)] = session.detector.reason

    session = WatchSession(link, on_tick=tick)
    session.run()
    link.close()
    slow = session.detector.config.slow_window_s()
    assert 50 < slow < 60
    early = [r for t, r in reasons.items() if 31 <= t < slow - 2]
    late = [r for t, r in reasons.items() if t > slow + 1]
    assert early
    assert late
    for r in early + late:
        assert "cannot be seen" not in r
        assert "watched on a 54 s window, down to 0.50 rad/s" in r
    assert all("(full in" in r for r in early)
    assert not any("full in" in r for r in late)


def _history_of(path: Path) -> FlightHistory:
    rec = read_log(path)
    t = rec.signals["pitch"].time_s
    sig = {
        n: np.interp(t, rec.signals[n].time_s, rec.signals[n].values) for n in ("pitch", "stick_pitch")
    }
    return FlightHistory(t - t[0], sig)


def test_mavlink1_stream(tmp_path: Path) -> None:
    v1 = tmp_path / "v1.tlog"
    write_tlog(v1, _history_of(ROOT / "sample_logs" / "pio_flight.csv"), mavlink2=False)
    assert {f[0] for f in _frames(v1)} == {0xFE}
    events, _ = _run(_frames(v1))
    _assert_consistent(events, _offline(v1))


def test_second_system_duplicates_out_of_order_and_garbage(tmp_path: Path) -> None:
    frames = _frames(SAMPLE)
    # a second vehicle (system 7) sending its own calm ATTITUDE, interleaved
    mav = dialect().MAVLink(None, srcSystem=7, srcComponent=1)
    other = [
        mav.attitude_encode(10_000 + 20 * k, 0.0, 0.01, 0.0, 0.0, 0.0, 0.0).pack(mav)
        for k in range(len(frames))
    ]
    rng = np.random.default_rng(3)
    mixed: list[bytes] = []
    for k, f in enumerate(frames):
        if k > 100:
            mixed.append(other[k])  # after the vehicle is known
        mixed.append(f)
        if k % 50 == 0:
            mixed.append(f)  # duplicated
        if k % 97 == 0:
            mixed.append(rng.integers(0, 256, int(rng.integers(1, 300)), dtype=np.uint8).tobytes())
    for k in range(500, len(mixed) - 1, 400):  # a late delivery
        mixed[k], mixed[k + 1] = mixed[k + 1], mixed[k]
    events, _session = _run(mixed)
    _assert_consistent(events, _offline(SAMPLE))
    summary = events[-1]
    assert summary["system_id"] == 1
    assert summary["other_systems"]["7"] > 10_000  # type: ignore[index]
    assert summary["late_or_duplicate"] > 100  # type: ignore[operator]
    assert _by_kind(events, "link")
    assert any(e["state"] == "damaged" for e in _by_kind(events, "link"))


def test_system_id_option_follows_the_named_vehicle() -> None:
    events, _ = _run(_frames(SAMPLE), system_id=9)
    assert not _by_kind(events, "pio_onset")
    assert events[-1]["system_id"] == 9


def test_no_attitude_says_what_is_missing_and_keeps_waiting() -> None:
    mav = dialect().MAVLink(None, srcSystem=1, srcComponent=1)
    hb = mav.heartbeat_encode(1, 3, 129, 0, 4).pack(mav)

    class Slow(ListLink):
        def read(self, timeout_s: float) -> bytes:
            time.sleep(0.02)
            return super().read(timeout_s)

    link = Slow([hb] * 60)  # 1.2 s of heartbeats and nothing else
    events: list[WatchEvent] = []
    WatchSession(
        link, WatchOptions(heartbeat_timeout_s=0.3, missing_repeat_s=0.5), on_event=events.append
    ).run()
    missing = [e for e in events if e.event == "link" and e.data["state"] == "missing"]
    assert len(missing) >= 2  # reported, then again while it waits
    assert "no ATTITUDE" in str(missing[0].data["text"])
    assert "HEARTBEAT" in str(missing[0].data["text"])


# ----------------------------------------------------------------------------- over UDP
def _send(
    frames: list[bytes],
    port: int,
    speed: float,
    pause: tuple[int, float] | None = None,
    resume: threading.Event | None = None,
) -> None:
    """Send ``frames`` at ``speed`` times their log time; ``pause`` (frame index, seconds) stops
    for that long, and with ``resume`` until that is set as well (the receiver saw the silence:
    a receiver lagging behind the sender on a loaded machine sees a shorter pause than sent)."""
    stamps = [s for s, _ in tlog_entries(SAMPLE)]
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
        t0 = time.monotonic()
        shift = 0.0
        for k, f in enumerate(frames):
            if pause is not None and k == pause[0]:
                paused = time.monotonic()
                time.sleep(pause[1])
                if resume is not None:
                    resume.wait(timeout=120.0)
                shift += time.monotonic() - paused
            due = t0 + shift + (stamps[k] - stamps[0]) / 1e6 / speed
            while (wait := due - time.monotonic()) > 0:
                time.sleep(min(wait, 0.05))
            tx.sendto(f, ("127.0.0.1", port))


def _udp_session(  # type: ignore[no-untyped-def]
    tmp_path: Path,
    speed: float,
    pause: tuple[int, float] | None = None,
    count: int | None = None,
    idle_exit_s: float = 2.5,
):
    port = _free_port()
    link = open_link(parse_connection(f"udpin:127.0.0.1:{port}"))
    events: list[dict[str, object]] = []
    lost = threading.Event()

    def on_event(e: WatchEvent) -> None:
        events.append(e.to_dict())
        if e.event == "link" and e.data.get("state") == "lost":
            lost.set()

    rec = tmp_path / "rec.tlog"
    with rec.open("wb") as fh:
        session = WatchSession(
            link,
            WatchOptions(idle_exit_s=idle_exit_s, link_timeout_s=1.0),
            on_event=on_event,
            record=fh,
        )
        frames = _frames(SAMPLE)[:count]
        sender = threading.Thread(target=_send, args=(frames, port, speed, pause, lost), daemon=True)
        sender.start()
        session.run()
        sender.join(timeout=5)
    link.close()
    return events, rec


def test_udp_stream_at_ten_times_real_time_and_the_recording(tmp_path: Path) -> None:
    events, rec = _udp_session(tmp_path, speed=10.0)
    offline = _offline(SAMPLE)
    _assert_consistent(events, offline)
    summary = events[-1]
    assert summary["frames"]["frames"] == len(_frames(SAMPLE))  # type: ignore[index]
    # the recording is a standard tlog: 8-byte big-endian microseconds, then the frame
    data = rec.read_bytes()
    (first,) = struct.unpack(">Q", data[:8])
    assert abs(first / 1e6 - time.time()) < 600
    assert [f for _, f in tlog_entries(rec)] == _frames(SAMPLE)
    again = _offline(rec)
    assert len(again) == len(offline)
    for (a, b, w), (a2, b2, w2) in zip(offline, again, strict=True):
        assert (a2, b2, w2) == pytest.approx((a, b, w), abs=0.05)


def test_stream_killed_mid_session(tmp_path: Path) -> None:
    """The sender dies at 70 s, inside the PIO: the link is lost, the watch ends, no crash."""
    events, _ = _udp_session(tmp_path, speed=20.0, count=7000)
    states = [e["state"] for e in _by_kind(events, "link")]
    assert "lost" in states
    assert states[-1] == "ended"
    assert events[-1]["event"] == "summary"
    (end,) = _by_kind(events, "pio_end")  # the open episode is closed, and says why
    assert "still open when the stream ended" in end["notes"]  # type: ignore[operator]
    assert float(end["start_s"]) == pytest.approx(_offline(SAMPLE)[0][0], abs=0.5)  # type: ignore[arg-type]


def test_stream_pauses_and_recovers(tmp_path: Path) -> None:
    # a pause well beyond the 1 s link timeout, even for a receiver lagging on a busy machine
    events, _ = _udp_session(tmp_path, speed=20.0, pause=(4000, 4.0), idle_exit_s=20.0)
    states = [e["state"] for e in _by_kind(events, "link")]
    assert "lost" in states
    assert "recovered" in states
    assert states.index("lost") < states.index("recovered")
    assert events[-1]["event"] == "summary"
    _assert_consistent(events, _offline(SAMPLE))


# ----------------------------------------------------------------------------- the command
def test_cli_replay_json_lines_and_report(tmp_path: Path) -> None:
    report = tmp_path / "r.html"
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "pio_inspect.cli",
            "watch",
            "--replay",
            str(SAMPLE),
            "--speed",
            "0",
            "--json",
            "-",
            "--report",
            str(report),
        ],
        capture_output=True,
        text=True,
        timeout=170,
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert out.returncode == 0, out.stderr
    lines = [json.loads(x) for x in out.stdout.splitlines()]
    assert lines[-1]["event"] == "summary"
    assert len(lines[-1]["episodes"]) == 2
    assert all(isinstance(x["detected_at_s"], (float, int, type(None))) for x in lines)
    assert report.is_file()
    assert "PIO" in report.read_text(encoding="utf-8")


def test_cli_needs_one_source(capsys: pytest.CaptureFixture[str]) -> None:
    from pio_inspect.cli import main

    assert main(["watch"]) == 2
    err = capsys.readouterr().err
    assert "give a CONNECTION to watch" in err
    assert "not both" not in err
    assert main(["watch", "udpin:127.0.0.1:1", "--replay", str(SAMPLE)]) == 2
    assert "not both" in capsys.readouterr().err


@pytest.mark.parametrize("speed", ["1e-9", "0.001", "-1", "nan"])
def test_a_replay_speed_too_slow_to_end_is_a_usage_error(
    speed: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """A factor so small that the replay would never end in practice (1e-9: 120 s of log in
    four thousand years) is refused, as a negative or non-number one is; 0 (as fast as possible)
    and 0.01 are taken."""
    from pio_inspect.cli import main

    assert main(["watch", "--replay", str(SAMPLE), "--speed", speed]) == 2
    assert "--speed" in capsys.readouterr().err
    from pio_inspect.commands.watch import _speed

    assert _speed("0") == 0.0
    assert _speed("0.01") == 0.01


def _cli(*argv: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "pio_inspect.cli", "watch", *argv],
        capture_output=True,
        text=True,
        timeout=170,
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )


def test_a_damaged_stream_gives_status_3_with_the_counts(tmp_path: Path) -> None:
    """As ``analyse`` does for a damaged log: the result from the valid frames, status 3, and one
    warning line with what was skipped; the counts are the splitter's (a corrupted byte in every
    97th frame of the sample, so that each such frame fails its checksum and is skipped)."""
    frames = _frames(SAMPLE)
    damaged = tmp_path / "damaged.tlog"
    entries = list(tlog_entries(SAMPLE))
    with damaged.open("wb") as fh:
        for k, (stamp_us, frame) in enumerate(entries):
            if k % 97 == 50:
                frame = frame[:-3] + bytes([frame[-3] ^ 0xFF]) + frame[-2:]
            fh.write(struct.pack(">Q", stamp_us) + frame)
    out = _cli("--replay", str(damaged), "--speed", "0", "--quiet", "--json", str(tmp_path / "e.jsonl"))
    assert out.returncode == 3, out.stderr
    summary = json.loads((tmp_path / "e.jsonl").read_text(encoding="utf-8").splitlines()[-1])
    corrupted = len(range(50, len(frames), 97))
    assert summary["frames"]["frames"] == len(frames) - corrupted  # every other frame is kept
    bad = summary["frames"]["bad_checksum"]
    assert bad >= corrupted  # a resync may try a false start inside a corrupted frame too
    (line,) = [x for x in out.stderr.splitlines() if "damaged" in x]
    assert line.startswith("pio-inspect: warning: watch: the stream was damaged")
    assert f"{bad} bad checksums" in line
    assert summary["pio"] is True  # the PIO is still found on what was valid
    clean = _cli("--replay", str(SAMPLE), "--speed", "0", "--quiet")
    assert clean.returncode == 0, clean.stderr


def test_a_stream_without_a_stick_is_not_judged(tmp_path: Path) -> None:
    """ATTITUDE but no RC_CHANNELS: the summary says the PIO was not judged, and why (what the
    stream lacks), never "PIO no"; the JSON summary has ``judged`` false with the reason, and
    the frames seen before the vehicle was known (the sample's PARAM_VALUEs) are counted."""
    names = {dialect().MAVLINK_MSG_ID_RC_CHANNELS, dialect().MAVLINK_MSG_ID_RC_CHANNELS_RAW}
    no_stick = tmp_path / "no_stick.tlog"
    with no_stick.open("wb") as fh:
        for stamp_us, frame in tlog_entries(SAMPLE):
            msgid = frame[7] if frame[0] == 0xFD else frame[5]
            if msgid not in names:
                fh.write(struct.pack(">Q", stamp_us) + frame)
    out = _cli("--replay", str(no_stick), "--speed", "0", "--quiet", "--json", str(tmp_path / "e.jsonl"))
    assert out.returncode == 0, out.stderr
    assert "PIO        not judged: no RC_CHANNELS or RC_CHANNELS_RAW from system 1" in out.stdout
    assert "PIO        no (" not in out.stdout
    summary = json.loads((tmp_path / "e.jsonl").read_text(encoding="utf-8").splitlines()[-1])
    assert summary["judged"] is False
    assert summary["pio"] is False
    assert "the stick is missing" in summary["not_judged_reason"]
    assert summary["before_vehicle"].get("PARAM_VALUE from system 1", 0) > 0
    sample = _cli("--replay", str(SAMPLE), "--speed", "0", "--quiet", "--json", "-")
    events = [json.loads(x) for x in sample.stdout.splitlines()]
    assert events[0]["text"] == "replaying pio_flight.tlog as fast as possible"
    assert events[-1]["judged"] is True
    assert events[-1]["not_judged_reason"] is None


def test_notify_sends_a_statustext_back() -> None:
    link = ListLink(_frames(SAMPLE))
    WatchSession(link, WatchOptions(notify=True)).run()
    sp = FrameSplitter()
    sent = [f for d in link.sent for f in sp.feed(d, datagram=True)]
    assert len(sent) == 2
    assert all(f.msgid == dialect().MAVLINK_MSG_ID_STATUSTEXT for f in sent)
    assert b"PIO warning" in sent[0].payload


# ----------------------------------------------------------------------------- the view
def test_sparkline() -> None:
    assert sparkline(np.array([0.0, 1.0, 2.0])) == "▁▅█"
    assert len(sparkline(np.sin(np.linspace(0, 9, 1000)), 40)) == 40
    assert sparkline(np.array([])) == ""


def test_view_shows_the_warning() -> None:
    import io

    from rich.console import Console

    buf = io.StringIO()
    console = Console(file=buf, force_terminal=True, width=120)
    view = TerminalView(console)
    frames = _frames(SAMPLE)
    cut = next(
        i for i, (s, _) in enumerate(tlog_entries(SAMPLE)) if (s - 1_699_999_999_999_000) / 1e6 > 65
    )
    link = ListLink(frames[:cut])
    session = WatchSession(link, on_event=view.on_event)
    session.run = session.run
    with view:
        session.run()
        session.detector.episodes[-1].ended_at_s = float("nan")  # show it as still open
        view.refresh(session, force=True)
    text = buf.getvalue()
    assert "PIO" in text
    assert "rad/s" in text
    assert "episodes" in text


def test_the_view_fits_an_80_column_terminal() -> None:
    """The sparklines shorten to the terminal's width: at 80 columns no line of the view is
    wider (they were 97 wide), at 140 they keep their full 60 characters."""
    import io

    from rich.console import Console

    frames = _frames(SAMPLE)
    cut = next(
        i for i, (s, _) in enumerate(tlog_entries(SAMPLE)) if (s - 1_699_999_999_999_000) / 1e6 > 65
    )
    widths = {}
    for columns in (80, 140):
        buf = io.StringIO()
        view = TerminalView(Console(file=buf, width=columns, color_system=None))
        session = WatchSession(ListLink(frames[:cut]), on_event=view.on_event)
        with view:
            session.run()
            view.refresh(session, force=True)
        lines = [ln for ln in buf.getvalue().splitlines() if "▁" in ln or "█" in ln]
        assert lines, "no sparkline drawn"
        # each sparkline whole on its line with its span (a wrapped one leaves the span apart)
        assert all("(last 20 s)" in ln for ln in lines)
        widths[columns] = max(len(ln.rstrip()) for ln in lines)
        if columns == 80:
            assert all(len(ln.rstrip()) <= 80 for ln in buf.getvalue().splitlines())
    assert widths[80] <= 80
    assert widths[140] > 90  # the full 60-character sparkline and its span


def test_the_view_says_when_the_oscillation_has_stopped() -> None:
    """Between the end of the sample's first PIO (77.75 s offline) and its close about 12 s later,
    the red warning gives way to "fading" (not seen for N s, over if it stays away): never while
    the oscillation goes on (the warning to 77.75 s), always from 5 s after its end until it
    closes; and the view draws it."""
    import io

    from rich.console import Console

    from pio_inspect.watch.view import fading_s

    seen: list[tuple[float, int, bool]] = []
    holder: list[WatchSession] = []

    def tick() -> None:
        det = holder[0].detector
        for e in det.episodes:
            if e.open and e.number == 1:
                seen.append((det.now_s, e.number, fading_s(e, det.now_s, det.config) is not None))

    session = WatchSession(ListLink(_frames(SAMPLE)), on_tick=tick)
    holder.append(session)
    session.run()
    end = _offline(SAMPLE)[0][1]
    during = [f for t, _, f in seen if t <= end]
    after = [f for t, _, f in seen if t >= end + 5.0]
    assert during
    assert not any(during)
    assert after
    assert all(after)
    buf = io.StringIO()
    view = TerminalView(Console(file=buf, force_terminal=True, width=140))
    cut = next(
        i for i, (s, _) in enumerate(tlog_entries(SAMPLE)) if (s - 1_699_999_999_999_000) / 1e6 > end + 6
    )
    short = WatchSession(ListLink(_frames(SAMPLE)[:cut]), on_event=view.on_event)
    with view:
        short.run()
        short.detector.episodes[0].ended_at_s = float("nan")  # as seen before the replay's end
        view.refresh(short, force=True)
    assert "PIO #1 fading: not seen for" in buf.getvalue()


def test_udpout_announces_itself_and_reads_the_replies() -> None:
    """A vehicle listening on a port learns the watcher's address from its HEARTBEAT and answers."""
    frames = _frames(SAMPLE)[:600]  # 10 s of flight
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as vehicle:
        vehicle.bind(("127.0.0.1", 0))
        vehicle.settimeout(10.0)
        port = vehicle.getsockname()[1]
        link = open_link(parse_connection(f"udpout:127.0.0.1:{port}"))
        events: list[WatchEvent] = []
        session = WatchSession(link, WatchOptions(idle_exit_s=1.5), on_event=events.append)
        runner = threading.Thread(target=session.run, daemon=True)
        runner.start()
        hello, peer = vehicle.recvfrom(1024)
        (hb,) = FrameSplitter().feed(hello, datagram=True)
        assert hb.sysid == 255
        assert hb.msgid == dialect().MAVLINK_MSG_ID_HEARTBEAT
        for f in frames:
            vehicle.sendto(f, peer)
        runner.join(timeout=30)
        link.close()
    assert not runner.is_alive()
    summary = events[-1]
    assert summary.event == "summary"
    assert summary.data["system_id"] == 1
    assert summary.data["messages"]["ATTITUDE"] > 250  # type: ignore[index]


def test_tcp_stream() -> None:
    frames = _frames(SAMPLE)[:600]
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as server:
        server.bind(("127.0.0.1", 0))
        server.listen(1)
        server.settimeout(10.0)
        port = server.getsockname()[1]

        def serve() -> None:
            conn, _ = server.accept()
            with conn:
                conn.sendall(b"".join(frames))
                time.sleep(0.5)

        t = threading.Thread(target=serve, daemon=True)
        t.start()
        link = open_link(parse_connection(f"tcp:127.0.0.1:{port}"))
        events: list[WatchEvent] = []
        WatchSession(link, WatchOptions(idle_exit_s=5.0), on_event=events.append).run()
        link.close()
        t.join(timeout=10)
    states = [e.data["state"] for e in events if e.event == "link"]
    assert "vehicle" in states
    assert states[-1] == "ended"
    assert events[-1].event == "summary"
    assert events[-1].data["frames"]["frames"] == 600


def _episode(start: float, end: float, freq: float = 2.7) -> object:
    from pio_inspect.detect import Episode

    return Episode(start, end, freq, 5.0, -150.0, float("nan"), None, "moderate", ("rover",))


def test_tracking_rules_onset_update_end_and_continuation() -> None:
    """The decisions on hand-made window results: one onset per episode, updates <= 1/s, an end
    after the close delay, a re-seen ended episode never re-announced, a continuation once."""
    from pio_inspect.watch import LiveDetector, VehicleStream

    det = LiveDetector(VehicleStream())
    delay = det.config.close_delay_s(2.7)
    kinds: list[tuple[str, float]] = []
    for k in range(200):
        now = 50.0 + 0.5 * k
        if now < 70.0:
            found = (_episode(49.0, min(now, 66.0)),)  # grows to 66 s, then holds
        elif now < 80.0:
            found = (_episode(49.0, 66.0),)  # still inside the window, over
        else:
            found = (_episode(60.0, now - 1.0),)  # the window merges it with what follows
        kinds += [(e.event, e.detected_at_s) for e in det._track(now, now - 30.0, found)]  # type: ignore[arg-type]
    onsets = [t for k, t in kinds if k == "pio_onset"]
    ends = [t for k, t in kinds if k == "pio_end"]
    assert onsets[0] == 50.0
    assert len(onsets) == 2
    assert ends[0] == pytest.approx(66.0 + delay, abs=0.5)  # closed once its end is delay behind
    second = det.episodes[1]
    assert second.start_s == 66.0
    assert second.floor_s == 66.0
    updates = [t for k, t in kinds if k == "pio_update"]
    assert min(np.diff(updates)) >= 1.0


def test_flight_event_hook_gets_the_data_kept_and_each_event_is_emitted_once() -> None:
    seen: list[float] = []

    def hook(window, now_s, surface=None, episodes=()):  # type: ignore[no-untyped-def]
        seen.append(now_s)
        assert window.signals["pitch"].time_s[-1] <= now_s + 1e-9
        assert now_s - window.signals["pitch"].time_s[0] <= 120.0 + 1e-6  # the data kept, bounded
        if now_s > 60.0:  # the sample's elevator reaches its rate limit at 53 s
            assert surface is not None
            assert surface.rate_limit_per_s is not None
        if now_s < 60.0:
            return []
        return [
            {
                "kind": "control_saturation",
                "start_s": 60.0,
                "end_s": now_s,
                "severity": "warning",
                "text": "surface at its rate limit",
                "evidence": {},
            }
        ]

    link = ListLink(_frames(SAMPLE))
    events: list[WatchEvent] = []
    WatchSession(link, on_event=events.append, flight_events=hook).run()
    fe = [e for e in events if e.event == "flight_event"]
    assert len(fe) == 1
    assert fe[0].data["kind"] == "control_saturation"
    assert fe[0].detected_at_s >= 60.0
    assert min(np.diff(seen)) >= 1.0 - 1e-9  # at most once a second


def test_a_pymavlink_sender_over_udp() -> None:
    """pymavlink's own connection and encoders as the sender (a MAVLink sender we did not write)."""
    from parsers._mavlink_dialect import import_mavutil

    mavutil = import_mavutil()
    port = _free_port()
    link = open_link(parse_connection(f"udpin:127.0.0.1:{port}"))
    events: list[WatchEvent] = []
    session = WatchSession(link, WatchOptions(idle_exit_s=1.5), on_event=events.append)
    runner = threading.Thread(target=session.run, daemon=True)
    runner.start()
    out = mavutil.mavlink_connection(
        f"udpout:127.0.0.1:{port}", source_system=42, dialect="ardupilotmega"
    )
    try:
        for k in range(300):
            if k % 50 == 0:
                out.mav.heartbeat_send(1, 3, 129, 0, 4)
            out.mav.attitude_send(1000 + 20 * k, 0.0, 0.1 * np.sin(k / 10), 0.0, 0.0, 0.0, 0.0)
            out.mav.rc_channels_send(1000 + 20 * k, 8, *([1500] * 18), 255)
            time.sleep(0.001)
    finally:
        out.close()
    runner.join(timeout=30)
    link.close()
    summary = events[-1].data
    assert summary["system_id"] == 42
    assert summary["messages"]["ATTITUDE"] == 300  # type: ignore[index]
    assert summary["messages"]["RC_CHANNELS"] == 300  # type: ignore[index]
    assert summary["frames"]["bad_checksum"] == 0  # type: ignore[index]


def test_memory_is_bounded_on_a_long_stream() -> None:
    """Half an hour at 50 Hz: the buffers hold the kept span, never the whole stream."""
    from pio_inspect.watch import LiveDetector, VehicleStream

    det = LiveDetector(VehicleStream())
    kept = det.config.summary_window_s
    biggest = 0
    for k in range(0, 50 * 1800, 25):  # 0.5 s at a time
        t = [(i / 50.0, 0.01) for i in range(k, k + 25)]
        det.push(t, [(ti, 1500.0) for ti, _ in t])
        det.step()
        biggest = max(biggest, det._att._t.size, det._stick._t.size)
    assert det.analyses >= 3500
    assert len(det._att) <= kept * 50 + 30
    assert biggest <= 2 * (int(kept * 200) + 16)  # the preallocated ring, never grown
