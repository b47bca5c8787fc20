"""The corrector seam: a fifth corrector defined in one module of its own
(tests/lag_prefilter_corrector.py, a first-order lag prefilter) runs in the compiled loop, in the
what-if of ``whatif`` and of ``analyse``, with no other file changed."""

from __future__ import annotations

import dataclasses
import importlib
import json
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from pio_inspect.cli import main
from pio_inspect.config import load_model_config
from pio_inspect.loop import registry
from pio_inspect.sim import kernel as sim_kernel
from pio_inspect.sim import simulate
from pio_inspect.sim.simulate import prepare, run_prepared
from pio_inspect.sim.tasks import Remnant
from pio_inspect.whatif import CORRECTOR_NAMES, build_correctors, parse_corrector_names

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "docs" / "examples" / "paper_uav.toml"
SAMPLE = ROOT / "sample_logs" / "pio_flight.csv"


@pytest.fixture(scope="module")
def lag() -> Iterator[ModuleType]:
    """The fifth corrector's module, registered while this file's tests run."""
    mod = importlib.import_module("lag_prefilter_corrector")
    mod = importlib.reload(mod)  # registers it (again, if an earlier test unregistered it)
    yield mod
    registry.unregister(mod.NAME)


def _linear(config):  # type: ignore[no-untyped-def]
    """The paper's loop with its actuator's limits removed (so the loop is linear)."""
    act = dataclasses.replace(config.actuator, rate_limit_rad_s=None, position_limit_rad=None)
    return dataclasses.replace(config, actuator=act, pcd=None)


def test_the_lag_in_the_loop_is_the_lag_folded_into_the_vehicle(lag: ModuleType) -> None:
    # independent check: a linear loop does not care where the lag sits; with it as an extra pole
    # of the vehicle (no compensator) the pitch must be the same up to the discretisation
    c = _linear(load_model_config(PAPER))
    t = 0.15
    folded = dataclasses.replace(
        c,
        vehicle=dataclasses.replace(
            c.vehicle, den=tuple(np.polymul([t, 1.0], np.asarray(c.vehicle.den, dtype=float)))
        ),
    )
    a = simulate(c, compensator=lag.LagPrefilter(t), duration_s=10.0).pitch_rad
    b = simulate(folded, use_pcd=False, duration_s=10.0).pitch_rad
    plain = simulate(c, use_pcd=False, duration_s=10.0).pitch_rad
    scale = float(np.max(np.abs(b)))
    assert float(np.max(np.abs(a - b))) < 2e-3 * scale
    assert float(np.max(np.abs(a - plain))) > 5e-2 * scale  # the lag does change the loop


def test_its_step_runs_the_same_in_the_compiled_loop_and_in_plain_python(lag: ModuleType) -> None:
    c = load_model_config(PAPER)
    inputs = prepare(
        c,
        compensator=lag.LagPrefilter(0.2),
        duration_s=3.0,
        remnant=Remnant(std_rad=0.002, bandwidth_rad_s=4.0, seed=3),
    )
    assert inputs.step is lag.lag_step
    fast = run_prepared(inputs)
    v = inputs.vehicle
    hist, _ = sim_kernel.run_loop_python(
        inputs.n, inputs.p, inputs.ip, v.phi, v.g0, v.g1, v.cq, v.ct, inputs.target,
        inputs.kpfac, inputs.remnant, inputs.sos, inputs.sos.size // 6, inputs.i_a, inputs.i_b,
        step=inputs.step, cp=inputs.cp,
    )  # fmt: skip
    assert np.array_equal(hist["theta"], fast.pitch_rad)
    assert np.array_equal(hist["pcd"], fast.pcd_out_rad)


