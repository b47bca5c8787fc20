"""pio-inspect watch against a real flight controller's firmware: Betaflight 4.6's SITL.

Betaflight's own MAVLink telemetry (its firmware, not ours, built by scripts/betaflight_sitl.py
with that telemetry compiled in) sends HEARTBEAT, ATTITUDE, RC_CHANNELS_RAW, SYS_STATUS and
VFR_HUD on its UART2, a TCP server on port 5762; the watcher connects with ``tcp:``. The SITL
flies the script's rigid-body attitude model with a pilot model on the sticks, in ACRO.

References known independently of the watcher: the attitude the physics fed the SITL (the
firmware reports it back in ATTITUDE), pymavlink's own parser of the recording, and the truth's
own oscillation (its frequency from the fed pitch). Runs where the SITL binary is built: the
path in ``PIO_INSPECT_BETAFLIGHT_SITL``, else the script's cache (``build`` makes it); skipped
otherwise. One SITL at a time per machine (its UDP ports are fixed).
"""

from __future__ import annotations

import contextlib
import fcntl
import importlib.util
import json
import math
import os
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from deadline_helpers import deadline

from parsers import read_log
from pio_inspect.detect import detect_in_record
from pio_inspect.watch import FrameSplitter
from pio_inspect.watch.vehicle import VehicleStream

ROOT = Path(__file__).resolve().parents[1]
FLIGHT_S = 40.0
#: The longest stall of the physics bridge, and the most in all, that a PIO flight may have
#: before it is flown again [s] (at a load of 12 on two cores: 7 to 36 stalls, 1 to 6 s in all,
#: the longest 0.27 to 0.48 s, in a 50 s flight).
MAX_STALL_S = 1.0
MAX_STALLED_S = 3.0
TEST_TIMEOUT_S = 400  # a PIO flight the host stalled is flown again


def _script() -> ModuleType:
    spec = importlib.util.spec_from_file_location(
        "betaflight_sitl", ROOT / "scripts" / "betaflight_sitl.py"
    )
    assert spec is not None
    assert spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["betaflight_sitl"] = mod  # its dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


BF = _script()


def _binary() -> Path | None:
    if os.environ.get("PIO_INSPECT_NO_SITL") == "1":
        return None
    env = os.environ.get("PIO_INSPECT_BETAFLIGHT_SITL")
    if env:
        return Path(env) if Path(env).is_file() else None
    found: Path | None = BF.find_binary(BF.DEFAULT_CACHE)
    return found


BINARY = _binary()
needs_sitl = pytest.mark.skipif(
    BINARY is None,
    reason="no Betaflight SITL binary: run `python3 scripts/betaflight_sitl.py build` "
    "(or set PIO_INSPECT_BETAFLIGHT_SITL to its path), or PIO_INSPECT_NO_SITL=1 is set",
)


@pytest.fixture(autouse=True)
def _time_limit() -> Iterator[None]:
    with deadline(TEST_TIMEOUT_S):
        yield


def _fly(
    tmp_path: Path, pilot: str, flight_s: float = FLIGHT_S, via_mavproxy: bool = False
) -> tuple[list[dict[str, object]], Path, object]:
    """Configure and fly the SITL for ``flight_s`` with the named pilot while the watcher reads
    its MAVLink (over ``tcp:``, or with ``via_mavproxy`` on ``udpin:`` behind MAVProxy); the
    watcher's events, its recording and what the bridge fed the SITL. Also kept in
    ``tmp_path``: the SITL's raw bytes (``raw.bin``, :func:`BF.load_chunks`) and the truth
    (``truth.npz``)."""
    assert BINARY is not None
    with _one_sitl_at_a_time():
        return _fly_locked(tmp_path, pilot, flight_s, via_mavproxy)


