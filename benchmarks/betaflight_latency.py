"""Where the watcher's time goes on Betaflight's SITL: one recorded PIO flight, four streams.

    python benchmarks/betaflight_latency.py FLIGHT_DIR [FLIGHT_DIR ...]

A FLIGHT_DIR is what ``tests/test_watch_betaflight.py`` keeps of a flight (pytest's
``--basetemp`` keeps it): ``rec.tlog``, the watcher's recording of the firmware's MAVLink, and
``truth.npz``, what the physics bridge fed the SITL (host time, pitch, pitch stick). Each flight
is replayed through the watcher (``WatchSession`` on a replay at full speed, which sees each
frame once, in order, as a link delivers it) four times, all on the recording's stream clock:

- ``link``: the recording itself (the SITL's telemetry as it arrived);
- ``fed at link times``: the fed pitch and stick sampled at the recording's own ATTITUDE and
  RC_CHANNELS_RAW times (the link's sampling without the firmware's 0.1 deg, its other messages
  and its order of sending: it should give about the link's result);
- ``fed at 8.3 / 4.5 Hz``: at the rates Betaflight's telemetry table gives on a flight
  controller whose telemetry task runs its 50 Hz schedule (ATTITUDE every 6th call, RC every
  11th);
- ``fed at 50 Hz``: both at 50 Hz (what a fast link would give of the same flight).

Printed per flight: the streams' rates and gaps, the offline episodes of the recording (the
reference is its first episode's start), and per stream the watcher's first onset of that
episode (time, rule), its latency after the reference start in seconds and in cycles of the
reference's frequency, the stick's sense, and
the offline episodes of that stream. ``--sense`` gives the watcher the stick's sense from the
first sample (what the sense's estimate costs); ``--base PATH`` runs another checkout's watcher
(its ``pio_inspect``) in place of this one, for a before/after.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Stream:
    """One stream of a flight: ATTITUDE (boot time [s], pitch [rad]) and RC (boot time [s],
    channel 2 [us])."""

    name: str
    att: tuple[np.ndarray, np.ndarray]
    rc: tuple[np.ndarray, np.ndarray]


def _read_link(rec: Path) -> tuple[Stream, float]:
    """The recording's ATTITUDE and RC_CHANNELS_RAW, and the offset host - boot [s] (the least
    arrival minus ``time_boot_ms``: a frame that came at once)."""
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(rec))
    att: list[tuple[float, float, float]] = []
    rc: list[tuple[float, float]] = []
    while (m := log.recv_match()) is not None:
        if m.get_type() == "ATTITUDE":
            att.append((m._timestamp, m.time_boot_ms / 1000.0, m.pitch))
        elif m.get_type() == "RC_CHANNELS_RAW":
            rc.append((m.time_boot_ms / 1000.0, float(m.chan2_raw)))
    a = np.array(att)
    r = np.array(rc)
    offset = float(np.min(a[:, 0] - a[:, 1]))
    return Stream("link", (a[:, 1], a[:, 2]), (r[:, 0], r[:, 1])), offset


def _fed(truth: Path, offset: float, name: str, att_t: np.ndarray, rc_t: np.ndarray) -> Stream:
    """The fed pitch and stick at the given boot times [s]."""
    tr = np.load(truth)
    host = np.asarray(tr["t_s"], dtype=float)
    pitch = np.interp(att_t + offset, host, tr["pitch_rad"])
    stick = np.round(np.interp(rc_t + offset, host, tr["stick_us"]))
    return Stream(name, (att_t, pitch), (rc_t, stick))


def _grid(t0: float, t1: float, rate_hz: float) -> np.ndarray:
    return t0 + np.arange(math.floor((t1 - t0) * rate_hz) + 1) / rate_hz


def _write(stream: Stream, offset: float, path: Path) -> Path:
    """The stream as a Betaflight-like tlog: MAVLink 1 from system 0, component 200, a HEARTBEAT
    (quadrotor, generic autopilot, armed in ACRO) every second, each frame stamped at the host
    time it was made."""
    from pymavlink.dialects.v10 import common as v10

    mav = v10.MAVLink(None, srcSystem=0, srcComponent=200)
    t_att, pitch = stream.att
    t_rc, stick = stream.rc
    rows: list[tuple[float, int, bytes]] = []
    for t, p in zip(t_att, pitch, strict=True):
        ms = round(t * 1000.0)
        rows.append((t, 1, mav.attitude_encode(ms, 0.0, float(p), 0.0, 0.0, 0.0, 0.0).pack(mav)))
    for t, s in zip(t_rc, stick, strict=True):
        ch = (1500, int(s), 1500, 1500, 2000, 1500, 1500, 1500)
        rows.append((t, 2, mav.rc_channels_raw_encode(round(t * 1000.0), 0, *ch, 255).pack(mav)))
    for t in np.arange(float(t_att[0]) - 0.05, float(t_att[-1]), 1.0):
        rows.append((t, 0, mav.heartbeat_encode(2, 0, 192, 1, 4).pack(mav)))
    rows.sort(key=lambda r: (r[0], r[1]))
    with path.open("wb") as out:
        for t, _, frame in rows:
            out.write(round((t + offset) * 1e6).to_bytes(8, "big") + frame)
    return path


def _rates(stream: Stream) -> str:
    parts = []
    for label, (t, _) in (("ATTITUDE", stream.att), ("RC", stream.rc)):
        dt = np.diff(t)
        parts.append(
            f"{label} {t.size / (t[-1] - t[0]):.2f} Hz (gaps median {np.median(dt):.3f} s, "
            f"p95 {np.percentile(dt, 95):.3f}, max {dt.max():.3f})"
        )
    return "; ".join(parts)


def _watch(tlog: Path, sense: float | None) -> tuple[list[object], float | None]:
    """The watcher's onsets on a replay of ``tlog`` and its final stick sense."""
    from pio_inspect.watch import ReplayLink, WatchEvent, WatchOptions, WatchSession, live

    if sense is not None:  # the sense given from the first sample (as if it were known)

        def given(self: live.LiveDetector, now: float) -> None:
            self.stick_sign = sense

        live.LiveDetector._update_sign = given  # type: ignore[method-assign]
    events: list[WatchEvent] = []
    link = ReplayLink(tlog, speed=0)
    WatchSession(link, WatchOptions(), on_event=events.append).run()
    link.close()
    onsets = [e for e in events if e.event == "pio_onset"]
    summary = [e for e in events if e.event == "summary"]
    sign = summary[-1].data.get("stick_sign") if summary else None
    return onsets, None if sign is None else float(sign)  # type: ignore[arg-type]