def test_the_registry_knows_it_by_name_but_does_not_replay_it_by_default(lag: ModuleType) -> None:
    assert "lag_prefilter" in registry.names()
    assert "lag_prefilter" not in registry.names(default_only=True)
    assert registry.names(default_only=True) == CORRECTOR_NAMES
    assert parse_corrector_names(None) == CORRECTOR_NAMES
    assert parse_corrector_names("all")[-1] == "lag_prefilter"
    built, notes = build_correctors(("lag_prefilter",), load_model_config(PAPER))
    assert notes == ()
    assert built[0].name == "lag_prefilter"
    assert built[0].compensator == lag.LagPrefilter(0.1)
    comp = registry.build_compensator("lag_prefilter:time_constant_s=0.3", registry.LoopSetting())
    assert comp == lag.LagPrefilter(0.3)


def test_whatif_replays_it(lag: ModuleType, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "w.json"
    rc = main(
        ["whatif", str(PAPER), "--compensator", "lag_prefilter", "--json", str(out), "--duration", "20"]
    )
    assert rc == 0
    doc = json.loads(out.read_text())
    runs = {r["name"]: r for r in doc["compensators"]}
    assert set(runs) == {"pcd", "lag_prefilter"}
    direct = simulate(load_model_config(PAPER), compensator=lag.LagPrefilter(0.1), duration_s=20.0)
    assert runs["lag_prefilter"]["amplitude_deg"] == pytest.approx(direct.verdict.amplitude_deg)
    assert runs["lag_prefilter"]["params"] == {"time_constant_s": 0.1}
    assert "lag_prefilter" in capsys.readouterr().out


def test_analyse_replays_it_beside_the_pcd(
    lag: ModuleType, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out, report = tmp_path / "a.json", tmp_path / "a.html"
    args = ["--compensators", "pcd,lag_prefilter", "--json", str(out), "--report", str(report)]
    rc = main(["analyse", str(SAMPLE), *args])
    assert rc in (0, 4)
    w = json.loads(out.read_text())["whatif"]
    assert w["run"] is True
    runs = {r["name"]: r for r in w["compensators"]}
    assert list(runs) == ["pcd", "lag_prefilter"]
    r = runs["lag_prefilter"]
    assert r["label"] == "lag prefilter T 0.1 s"
    assert r["note"] == "a 0.1 s lag ahead of the actuator"
    base = w["baseline"]["amplitude_deg"]
    assert r["suppression_ratio"] == pytest.approx(r["amplitude_deg"] / base, rel=1e-9)
    assert np.isfinite(r["tracking_error_ratio"])
    assert w["best"] in runs or w["best"] is None
    text = capsys.readouterr().out
    assert "lag_prefilter" in text
    assert "lag prefilter T 0.1 s" in report.read_text(encoding="utf-8")  # the report's table


def test_an_unknown_parameter_names_itself(lag: ModuleType) -> None:
    from pio_inspect.loop import CompensatorError

    with pytest.raises(CompensatorError) as err:
        registry.build_compensator("lag_prefilter:tau=0.3", registry.LoopSetting())
    assert err.value.parameter == "tau"
    with pytest.raises(CompensatorError) as err:
        registry.build_compensator("lag_prefilter:time_constant_s=0", registry.LoopSetting())
    assert err.value.parameter == "time_constant_s"


def test_a_module_dropped_into_the_loop_package_is_found_without_an_import(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # the registry's discovery imports every module of pio_inspect.loop: a new file there needs no
    # edit anywhere else (here the package's path gets a temporary folder holding the new module)
    import sys

    import pio_inspect.loop as loop_pkg

    src = (ROOT / "tests" / "lag_prefilter_corrector.py").read_text(encoding="utf-8")
    (tmp_path / "dropped_lag.py").write_text(src.replace('"lag_prefilter"', '"dropped_lag"'))
    monkeypatch.setattr(loop_pkg, "__path__", [*loop_pkg.__path__, str(tmp_path)])
    monkeypatch.setattr(registry, "_DISCOVERED", False)
    try:
        assert "dropped_lag" in registry.names()
        assert "pio_inspect.loop.dropped_lag" in sys.modules
    finally:
        registry.unregister("dropped_lag")
        sys.modules.pop("pio_inspect.loop.dropped_lag", None)