@contextlib.contextmanager
def _one_sitl_at_a_time() -> Iterator[None]:
    """An exclusive lock (the SITL's ports are fixed): parallel test runs take turns. The lock is
    the machine's, in its temporary directory, not the cache's: two runs with different caches
    (``XDG_CACHE_HOME``) still share the ports."""
    with (Path(tempfile.gettempdir()) / "pio-inspect-betaflight-sitl.lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield


def _udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((BF.HOST, 0))
        return int(s.getsockname()[1])


def _wait_until_listening(events: Path, watch: subprocess.Popen[str], timeout_s: float = 60.0) -> None:
    """Until the watcher's first event (``listening``) is written: its port is open."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end and watch.poll() is None:
        if events.exists() and b"listening" in events.read_bytes():
            return
        time.sleep(0.1)
    raise AssertionError(f"the watcher did not open its port in {timeout_s:.0f} s")


def _fly_locked(
    tmp_path: Path, pilot: str, flight_s: float, via_mavproxy: bool
) -> tuple[list[dict[str, object]], Path, object]:
    assert BINARY is not None
    work = tmp_path / "sitl"
    BF.configure(BINARY, work, BF.PILOT_SETTINGS.get(pilot, ()))
    rec, events = tmp_path / "rec.tlog", tmp_path / "events.jsonl"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proxy: subprocess.Popen[bytes] | None = None
    with BF.Tap() as tap, BF.flight(BINARY, work, BF.PILOTS[pilot]) as bridge:  # armed
        udp = _udp_port()
        link = f"udpin:{BF.HOST}:{udp}" if via_mavproxy else f"tcp:{BF.HOST}:{tap.port}"
        cmd = [sys.executable, "-m", "pio_inspect.cli", "watch", link]
        cmd += ["--json", str(events), "--record", str(rec), "--idle-exit", "5", "--quiet"]
        watch = subprocess.Popen(
            cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
        )
        if via_mavproxy:  # MAVProxy reads the SITL's TCP port and relays to the watcher's udpin
            _wait_until_listening(events, watch)  # (what MAVProxy relays before is lost)
            proxy = subprocess.Popen(
                [
                    sys.executable, "-m", "MAVProxy.mavproxy",
                    f"--master=tcp:{BF.HOST}:{tap.port}", f"--out=udpout:{BF.HOST}:{udp}",
                    "--daemon", "--non-interactive", "--default-modules=",
                    f"--state-basedir={tmp_path}", f"--logfile={tmp_path / 'mavproxy.tlog'}",
                ],
                cwd=tmp_path,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )  # fmt: skip
        time.sleep(flight_s)
    # the SITL is gone: the watcher sees the connection close (tcp:) or the silence (udpin:)
    try:
        _, err = watch.communicate(timeout=60)
    finally:
        for proc in (watch, proxy):
            if proc is not None and proc.poll() is None:
                proc.terminate()
                proc.wait(timeout=20)
    tap.save(tmp_path / "raw.bin")  # what the SITL sent, byte for byte
    tr = bridge.truth
    np.savez(
        tmp_path / "truth.npz",
        t_s=tr.t_s,
        roll_rad=tr.roll_rad,
        pitch_rad=tr.pitch_rad,
        stick_us=tr.stick_us,
        armed_at_s=tr.armed_at_s,
        armed_wall_s=tr.armed_wall_s,
        stalls=np.array(tr.stalls, dtype=float).reshape(-1, 2),
        silences=np.array(tr.silences, dtype=float).reshape(-1, 2),
        motors=np.array(tr.motors, dtype=float).reshape(-1, 4),
    )
    assert watch.returncode == 0, err
    lines = [json.loads(x) for x in events.read_text().splitlines()]
    return lines, rec, bridge.truth


def _pymavlink_frames(rec: Path) -> dict[str, list[tuple[float, object]]]:
    """The recording's messages by type, (receive time [s], message), as pymavlink reads them,
    and under ``"system 0"`` how many come from system 0."""
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(rec))
    out: dict[str, list[tuple[float, object]]] = {"system 0": []}
    while (msg := log.recv_match()) is not None:
        if msg.get_type() == "BAD_DATA":
            continue
        out.setdefault(msg.get_type(), []).append((msg._timestamp, msg))
        if msg.get_srcSystem() == 0:
            out["system 0"].append((msg._timestamp, msg))
    return out


def _assert_framed_as_pymavlink_frames(tmp_path: Path, rec: Path) -> None:
    """The watcher's framing of the SITL's raw bytes (``raw.bin``, kept by the Tap) against
    pymavlink's parser on the same bytes: from the watcher's first frame on, pymavlink finds
    exactly the frames the watcher recorded, byte for byte (a frame the firmware damaged, or one
    the watcher split wrongly, would differ); the bytes before it are the rest of a frame."""
    from pymavlink import mavutil
    from pymavlink.dialects.v10 import common as v10

    raw = b"".join(c for _, c in BF.load_chunks(tmp_path / "raw.bin"))
    log = mavutil.mavlink_connection(str(rec))
    recorded = []
    while (msg := log.recv_match()) is not None:
        if msg.get_type() != "BAD_DATA":
            recorded.append(bytes(msg.get_msgbuf()))
    start = raw.find(recorded[0])
    assert 0 <= start < 64, start  # at most the rest of one frame before it
    mav = v10.MAVLink(None)
    parsed = [bytes(m.get_msgbuf()) for m in mav.parse_buffer(raw[start:]) or []]
    assert parsed == recorded, (len(parsed), len(recorded))


def _sent_at(t_rx: np.ndarray, boot_s: np.ndarray) -> np.ndarray:
    """The host time [s] at which each frame was made: its ``time_boot_ms`` on the host clock.

    The SITL's clock runs at the host's (the bridge keeps it so; the calm test checks the rate),
    so the two differ by a constant: the least ``receive - boot`` of the session, a frame that
    came at once. (On connection the SITL's port first sends its backlog, frames made up to
    several seconds before they arrive; compared by their arrival, they fail against a flight
    that has moved since.)"""
    return boot_s + float(np.min(t_rx - boot_s))


def _reported_as_fed(
    sent: np.ndarray,
    value: np.ndarray,
    truth_t: np.ndarray,
    truth_v: np.ndarray,
    tol: float,
    window_s: float = 0.1,
) -> np.ndarray:
    """Per frame made after the bridge began feeding the SITL (the frames before it carry the
    firmware's attitude at rest, nothing to compare): does its value lie within what the bridge
    fed during the ``window_s`` before it was made (+- ``tol``)? (Measured here the firmware's
    values match the feed of the last 12 ms.)"""
    fed = sent >= truth_t[0] + window_s
    ok = np.zeros(int(fed.sum()), dtype=bool)
    for i, (t, v) in enumerate(zip(sent[fed], value[fed], strict=True)):
        # from the value in force at the window's start (the bridge may have stalled: no new
        # state then) to the last one fed before the frame was made
        lo = max(int(np.searchsorted(truth_t, t - window_s, side="right")) - 1, 0)
        hi = int(np.searchsorted(truth_t, t + 0.01, side="right"))
        seen = truth_v[lo:hi]
        ok[i] = seen.min() - tol <= v <= seen.max() + tol
    return ok


def _assert_reports_the_fed_flight(
    att: list[tuple[float, object]], rc: list[tuple[float, object]], truth: object
) -> None:
    """ATTITUDE and RC_CHANNELS_RAW (receive time [s], message), as pymavlink reads a recording,
    against what the bridge fed the SITL."""
    t_rx = np.array([t for t, _ in att])
    # the firmware reports the attitude the physics fed it (to its 0.1 deg resolution) ...
    tt = np.array(truth.t_s)  # type: ignore[attr-defined]
    boot = np.array([m.time_boot_ms for _, m in att]) / 1000.0
    sent = _sent_at(t_rx, boot)
    for axis in ("pitch", "roll"):
        value = np.array([getattr(m, axis) for _, m in att])
        fed = np.array(getattr(truth, f"{axis}_rad"))
        ok = _reported_as_fed(sent, value, tt, fed, math.radians(0.15))
        assert ok.size >= 0.8 * t_rx.size, (axis, ok.size, t_rx.size)  # nearly all compared
        assert ok.mean() > 0.98, (axis, ok.mean())
    flying = tt > tt[0] + truth.armed_at_s + 1.0
    assert np.ptp(np.array(truth.pitch_rad)[flying]) > math.radians(8.0)  # the pilot's steps
    # ... and the sticks it was given: pitch on channel 2, roll (centred) on channel 1 (AETR)
    armed = [(t, m) for t, m in rc if m.chan5_raw > 1700]
    assert len(armed) > 10
    rc_boot = np.array([m.time_boot_ms for _, m in armed]) / 1000.0
    ok = _reported_as_fed(
        rc_boot + (sent - boot)[0],  # the same clock as ATTITUDE's
        np.array([float(m.chan2_raw) for _, m in armed]),
        tt,
        np.array(truth.stick_us),
        1.0,
    )
    assert ok.mean() > 0.95, ok.mean()
    assert all(m.chan1_raw == 1500 for _, m in armed)
    # the stream clock (time_boot_ms) keeps the host's time
    late = t_rx > t_rx[0] + 5.0  # past the backlog the SITL sends on connection
    rate = np.polyfit(t_rx[late] - t_rx[0], boot[late], 1)[0]
    assert rate == pytest.approx(1.0, abs=0.05)


@needs_sitl
def test_watch_reads_betaflights_own_mavlink_on_a_calm_flight(tmp_path: Path) -> None:
    lines, rec, truth = _fly(tmp_path, "calm")
    assert not math.isnan(truth.armed_at_s), "the SITL never armed"
    assert math.isinf(truth.disarmed_at_s), "the SITL disarmed in flight"
    summary = lines[-1]
    assert summary["event"] == "summary"
    # Betaflight's telemetry: MAVLink 1 from system 0; every frame checks
    vehicle = next(e for e in lines if e["event"] == "link" and e.get("state") == "vehicle")
    assert vehicle["system_id"] == 0 == summary["system_id"]
    assert summary["frames"]["bad_checksum"] == 0
    assert summary["frames"]["truncated"] == 0
    messages = summary["messages"]
    assert {"ATTITUDE", "HEARTBEAT", "RC_CHANNELS_RAW", "SYS_STATUS", "VFR_HUD"} <= set(messages)
    # the recording holds what was received, frame for frame, as pymavlink reads it
    frames = _pymavlink_frames(rec)
    assert summary["recorded_frames"] == summary["frames"]["frames"] == len(frames["system 0"])
    _assert_framed_as_pymavlink_frames(tmp_path, rec)
    att = frames["ATTITUDE"]
    assert len(att) == messages["ATTITUDE"] >= 2.0 * FLIGHT_S * 0.8  # >= 2 Hz on a busy host
    assert all(m.get_srcComponent() == 200 for _, m in att)  # Betaflight's component id

    _assert_reports_the_fed_flight(att, frames["RC_CHANNELS_RAW"], truth)

    # a calm flight is not warned of, live or offline
    assert not [e for e in lines if e["event"] in ("pio_onset", "pio_update", "pio_end")]
    assert summary["pio"] is False
    assert not detect_in_record(read_log(rec)).episodes


def _truth_oscillation(truth: object, t0: float, t1: float) -> tuple[np.ndarray, float]:
    """The fed flight's oscillation between host times ``t0`` and ``t1`` [s]: the frequency of
    each of the pitch's cycles [rad/s] (between its upward crossings of its mean) and the pitch's
    phase against the stick at their median frequency [deg] (least-squares sines; the stick taken
    nose-up positive).

    (The reference was once the strongest bin of an FFT over the episode, whose bins are
    2 pi / T apart: 1.2 rad/s for a 5 s episode, so a flight at 1.6 rad/s could read 1.2.)"""
    t = np.array(truth.t_s)  # type: ignore[attr-defined]
    grid = np.arange(max(t0, t[0]), min(t1, t[-1]), 0.01)
    pitch = np.interp(grid, t, np.array(truth.pitch_rad))  # type: ignore[attr-defined]
    stick = -np.interp(grid, t, np.array(truth.stick_us))  # type: ignore[attr-defined]
    x = pitch - pitch.mean()
    up = grid[1:][(x[:-1] < 0) & (x[1:] >= 0)]
    w = 2.0 * math.pi / np.diff(up)
    if w.size == 0:  # not an oscillation about its mean (a flight that ran into its limit)
        return w, math.nan
    basis = np.column_stack(
        [np.sin(np.median(w) * grid), np.cos(np.median(w) * grid), np.ones_like(grid)]
    )
    (ps, pc, _), (ss, sc, _) = (np.linalg.lstsq(basis, y, rcond=None)[0] for y in (pitch, stick))
    return w, float(np.degrees(np.angle(complex(ps, pc) / complex(ss, sc))))


def _flown_as_meant(truth: object) -> bool:
    """Whether a ``pio`` flight is the one the PIO test is about, on the fed flight alone: from
    6 s after the step (at 12 s) to its end, at least three cycles about the pitch's mean, each
    within 25% of their median, and the host's stalls of the bridge or the SITL short
    (:data:`MAX_STALL_S`, :data:`MAX_STALLED_S`; ``Truth.stalls`` and ``Truth.silences``)."""
    armed = float(truth.armed_wall_s)  # type: ignore[attr-defined]
    if math.isnan(armed):
        return False
    stalls = [
        gap
        for t, gap in (*truth.stalls, *truth.silences)  # type: ignore[attr-defined]
        if t > armed
    ]
    w_fed, _ = _truth_oscillation(truth, armed + 19.0, truth.t_s[-1])  # type: ignore[attr-defined]
    steady = w_fed.size >= 3 and bool(np.all(np.abs(w_fed / np.median(w_fed) - 1.0) < 0.25))
    return steady and sum(stalls) < MAX_STALLED_S and max(stalls, default=0.0) < MAX_STALL_S


def test_a_pio_flight_that_ran_into_its_limit_is_flown_again() -> None:
    """Seen twice at a load of 8 on two cores: the host did not run the SITL for 0.6 s, the
    physics went on with its last motor outputs, and the pitch ran to its 69 deg limit and
    stayed there for 14 s. The fed pitch then crosses its mean once: the re-fly check says
    "fly again" (it raised LinAlgError: the median of no cycles), and a steady flight passes."""
    t = np.arange(0.0, 64.0, 0.004)
    pitch = np.radians(10.0 + 7.0 * np.sin(1.25 * t))
    gone = (t > 39.0) & (t < 53.0)
    departed = np.where(gone, np.radians(60.0), pitch)

    def truth(p: np.ndarray, stalls: list[tuple[float, float]]) -> BF.Truth:
        stick = 1500.0 - 30.0 * np.sign(np.sin(1.25 * t - 2.0))
        return BF.Truth(
            t_s=list(t), pitch_rad=list(p), stick_us=list(stick), armed_wall_s=9.0, stalls=stalls
        )

    assert not _flown_as_meant(truth(departed, []))
    assert _flown_as_meant(truth(pitch, []))
    assert not _flown_as_meant(truth(pitch, [(20.0, 1.2)]))  # one long stall
    assert not _flown_as_meant(truth(pitch, [(20.0 + k, 0.4) for k in range(8)]))  # 3.2 s in all
    silent = truth(pitch, [(20.0, 0.4)] * 4)
    silent.silences = [(30.0, 0.4)] * 4  # the SITL's silences count with the bridge's stalls
    assert not _flown_as_meant(silent)


@needs_sitl
def test_watch_warns_of_a_pio_on_betaflight_with_a_sluggish_command_path(tmp_path: Path) -> None:
    """The ``pio`` pilot (a high gain on a 0.9 s delay, the stick limited to 6 %) takes one pitch
    step on Betaflight with its RC smoothing at 1 Hz, then holds: the loop settles into a steady
    oscillation (about 1.2 rad/s, measured on what the bridge fed the SITL; 13 stick and 20
    attitude samples a cycle at this host's telemetry rates) with the attitude lagging the stick
    by more than 100 deg. The watcher warns of it at that frequency and phase, and the recording
    analyses to the same episode at the same frequency (the issue's own criterion)."""
    for attempt in (1, 2):
        flight_dir = tmp_path / f"flight{attempt}"
        flight_dir.mkdir()
        lines, rec, truth = _fly(flight_dir, "pio", 55.0)
        if math.isnan(truth.armed_at_s) or _flown_as_meant(truth):
            break  # (a SITL that never armed fails below)
        # the host did not run the physics or the SITL for a while, or the fed oscillation was
        # not steady (after stalls of 0.1-0.2 s a cycle ran 26% fast): not the flight this test
        # is about (decided on the fed flight alone, not on what the watcher made of it); flown
        # again once
    else:
        # twice not the flight this test is about: seen at a load of 22 on two cores (13.6 and
        # 33 s of the bridge's stalls in the two 55 s flights; the second one's watcher got no
        # frame at all); what the watcher made of it says nothing about the watcher
        stalled = sum(g for _, g in (*truth.stalls, *truth.silences))
        pytest.skip(
            f"the host did not fly the PIO flight as meant twice (the last: {stalled:.1f} s of "
            "stalls of the bridge or the SITL, or no steady oscillation); run it on a less busy host"
        )
    assert not math.isnan(truth.armed_at_s), "the SITL never armed"
    onsets = [e for e in lines if e["event"] == "pio_onset"]
    assert onsets, [e["event"] for e in lines]
    summary = lines[-1]
    assert summary["pio"] is True
    assert summary["frames"]["bad_checksum"] == 0
    _assert_framed_as_pymavlink_frames(flight_dir, rec)
    episodes = summary["episodes"]
    live = max(episodes, key=lambda e: e["end_s"] - e["start_s"])
    assert live["end_s"] - live["start_s"] > 15.0  # the oscillation lasts to the flight's end
    # the fed flight over the live episode (the stream clock's 0 is the first ATTITUDE's arrival)
    t_first = _pymavlink_frames(rec)["ATTITUDE"][0][0]
    w, truth_phase = _truth_oscillation(truth, t_first + live["start_s"], t_first + live["end_s"])
    truth_w = float(np.median(w))
    assert w.size >= 3, (w, truth.stalls, truth.silences)
    assert np.all(np.abs(w / truth_w - 1.0) < 0.25), (
        w,
        truth.stalls,
        truth.silences,
    )  # steady, cycle by cycle
    assert 0.8 < truth_w < 1.8, truth_w  # within what 2 Hz of stick resolves
    assert -180.0 < truth_phase < -100.0, truth_phase  # a PIO by the detector's phase rule
    # within the detector's own frequency resolution: 10%, or the spectrum's 2 pi / duration
    # where that is coarser (at 1.5 Hz of stick on a loaded host the estimate was 14% low, live
    # and offline alike, on a 25 s episode)
    resolution = max(0.1 * truth_w, 2.0 * math.pi / (live["end_s"] - live["start_s"]))
    assert abs(live["frequency_rad_s"] - truth_w) <= resolution, (truth_w, live)
    assert live["phase_deg"] == pytest.approx(truth_phase, abs=20.0), (truth_phase, live)
    assert onsets[0]["detected_at_s"] < live["end_s"]  # warned while it lasted
    offline = detect_in_record(read_log(rec)).episodes
    assert len(offline) == len(episodes), (offline, episodes)
    for off, ep in zip(offline, episodes, strict=True):
        assert off.start_s == pytest.approx(ep["start_s"], abs=1.0)
        assert off.end_s == pytest.approx(ep["end_s"], abs=1.0)
        assert off.frequency_rad_s == pytest.approx(ep["frequency_rad_s"], rel=0.05)


@needs_sitl
@pytest.mark.skipif(importlib.util.find_spec("MAVProxy") is None, reason="MAVProxy not installed")
def test_watch_udpin_reads_betaflight_relayed_by_mavproxy(tmp_path: Path) -> None:
    """``watch udpin:`` against a real sender: MAVProxy reads Betaflight's TCP port
    (``--master=tcp:``) and relays to ``--out=udpout:`` where the watcher listens. Every frame
    arrives checked, the vehicle is Betaflight's system 0, the attitude and stick are what the
    bridge fed the SITL, and every ATTITUDE in MAVProxy's own log of what it received from the
    SITL reached the watcher (MAVProxy's own ground-station HEARTBEATs, system 255, go to the
    SITL only, not to its ``--out``)."""
    from pymavlink import mavutil

    lines, rec, truth = _fly(tmp_path, "calm", via_mavproxy=True)
    assert not math.isnan(truth.armed_at_s), "the SITL never armed"
    summary = lines[-1]
    assert summary["event"] == "summary"
    assert lines[0]["text"].startswith("listening on udpin:")
    assert summary["system_id"] == 0
    assert summary["frames"]["bad_checksum"] == 0
    assert summary["frames"]["truncated"] == 0
    frames = _pymavlink_frames(rec)
    att = frames["ATTITUDE"]
    assert len(att) >= 2.0 * (FLIGHT_S - 10.0)  # MAVProxy takes seconds to start relaying
    _assert_reports_the_fed_flight(att, frames["RC_CHANNELS_RAW"], truth)
    relayed = []
    log = mavutil.mavlink_connection(str(tmp_path / "mavproxy.tlog"))
    while (msg := log.recv_match(type="ATTITUDE")) is not None:
        if msg.get_srcSystem() == 0:
            relayed.append(msg.time_boot_ms)
    assert len(relayed) > 0.8 * len(att)
    assert set(relayed) <= {m.time_boot_ms for _, m in att}
    assert summary["pio"] is False
    assert not detect_in_record(read_log(rec)).episodes


# --------------------------------------------------------------- what Betaflight's telemetry is like
def _betaflight_like(rates: tuple[float, float]) -> list[bytes]:
    """MAVLink 1 frames as Betaflight's telemetry packs them (system 0, component 200): HEARTBEAT,
    VFR_HUD, SYS_STATUS and ATTITUDE at 10 Hz with the given (pitchspeed, rollspeed) [rad/s]."""
    from pymavlink.dialects.v10 import common as v10

    mav = v10.MAVLink(None, srcSystem=0, srcComponent=200)
    out = []
    for i in range(30):
        ms = 500 + 100 * i
        pitch = 0.1 * math.sin(0.2 * i)
        out.append(mav.heartbeat_encode(2, 0, 208, 0, 4).pack(mav))
        out.append(mav.vfr_hud_encode(0.0, 0.0, 0, 50, 0.0, 0.0).pack(mav))
        out.append(mav.sys_status_encode(0, 0, 0, 0, 0, -1, 100, 0, 0, 0, 0, 0, 0).pack(mav))
        out.append(mav.attitude_encode(ms, 0.0, pitch, 0.0, rates[1], rates[0], 0.0).pack(mav))
    return out


def _stream(frames: list[bytes]) -> VehicleStream:
    stream = VehicleStream()
    for f in FrameSplitter().feed(b"".join(frames)):
        stream.handle(f)
    return stream


def test_every_message_of_the_vehicle_is_tallied_by_name() -> None:
    """Betaflight's VFR_HUD and SYS_STATUS are not messages the watcher reads; the tally names
    them (as pymavlink does) instead of by number."""
    stream = _stream(_betaflight_like((0.0, 0.0)))
    assert stream.system_id == 0
    # (the first of each, before the first ATTITUDE, are counted before the vehicle is known)
    assert stream.counts.messages == {"HEARTBEAT": 29, "VFR_HUD": 29, "SYS_STATUS": 29, "ATTITUDE": 30}
    assert stream.pre_vehicle == {
        f"{m} from system 0": 1 for m in ("HEARTBEAT", "VFR_HUD", "SYS_STATUS")
    }


def _sensed_flight(
    att_dt_s: tuple[float, float], rc_dt_s: tuple[float, float], seed: int = 3
) -> tuple[list[tuple[float, float]], list[tuple[float, float]]]:
    """60 s of a vehicle whose pitch rate is minus the stick (forward, high PWM, is nose down, as
    on Betaflight): the stick still for 8 s, then a pilot's slow corrections (three sines below
    1 rad/s); ATTITUDE and RC samples at irregular intervals drawn from the given ranges [s]."""
    rng = np.random.default_rng(seed)
    fine = np.arange(0.0, 60.0, 0.004)
    cmd = np.where(
        fine >= 8.0,
        0.3 * np.sin(0.41 * fine) + 0.2 * np.sin(0.83 * fine + 1.0) + 0.1 * np.sin(0.23 * fine),
        0.0,
    )
    pitch = -np.cumsum(cmd) * 0.004 * 0.5  # [rad]: the stick commands the rate, sense -1

    def times(dt: tuple[float, float]) -> np.ndarray:
        return np.cumsum(rng.uniform(*dt, size=int(60.0 / dt[0])))

    ta, tr = times(att_dt_s), times(rc_dt_s)
    ta, tr = ta[ta < 59.9], tr[tr < 59.9]
    att = list(zip(ta.tolist(), np.interp(ta, fine, pitch).tolist(), strict=True))
    pwm = np.round(1500.0 + 400.0 * np.interp(tr, fine, cmd))
    return att, list(zip(tr.tolist(), pwm.tolist(), strict=True))


@pytest.mark.parametrize(
    ("att_dt_s", "rc_dt_s"),
    [((0.18, 0.30), (0.36, 0.55)), ((0.019, 0.021), (0.019, 0.021))],
    ids=["betaflight_rates", "50_hz"],
)
def test_the_sticks_sense_is_known_as_soon_as_the_stream_tells_it(
    att_dt_s: tuple[float, float], rc_dt_s: tuple[float, float]
) -> None:
    """The watcher's history for the stick's sense keeps at most 10 Hz of the stream clock: at
    Betaflight's telemetry rates (ATTITUDE at 3.3-5.6 Hz, RC at 1.8-2.8 Hz) every sample, at 50 Hz
    every 5th. It knows the sense (-1, by construction) within a hop of the first moment the
    offline estimate on everything received so far tells it. (Thinned by count, every 5th
    sample, a 4 Hz link kept 0.8 Hz of attitude, and the sense was re-tried only every 10 s: on
    the SITL's flights it came at 20 to 30 s, and the PIO's phase read 180 deg off until then.)"""
    from pio_inspect.detect import SampledSignal, estimate_stick_sign
    from pio_inspect.watch import LiveDetector

    att, rc = _sensed_flight(att_dt_s, rc_dt_s)
    det = LiveDetector(VehicleStream())
    known_at = math.nan
    t_end = 0.5
    while t_end < 60.0 and math.isnan(known_at):
        det.push(
            [a for a in att if t_end - 0.5 < a[0] <= t_end],
            [r for r in rc if t_end - 0.5 < r[0] <= t_end],
        )
        det.step()
        if det.stick_sign is not None:
            known_at = det.now_s
        t_end += 0.5
    assert det.stick_sign == -1.0
    # what the data received tells, on the same estimate (the stick's sense needs no calibration)
    told_at = math.nan
    for end in np.arange(10.0, 60.0, 0.1):
        ta = np.array([t for t, _ in att if t <= end])
        tr = np.array([t for t, _ in rc if t <= end])
        sense = estimate_stick_sign(
            SampledSignal(tr, np.array([v for t, v in rc if t <= end])),
            SampledSignal(ta, np.array([v for t, v in att if t <= end])),
        )
        if sense is not None:
            assert sense == -1.0
            told_at = float(end)
            break
    assert 10.0 < told_at < 20.0, told_at  # the still stick tells nothing
    # within a hop (the next analysis) where every sample is kept; where the history is thinned
    # to 10 Hz its estimate may tell one hop later than the full stream's near the vote's
    # threshold (a 0.1 correlation, here at 10.1 s on 2 s of corrections)
    late = det.config.hop_s * (1 if att_dt_s[0] > 0.1 else 2)
    assert told_at - 0.2 <= known_at <= told_at + late + 0.3, (told_at, known_at)
    kept = len(det._hist_att)
    received = sum(1 for t, _ in att if t <= det.now_s)
    if att_dt_s[0] > 0.1:
        assert kept == received  # slower than 10 Hz: every sample
    else:
        assert kept == pytest.approx(det.now_s * 10.0, abs=2)  # 10 Hz of a 50 Hz stream


def test_body_rates_that_are_never_sent_are_not_a_series() -> None:
    """Betaflight fills ATTITUDE's rates with zeros: no pitch_rate / roll_rate series (a rate
    envelope check would read zeros as a calm vehicle); a sender with rates keeps them."""
    silent = _stream(_betaflight_like((0.0, 0.0))).take_extra()
    assert "pitch_rate" not in silent
    assert "roll_rate" not in silent
    assert len(silent["roll"]) == 30  # the attitude is still read
    sent = _stream(_betaflight_like((0.25, -0.5))).take_extra()
    assert [v for _, v in sent["pitch_rate"]] == [0.25] * 30
    assert [v for _, v in sent["roll_rate"]] == [-0.5] * 30


def test_the_tlog_reader_takes_no_body_rates_from_a_sender_that_sends_only_zeros(
    tmp_path: Path,
) -> None:
    """Offline as live: the recording of a Betaflight-like stream has no pitch_rate / roll_rate
    (and says why); one with rates has them."""
    for rates, name in (((0.0, 0.0), "zeros.tlog"), ((0.25, -0.5), "rates.tlog")):
        path = tmp_path / name
        stamp = 1_700_000_000_000_000
        path.write_bytes(
            b"".join(
                (stamp + 25_000 * i).to_bytes(8, "big") + f
                for i, f in enumerate(_betaflight_like(rates))
            )
        )
        rec = read_log(path)
        if rates == (0.0, 0.0):
            assert "pitch_rate" not in rec.signals
            assert "roll_rate" not in rec.signals
            assert any("pitchspeed and rollspeed are 0" in d.message for d in rec.diagnostics)
        else:
            assert rec.signals["pitch_rate"].values.tolist() == [0.25] * 30
        assert rec.signals["pitch"].values.size == 30


def _heartbeat_and_sticks(autopilot: int, base_mode: int, pitch_us: list[int]) -> list[bytes]:
    """A HEARTBEAT (quadrotor, ``autopilot``, ``base_mode``, custom mode 1 as Betaflight sends in
    ACRO), then per stick value an ATTITUDE and an RC_CHANNELS_RAW with it on channel 2."""
    from pymavlink.dialects.v10 import common as v10

    mav = v10.MAVLink(None, srcSystem=0, srcComponent=200)
    out = []
    for i, us in enumerate(pitch_us):
        out.append(mav.heartbeat_encode(2, autopilot, base_mode, 1, 4).pack(mav))
        out.append(mav.attitude_encode(500 + 100 * i, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0).pack(mav))
        rc = (1500, us, 1500, 1500, 2000, 1500, 1500, 1500)
        out.append(mav.rc_channels_raw_encode(520 + 100 * i, 0, *rc, 255).pack(mav))
    return out


def test_a_betaflight_stick_is_normalised_on_mavlinks_scale_not_ardupilots() -> None:
    """Betaflight's sticks span 1000-2000 us and its HEARTBEAT names a generic autopilot (0): with
    no RCn_ parameter the stick is read on MAVLink's own RC scale (RC_CHANNELS: 1000 us is 0 %,
    2000 us 100 %), so full stick is 1 (ArduPilot's 1100-1900 gave 1.25, clipped to 1, and 0.625
    at 1750 us); an ArduPilot vehicle (autopilot 3) keeps ArduPilot's defaults, and parameters
    sent by the vehicle win over either."""
    sticks = [1000, 1250, 1500, 1750, 2000]
    bf = _stream(_heartbeat_and_sticks(0, 192, sticks))
    assert bf.autopilot == 0
    pwm = np.array([v for _, v in bf.take()[1]])
    assert pwm.tolist() == sticks
    assert bf.normalise(pwm).tolist() == [-1.0, -0.5, 0.0, 0.5, 1.0]
    ap = _stream(_heartbeat_and_sticks(3, 192 | 1, [1100, 1300, 1500, 1700, 1900]))
    assert ap.normalise(np.array([1100.0, 1300.0, 1500.0, 1700.0, 1900.0])).tolist() == [
        -1.0, -0.5, 0.0, 0.5, 1.0,
    ]  # fmt: skip
    from pymavlink.dialects.v10 import common as v10

    mav = v10.MAVLink(None, srcSystem=0, srcComponent=200)
    params = [
        mav.param_value_encode(name.encode(), value, 9, 3, k).pack(mav)
        for k, (name, value) in enumerate(
            (("RC2_MIN", 988.0), ("RC2_TRIM", 1500.0), ("RC2_MAX", 2012.0))
        )
    ]
    calibrated = _stream(_heartbeat_and_sticks(0, 192, sticks) + params)
    assert calibrated.normalise(np.array([2012.0, 988.0])).tolist() == [1.0, -1.0]


def test_betaflights_modes_are_named_as_mavlink_defines_them(tmp_path: Path) -> None:
    """Betaflight sets no custom-mode flag; its base mode is one of MAVLink's MAV_MODE values:
    64 / 192 MANUAL (ACRO: the stick commands a body rate), 80 / 208 STABILIZE (ANGLE, HORIZON).
    Live and in the tlog reader alike; the episode's mode caveat then knows the pilot closes
    the attitude loop."""
    from pio_inspect.detect.modes import stick_commands_attitude

    for base, name in ((64, "MANUAL"), (192, "MANUAL"), (80, "STABILIZE"), (208, "STABILIZE")):
        stream = _stream(_heartbeat_and_sticks(0, base, [1500] * 3))
        assert stream.mode == name, (base, stream.mode)
        assert stick_commands_attitude(name, "pitch") is True
        path = tmp_path / f"bf{base}.tlog"
        stamp = 1_700_000_000_000_000
        frames = _heartbeat_and_sticks(0, base, [1000, 2000, 1500])
        path.write_bytes(
            b"".join((stamp + 25_000 * i).to_bytes(8, "big") + f for i, f in enumerate(frames))
        )
        rec = read_log(path)
        assert [e.text for e in rec.events if e.kind == "mode"][:1] == [name]
        # offline as live: the stick on MAVLink's scale
        assert rec.signals["stick_pitch"].values.tolist() == [-1.0, 1.0, 0.0]
    # a custom mode Betaflight does not define through MAVLink stays a number
    assert _stream(_heartbeat_and_sticks(0, 192 | 1, [1500] * 3)).mode == "Mode(1)"


# ------------------------------------------------------------------ framing on Betaflight's bytes
#: The backlog Betaflight 4.6's SITL sent on a TCP connection (its firmware's bytes, recorded by
#: the test's Tap), from a cut inside a VFR_HUD frame whose checksum's low byte is 0xFE: as the
#: port sends it when the connection opens in the middle of that frame.
BACKLOG = ROOT / "tests" / "data" / "betaflight_backlog_cut.bin"


def test_the_rest_of_a_frame_at_a_streams_start_is_not_a_bad_checksum() -> None:
    """A byte stream opens mid-frame: Betaflight's port sends its buffer from wherever it begins.
    Here the fragment ends in that VFR_HUD's checksum 0xFE 0xF1, which reads as a MAVLink 1 start
    with a 241-byte payload: its checksum fails, as it does for pymavlink's parser (a BAD_DATA
    other than a bad prefix) on the same bytes. The watcher counts the fragment as garbage, not
    as a bad checksum (the new-user run's "1 bad checksum" on a calm flight), keeps every whole
    frame behind it, and a real bad checksum after the first valid frame is still counted."""
    from pymavlink.dialects.v10 import common as v10

    data = BACKLOG.read_bytes()
    assert data[23:25] == b"\xfe\xf1"  # the fragment's last two bytes: the false start
    sp = FrameSplitter()
    frames = sp.feed(data)
    assert sp.counts.bad_checksum == 0
    assert sp.counts.unknown_id == 0
    assert sp.counts.garbage_bytes == 25
    assert sp.counts.leading_bytes == 25  # the rest of a frame: not damage
    assert sum(len(f.raw) for f in frames) + 25 == len(data)  # every other byte is a whole frame
    # pymavlink rejects the false start too, and from the first whole frame on reads the same frames
    mav = v10.MAVLink(None)
    mav.robust_parsing = True
    reasons = [m.reason for m in (mav.parse_char(bytes([b])) for b in data) if m is not None
               and m.get_type() == "BAD_DATA"]  # fmt: skip
    assert any("prefix" not in r.lower() for r in reasons), reasons
    mav = v10.MAVLink(None)
    again = [m.get_msgbuf() for m in mav.parse_buffer(data[25:]) or []]
    assert [bytes(b) for b in again] == [f.raw for f in frames]
    # as the watcher reads a socket: in pieces
    sp = FrameSplitter()
    pieces = [f for i in range(0, len(data), 7) for f in sp.feed(data[i : i + 7])]
    assert [f.raw for f in pieces] == [f.raw for f in frames]
    assert sp.counts.bad_checksum == 0
    # once in step, a damaged frame is counted as before
    damaged = bytearray(frames[3].raw)
    damaged[8] ^= 0x01
    sp = FrameSplitter()
    sp.feed(data + bytes(damaged) + frames[4].raw)
    assert sp.counts.bad_checksum == 1
    assert sp.counts.leading_bytes == 25  # the damaged frame's bytes are not
    # a datagram has no earlier part: a bad candidate in it is a bad checksum from the start
    sp = FrameSplitter()
    sp.feed(bytes(damaged), datagram=True)
    assert sp.counts.bad_checksum == 1
    sp.feed(frames[4].raw, datagram=True)
    assert sp.counts.leading_bytes == 0  # (nor on a datagram link)


def test_the_rest_of_a_frame_at_a_tcp_streams_start_is_not_a_damaged_stream(tmp_path: Path) -> None:
    """``watch tcp:`` against a server sending Betaflight's own backlog (cut inside a frame):
    status 0, the 25 bytes counted as garbage and as ``leading_bytes``, no "damaged" warning;
    the same with one corrupted frame after the first valid one: status 3 and the warning
    (exit status 3 on every Betaflight TCP connection was the first rule's reading of them)."""
    import threading

    data = BACKLOG.read_bytes()
    whole = FrameSplitter().feed(data)
    damaged = bytearray(whole[3].raw)
    damaged[8] ^= 0x01
    for payload, status in ((data, 0), (data + bytes(damaged) + whole[4].raw, 3)):
        server = socket.create_server((BF.HOST, 0))
        port = server.getsockname()[1]

        def serve(srv: socket.socket = server, out: bytes = payload) -> None:
            with srv, srv.accept()[0] as conn:
                conn.sendall(out)

        t = threading.Thread(target=serve, daemon=True)
        t.start()
        events = tmp_path / f"events{status}.jsonl"
        cmd = [sys.executable, "-m", "pio_inspect.cli", "watch", f"tcp:{BF.HOST}:{port}"]
        cmd += ["--json", str(events), "--quiet", "--idle-exit", "3"]
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        done = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
        t.join(10)
        assert done.returncode == status, done.stderr
        frames = json.loads(events.read_text().splitlines()[-1])["frames"]
        assert frames["garbage_bytes"] >= 25
        assert frames["leading_bytes"] == 25
        assert ("damaged" in done.stderr) == (status == 3), done.stderr


#: The watcher's recording of a ``pio`` flight on Betaflight's SITL (the firmware's MAVLink, 423
#: frames, 38 s): one oscillation from 1.4 s to the end, which the watcher first saw as two onsets
#: (the second at 26 s, when the first episode's view still ended earlier).
PIO_TWO_VIEWS = ROOT / "tests" / "data" / "betaflight_pio_two_views.tlog"


def test_a_second_view_of_the_same_oscillation_is_not_a_second_episode(tmp_path: Path) -> None:
    """At the stream's end both open episodes are measured on all the data kept; the first then
    holds the whole oscillation, and the second was left 33.71-33.71 s, a copy of the first's
    numbers (the live list had two episodes, the recording's analysis one). Its warning is
    retracted now, naming the episode that holds it: live and offline give the same episode."""
    events = tmp_path / "events.jsonl"
    cmd = [sys.executable, "-m", "pio_inspect.cli", "watch", "--replay", str(PIO_TWO_VIEWS)]
    cmd += ["--speed", "0", "--json", str(events), "--quiet"]
    done = subprocess.run(cmd, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=300)
    assert done.returncode == 0
    lines = [json.loads(x) for x in events.read_text().splitlines()]
    assert len([e for e in lines if e["event"] == "pio_onset"]) == 2  # the two views, as live
    summary = lines[-1]
    offline = detect_in_record(read_log(PIO_TWO_VIEWS)).episodes
    assert len(summary["episodes"]) == len(offline) == 1
    (ep,) = summary["episodes"]
    assert ep["start_s"] == pytest.approx(offline[0].start_s, abs=1.0)
    assert ep["end_s"] == pytest.approx(offline[0].end_s, abs=1.0)
    assert all(e["end_s"] > e["start_s"] for e in summary["episodes"])
    assert summary["retracted_warnings"] == [2]
    (end2,) = [e for e in lines if e["event"] == "pio_end" and e.get("episode") == 2]
    assert "the same oscillation as episode 1" in end2["notes"][0]


def test_the_decisions_do_not_depend_on_how_the_link_cuts_the_stream() -> None:
    """The same frames of a Betaflight PIO flight (the firmware's MAVLink, recorded) as one frame
    per read and as 64 frames per read: the same decisions at the same stream times, and the
    same stick sense. The watcher depends on the stream's own clock only. (The stick's sense
    history was thinned by count within each read: its samples, and so when the sense was known,
    depended on how many frames each read held, which on a live link is the host's timing; a
    replay of one flight warned at 30.6 s at full speed and at 25.0 s in real time.)"""
    from test_watch import ListLink

    from pio_inspect.watch import WatchOptions, WatchSession
    from pio_inspect.watch.replay import tlog_entries

    frames = [frame for _, frame in tlog_entries(PIO_TWO_VIEWS)]

    def decisions(per_read: int) -> list[tuple[object, ...]]:
        reads = [b"".join(frames[i : i + per_read]) for i in range(0, len(frames), per_read)]
        events: list[tuple[object, ...]] = []

        def keep(e: object) -> None:
            d = e.to_dict()  # type: ignore[attr-defined]
            if d["event"].startswith("pio_") or d["event"] == "summary":
                events.append(
                    (d["event"], d["detected_at_s"], d.get("episode"), d.get("start_s"),
                     d.get("end_s"), d.get("frequency_rad_s"), d.get("stick_sign"))
                )  # fmt: skip

        WatchSession(ListLink(reads), WatchOptions(), on_event=keep).run()
        return events

    one = decisions(1)
    assert [e for e in one if e[0] == "pio_onset"]  # the PIO is warned of
    assert one[-1][0] == "summary"
    assert one[-1][-1] == -1.0  # Betaflight's stick: forward (high PWM) is nose down
    assert decisions(64) == one
