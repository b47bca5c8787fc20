"""``pio-inspect optimise CONFIG.toml``: the paper's eq. (5), the pilot that maximises crossover.

The optimum is replayed through the simulator (``whatif``) and its verdict is part of the output.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from typing import TYPE_CHECKING, Any

from ..errors import PioInspectError
from . import _output
from .whatif import add_compensator_argument, compensator_names, correctors_for

if TYPE_CHECKING:
    from ..config import ModelConfig
    from ..optimise import OptimiseResult

__all__ = ["build_document", "format_optimise", "register", "run"]


def register(sub: Any) -> None:
    p = sub.add_parser(
        "optimise",
        help="the pilot (and PCD) maximising the loop's crossover under the resonance bound",
        description="Maximise the crossover frequency of the pilot-vehicle loop over the pilot's "
        "Kp, TL, TI, tau (and the PCD's T1, T2 with --free-pcd) under 1.1 < M < 1.25 and "
        "closed-loop stability (the paper's eq. 5; see docs/frequency-domain.md), then replay the "
        "optimum through the simulator.",
    )
    p.add_argument("config", metavar="CONFIG.toml", help="model configuration")
    p.add_argument("--json", metavar="PATH|-", help="write the JSON document (- for stdout)")
    p.add_argument("--free-pcd", action="store_true", help="also optimise the PCD's T1 and T2")
    p.add_argument(
        "--no-pcd", action="store_true", help="optimise without the PCD even if the config has one"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the global search (default 0)")
    p.add_argument("--no-replay", action="store_true", help="skip the simulator replay of the optimum")
    add_compensator_argument(p)
    p.set_defaults(handler=run)


def build_document(
    config: ModelConfig,
    result: OptimiseResult,
    *,
    replay: bool = True,
    compensators: tuple[str, ...] | None = None,
) -> dict[str, Any]:
    """The ``optimise --json`` document; ``compensators`` adds those correctors to the replay of
    the optimum (``--compensator``)."""
    from ..freq.harmonic import predict_limit_cycles
    from ..freq.loop import analyse_loop
    from ..whatif import whatif

    doc: dict[str, Any] = {"file": config.path}
    doc.update(result.to_dict())
    doc["loop"] = result.loop.to_dict()
    # the configuration's own pilot in the same kind of loop (with the configuration's PCD where
    # the optimisation had one in the loop)
    with_pcd = result.pcd is not None and config.pcd is not None
    given = analyse_loop(config, use_pcd=with_pcd)
    doc["config_pilot"] = {
        "pilot": dataclasses.asdict(config.pilot),
        "loop": given.to_dict(),
    }
    best = dataclasses.replace(config, pilot=result.pilot, pcd=result.pcd)
    # harmonic balance with the rate limiter for the optimum (empty lists: no cycle predicted)
    doc["limit_cycles"] = {
        "without_pcd": [c.to_dict() for c in predict_limit_cycles(best, use_pcd=False)],
        "with_pcd": None
        if result.pcd is None
        else [c.to_dict() for c in predict_limit_cycles(best, use_pcd=True)],
    }
    doc["whatif"] = None
    if replay:
        try:
            built, notes = correctors_for(best, compensators)
            doc["whatif"] = whatif(best, compensators=built, notes=notes).to_dict()
        except ValueError as exc:
            raise PioInspectError(f"{config.path}: cannot replay the optimum: {exc}.") from exc
    return doc


def run(args: argparse.Namespace) -> int:
    if args.free_pcd and args.no_pcd:
        raise _output.UsageError("--free-pcd and --no-pcd exclude each other; give one.")
    if args.seed < 0:
        raise _output.UsageError(f"--seed must not be negative, got {args.seed}.")
    _output.check_output_paths(inputs=(args.config,), json=args.json)
    names = compensator_names(getattr(args, "compensator", None))
    from ..config import load_model_config
    from ..optimise import optimise_pilot

    config = load_model_config(args.config)
    result = optimise_pilot(
        config, free_pcd=args.free_pcd, use_pcd=False if args.no_pcd else None, seed=args.seed
    )
    doc = build_document(config, result, replay=not args.no_replay, compensators=names)
    if args.json:
        _output.write_json(doc, args.json)
    if args.json != "-":
        sys.stdout.write(format_optimise(doc))
    return _output.EXIT_OK


def _f(v: Any, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


_UNITS = {"kp": "", "tl_s": " s", "ti_s": " s", "tau_s": " s", "t1_s": " s", "t2_s": " s"}


def _search_lines(doc: dict[str, Any]) -> list[str]:
    """The optimiser's convergence and whether its answer is the only one."""
    from ..optimise import FLAT_TOLERANCE

    gens = doc.get("generations")
    gain = float(doc.get("ridge_gain") or 0.0)
    if doc.get("converged"):
        search = (
            f"search      converged ({gens} generations of differential evolution, then polished; "
            "no better point on the ridge check through the answer)"
        )
    elif doc.get("global_converged", True) and gain > 1e-3:
        search = (
            f"search      NOT converged: the ridge check through the answer still finds a crossover "
            f"{100 * gain:.2g}% higher; the answer is the best found, not shown to be the optimum"
        )
    elif doc.get("global_converged", True):
        search = (
            "search      NOT converged: the exact re-evaluation of the answer differs from the "
            "search's fast grid by more than 1%; the answer is the best found, not shown to be the "
            "optimum"
        )
    else:
        search = (
            f"search      stopped at its limit of {gens} generations before converging; the answer "
            "is the best of the polished candidates and the ridge scan"
        )
    out = [search]
    low = doc.get("crossover_at_lower_gain_rad_s")
    if doc.get("fragile"):
        out.append(
            f"fragile     with Kp 1% lower the crossover is {_f(low, '.4g')} rad/s: |L| has a plateau "
            "near 1 below crossover, so the crossover above holds only at this gain"
        )
    flat = doc.get("flat") or []
    if flat:
        ranges = ", ".join(
            f"{f['parameter'].removesuffix('_s').upper() if f['parameter'] != 'kp' else 'Kp'} "
            f"{f['low']:.3g}-{f['high']:.3g}{_UNITS.get(f['parameter'], '')}"
            for f in flat
        )
        out.append(
            f"not unique  the crossover stays within {100 * FLAT_TOLERANCE:.0f}% of this one for "
            f"{ranges} (Kp at the M bound): the objective is flat there, so other "
            "seeds or starts can give other parameters at nearly the same crossover"
        )
    return out


