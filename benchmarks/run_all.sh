#!/usr/bin/env bash
# Run every speed benchmark, one after another (each prints its own ratios). --quick: short forms.
set -uo pipefail
cd "$(dirname "$0")/.."
export PYTHONPATH="${PYTHONPATH:+$PYTHONPATH:}$(pwd)"
quick=0; [ "${1:-}" = "--quick" ] && quick=1
run() { echo; echo "=== python $*"; python3 "$@" || echo "(benchmark $1 failed with status $?)"; }
if [ "$quick" = 1 ]; then
  run benchmarks/bench_sim.py --quick
  run benchmarks/bench_tlog.py --hours 0.25 --no-10h
  run benchmarks/bench_dataflash.py --hours 0.25
  run benchmarks/bench_csv.py --hours 0.25
  run benchmarks/bench_mcap.py --minutes 10 --skip-mcap-ros2
  run benchmarks/bench_freq.py
  run benchmarks/bench_batch.py --logs 4 --duration 30
  run benchmarks/bench_startup.py --hours 0.25 --repeat 1
  run benchmarks/bench_correctors.py --repeat 1
  run benchmarks/bench_pilot_fallback.py --repeat 1
  run benchmarks/bench_watch.py --hours 0.25
else
  run benchmarks/bench_sim.py
  run benchmarks/bench_tlog.py
  run benchmarks/bench_dataflash.py
  run benchmarks/bench_csv.py
  run benchmarks/bench_mcap.py
  run benchmarks/bench_freq.py
  run benchmarks/bench_batch.py
  run benchmarks/bench_startup.py
  run benchmarks/bench_correctors.py
  run benchmarks/bench_pilot_fallback.py
  run benchmarks/bench_watch.py
fi
