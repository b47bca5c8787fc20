"""A rosbag2 folder whose metadata.yaml names files outside it is refused (issue 17, fuzz finding).

Before, ``relative_file_paths: [../elsewhere/secret.db3]`` (or an absolute path) read that other
bag, and the folder's own .db3 was ignored. Now one error names the entry and nothing is read.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from parsers import read_log
from parsers.errors import CorruptLogError
from pio_inspect.cli import main


def _write_bag(folder: Path, n: int, rate_rad_s: float, plugin: StoragePlugin) -> None:
    """A rosbag2 folder of ``n`` sensor_msgs/Imu on /imu, angular_velocity.y = ``rate_rad_s``."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    imu_t = store.types["sensor_msgs/msg/Imu"]
    header_t = store.types["std_msgs/msg/Header"]
    time_t = store.types["builtin_interfaces/msg/Time"]
    quat_t = store.types["geometry_msgs/msg/Quaternion"]
    vec_t = store.types["geometry_msgs/msg/Vector3"]
    with Writer(folder, version=8, storage_plugin=plugin) as w:
        conn = w.add_connection("/imu", "sensor_msgs/msg/Imu", typestore=store)
        for i in range(n):
            ns = 1_700_000_000_000_000_000 + i * 10_000_000
            msg = imu_t(
                header_t(time_t(ns // 10**9, ns % 10**9), "base_link"),
                quat_t(0.0, 0.0, 0.0, 1.0),
                np.zeros(9),
                vec_t(0.0, rate_rad_s, 0.0),
                np.zeros(9),
                vec_t(0.0, 0.0, 9.81),
                np.zeros(9),
            )
            w.write(conn, ns, store.serialize_cdr(msg, "sensor_msgs/msg/Imu"))


def _point_metadata_at(folder: Path, entry: str) -> None:
    meta = folder / "metadata.yaml"
    text = meta.read_text(encoding="utf-8")
    own = next(f.name for f in folder.iterdir() if f.suffix in (".db3", ".mcap"))
    assert text.count(f"- {own}") == 1  # relative_file_paths' one entry
    meta.write_text(text.replace(f"- {own}", f"- {entry}"), encoding="utf-8")


@pytest.fixture(params=[StoragePlugin.SQLITE3, StoragePlugin.MCAP], ids=["db3", "mcap"])
def bags(request: pytest.FixtureRequest, tmp_path: Path) -> tuple[Path, Path]:
    """(the bag folder, another bag's file beside it) with different rates to tell them apart."""
    _write_bag(tmp_path / "bag", 50, 0.1, request.param)
    _write_bag(tmp_path / "other", 80, 0.7, request.param)
    secret = next(f for f in (tmp_path / "other").iterdir() if f.suffix in (".db3", ".mcap"))
    (tmp_path / "elsewhere").mkdir()
    moved = tmp_path / "elsewhere" / f"secret{secret.suffix}"
    secret.rename(moved)
    return tmp_path / "bag", moved


def test_the_untouched_bag_reads(bags: tuple[Path, Path]) -> None:
    folder, _ = bags
    rec = read_log(folder)
    assert rec.signals["pitch_rate"].time_s.size == 50  # the control case: its own 50 messages


def test_a_parent_path_in_metadata_is_refused(bags: tuple[Path, Path]) -> None:
    folder, secret = bags
    entry = f"../elsewhere/{secret.name}"
    _point_metadata_at(folder, entry)
    with pytest.raises(CorruptLogError, match=r"lists '\.\./elsewhere/secret\.(db3|mcap)'"):
        read_log(folder)


def test_an_absolute_path_in_metadata_is_refused(
    bags: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    folder, secret = bags
    _point_metadata_at(folder, str(secret.resolve()))
    assert main(["info", str(folder)]) == 1
    err = capsys.readouterr().err
    assert err.count("pio-inspect: error:") == 1
    assert f"lists '{secret.resolve()}'" in err
    assert "outside the bag's folder" in err