def format_optimise(doc: dict[str, Any]) -> str:
    """The human-readable summary of ``optimise``."""
    from ..sim.verdict import amplitude_text

    p = doc["pilot"]
    lines = [
        f"file        {_output.terminal_safe(str(doc['file']), 300)}",
        f"pilot       Kp {p['kp']:.4g}  TL {p['tl_s']:.4g} s  TI {p['ti_s']:.4g} s  "
        f"tau {p['tau_s']:.4g} s",
    ]
    pcd = doc["pcd"]
    lines.append(
        "pcd         none"
        if pcd is None
        else f"pcd         T1 {pcd['t1_s']:.4g} s  T2 {pcd['t2_s']:.4g} s  k {pcd['k']:.4g}"
    )
    lines += [
        f"crossover   {_f(doc['crossover_rad_s'], '.4g')} rad/s",
        f"phase margin {_f(doc['phase_margin_deg'], '.3g')} deg",
        f"resonance M {doc['resonance_peak']:.4g}",
        f"stable      {'yes' if doc['stable'] else 'NO'}",
        f"active      {', '.join(doc['active_constraints']) or 'none'}",
    ]
    lines += _search_lines(doc)
    given = doc["config_pilot"]["loop"]
    loop = "with the config's PCD" if given.get("use_pcd") else "without a PCD"
    lines.append(
        f"config's pilot ({loop}): crossover {_f(given['crossover_rad_s'], '.4g')} rad/s, "
        f"M {given['resonance_peak']:.4g}, {'stable' if given['stable'] else 'UNSTABLE'}"
    )
    for key, cycles in doc["limit_cycles"].items():
        if cycles is None:
            continue
        where = key.replace("_", " ")
        if not cycles:
            lines.append(f"limit cycle {where}: none predicted (harmonic balance)")
        for c in cycles:
            lines.append(
                f"limit cycle {where}: {c['frequency_rad_s']:.3g} rad/s, pitch "
                f"{amplitude_text(c['pitch_amplitude_deg'])} "
                f"({'stable' if c['stable'] else 'unstable'})"
            )
    w = doc["whatif"]
    if w is not None:
        for key in ("without_pcd", "with_pcd"):
            v = w.get(key)
            if v is None:
                continue
            lines.append(
                f"replay {key.replace('_', ' ')}: {'PIO' if v['pio'] else 'no PIO'}, "
                f"amplitude {amplitude_text(v['amplitude_deg'])}, "
                f"rate-saturated {100 * v['rate_saturated_fraction']:.0f}%"
            )
        for c in w.get("compensators") or []:
            if c["name"] == "pcd":
                continue
            ratio = c["suppression_ratio"]
            lines.append(
                f"replay with {c['name']}: {'PIO' if c['pio'] else 'no PIO'}, amplitude "
                f"{c['amplitude_deg']:.3g} deg, suppression "
                f"{'n/a' if ratio is None else format(ratio, '.2f')} ({c['label']})"
            )
        if w.get("compensators") and any(c["name"] != "pcd" for c in w["compensators"]):
            lines.append(f"recommended {w.get('best') or 'none'} ({w.get('best_reason')})")
    return "\n".join(lines) + "\n"