def _offline(tlog: Path) -> list[tuple[float, float, float]]:
    from parsers import read_log
    from pio_inspect.detect import detect_in_record

    return [(e.start_s, e.end_s, e.frequency_rad_s) for e in detect_in_record(read_log(tlog)).episodes]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("flights", nargs="+", type=Path, help="flight directories (rec.tlog, truth.npz)")
    ap.add_argument("--sense", type=float, default=None, help="give the watcher this stick sense")
    ap.add_argument("--base", type=Path, default=None, help="another checkout's watcher")
    ap.add_argument("--streams", default="link,times,firmware,50", help="which streams")
    ap.add_argument("--keep", type=Path, default=None, help="keep each stream's tlog here")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(args.base.resolve() if args.base else ROOT))
    which = set(args.streams.split(","))
    for flight in args.flights:
        link, offset = _read_link(flight / "rec.tlog")
        t0, t1 = float(link.att[0][0]), float(link.att[0][-1])
        streams = [link] if "link" in which else []
        if "times" in which:
            streams.append(
                _fed(flight / "truth.npz", offset, "fed at link times", link.att[0], link.rc[0])
            )
        if "firmware" in which:
            streams.append(
                _fed(
                    flight / "truth.npz",
                    offset,
                    "fed at 8.3 / 4.5 Hz",
                    _grid(t0, t1, 50.0 / 6.0),
                    _grid(t0 + 0.01, t1, 50.0 / 11.0),
                )
            )
        if "50" in which:
            streams.append(
                _fed(
                    flight / "truth.npz",
                    offset,
                    "fed at 50 Hz",
                    _grid(t0, t1, 50.0),
                    _grid(t0 + 0.01, t1, 50.0),
                )
            )
        ref = _offline(flight / "rec.tlog")
        print(f"== {flight}")
        print(f"   link: {_rates(link)}")
        print(
            f"   offline episodes of the recording: {[(round(a, 2), round(b, 2), round(w, 3)) for a, b, w in ref]}"
        )
        if not ref:
            continue
        start, end, w = ref[0]  # the PIO's start: the recording's first episode
        period = 2 * math.pi / w
        with tempfile.TemporaryDirectory() as tmp:
            for k, s in enumerate(streams):
                keep = args.keep or Path(tmp)
                keep.mkdir(parents=True, exist_ok=True)
                # the link is the recording itself; the others are written as Betaflight packs them
                tlog = (
                    flight / "rec.tlog"
                    if s is link
                    else _write(s, offset, keep / f"{flight.name}_{k}.tlog")
                )
                onsets, sign = _watch(tlog, args.sense)
                own = _offline(tlog)
                # the first warning of that episode (its onset from before its end)
                first = next(
                    (e for e in onsets if e.data["start_s"] <= end + 3.0),  # type: ignore[attr-defined, operator]
                    None,
                )
                if first is None:
                    said = "no onset"
                else:
                    at = first.detected_at_s  # type: ignore[attr-defined]
                    rule = first.data.get("rule")  # type: ignore[attr-defined]
                    lat = at - start
                    said = f"onset at {at:6.2f} s ({rule}), {lat:5.2f} s = {lat / period:4.2f} cycles"
                print(
                    f"   {s.name:20} {said}; sense {sign}; its offline episodes "
                    f"{[(round(a, 2), round(b, 2), round(fw, 3)) for a, b, fw in own]}"
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
