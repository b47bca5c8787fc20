"""Is a conditionally stable feasible set at a higher gain ever better? A scan on the optimality test's vehicles.

    python benchmarks/probe_conditional_stability.py

``optimise`` puts ``Kp`` just below the *first* gain at which the resonance peak reaches its bound
(docs/frequency-domain.md): it does not look for a loop that becomes feasible again at a higher
gain (``M`` back under the bound, closed loop stable: a conditionally stable loop). This scans the
six vehicles of tests/test_optimise_optimality.py: for every shape of a grid over the box
(``TL``, ``TI`` 15 values each, ``tau_p`` 5) and 400 gains log-spaced from the first bound to the
box's top (10), it counts the shapes with a gain there that meets eq. (5) (``1.1 <= M <= 1.25``,
stable by the Nyquist count, a crossover), and the best crossover among them, beside the best of
the first interval on the same grid.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from test_optimise_optimality import VEHICLES  # noqa: E402

from pio_inspect.optimise import GAIN_MARGIN, OptimiseBounds, _Evaluator, gain_at_resonance_bound  # noqa: E402


def main() -> int:
    b = OptimiseBounds()
    m_lo, m_hi = b.resonance
    axes = np.meshgrid(
        np.linspace(*b.tl_s, 15), np.linspace(*b.ti_s, 15), np.linspace(*b.tau_s, 5), indexing="ij"
    )
    xs = np.vstack([a.ravel() for a in axes])
    gains = np.geomspace(b.kp[0], b.kp[1], 400)
    print(
        "| vehicle | best crossover, first interval [rad/s] | shapes feasible above the first bound | best crossover there [rad/s] |"
    )
    print("| --- | --- | --- | --- |")
    for name, config in VEHICLES.items():
        ev = _Evaluator(config, None, False, 600)
        l0 = ev.shape_loop(xs)
        k1 = np.minimum(gain_at_resonance_bound(l0, m_hi) * (1.0 - GAIN_MARGIN), b.kp[1])
        wc1, m1, z1 = ev._metrics(k1[:, None] * l0)
        ok1 = (z1 == 0) & (m1 >= m_lo) & (wc1 > 0) & (k1 >= b.kp[0])
        found, best = 0, 0.0
        for i in range(xs.shape[1]):
            above = gains[gains > 1.01 * k1[i]]
            if above.size == 0:
                continue
            wc, m, z = ev._metrics(above[:, None] * l0[i][None, :])
            good = (z == 0) & (m <= m_hi) & (m >= m_lo) & (wc > 0)
            if good.any():
                found += 1
                best = max(best, float(wc[good].max()))
        first = float(wc1[ok1].max()) if ok1.any() else 0.0
        print(f"| {name} | {first:.3f} | {found} of {xs.shape[1]} | {best:.3f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
