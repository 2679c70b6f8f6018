#!/usr/bin/env bash
# Runs the fit benchmark and its scipy peer on the six bench logs, in one go, and prints
# the speed ratio. usage: tests/bench/run_fit_benchmark.sh [BUILD_DIR] [REPEATS]
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${1:-build}
REPEATS=${2:-20}
LOGS=${GRAINCAL_BENCH_LOGS:-tests/data/bench}
"$BUILD/bench/bench_fit" "$LOGS" "$REPEATS" | tee /tmp/graincal_bench_cpp.txt
/usr/bin/python3 tests/bench/fit_scipy.py "$LOGS" "$REPEATS" | tee /tmp/graincal_bench_scipy.txt
cpp=$(awk '/TOTAL/ {print $4}' /tmp/graincal_bench_cpp.txt)
py=$(awk '/TOTAL/ {print $4}' /tmp/graincal_bench_scipy.txt)
cpp_cpu=$(awk '/TOTAL/ {print $6}' /tmp/graincal_bench_cpp.txt)
py_cpu=$(awk '/TOTAL/ {print $6}' /tmp/graincal_bench_scipy.txt)
awk -v c="$cpp" -v p="$py" 'BEGIN { printf "ratio scipy/graincal = %.1fx wall (graincal %.1f ms, scipy %.1f ms for the six logs, medians)\n", p / c, c, p }'
awk -v c="$cpp_cpu" -v p="$py_cpu" 'BEGIN { printf "ratio scipy/graincal = %.1fx CPU  (graincal %.1f ms, scipy %.1f ms process CPU, medians; repeatable on a loaded machine)\n", p / c, c, p }'
