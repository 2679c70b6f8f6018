#!/bin/bash
# Side-by-side: GrainCal DEM core vs the peer LAMMPS (shared/bench/lammps/in.dem_bench) on
# the SAME dense state. LAMMPS prepares the 100 kPa packing (its own 50,000 steps) and
# writes it (write_data, added before the timed segment); then both engines time the same
# 2,000 steps of simple shear (γ̇ = 1e-3 /s, dt = 1e-7 s) from that file, without the
# tangential history (a data file does not carry it), on 1 and 2 cores.
# Then (unless --no-scaling) the size scaling of the DEM core on one core, the same 2,000
# sheared steps, as Markdown tables of wall and CPU nanoseconds per particle-step (the
# flatness goal: within 20% across rows from 2,000 to 50,000 spheres):
#   - the committed READY 2,000-sphere 100 kPa state (tests/data/dem/p2000_100kPa.h5, made
#     by `graincal dem prepare`) tiled 1×1×1 … 3×3×3 (2k, 4k, 8k, 16k, 32k, 54k spheres);
#   - LAMMPS' dense 100 kPa state tiled 1×1×1, 1×1×2, 1×2×2, 2×2×2 (11k, 22k, 44k, 88k).
# Tiles are exact periodic packings with identical local structure, so only the size
# changes. bench_dem's own --generate packings are NOT used: below ~10k spheres its
# bench-only compressor does not reach a jammed state (Z 0.4 at 2k).
#   tests/bench/run_dem_vs_lammps.sh BUILD_DIR [WORK_DIR] [--no-scaling] [--phases]
# --phases: also, on the same state, GrainCal's per-thread phase clocks (µs per step, on
# stderr) on 1 and 2 threads, and on 2 threads with one OpenMP region per phase (the
# structure before commit 9cf0976, --fork-join), to see what is serial and what waits.
# Prints one line per run: engine, cores, seconds, CPU seconds, particle-steps/s; then per
# core count the medians over ROUNDS (default 3) interleaved rounds and the ratio per round.
# The scaling rows are medians over ROUNDS passes across all tilings (range in brackets).
# Unattended: about 8 minutes on a quiet 2-core machine (plus LAMMPS' preparation on a first run).
set -euo pipefail
BUILD=${1:?usage: run_dem_vs_lammps.sh BUILD_DIR [WORK_DIR] [--no-scaling]}
SCALING=1
PHASES=0
WORK=$BUILD/dem_vs_lammps
for a in "${@:2}"; do
  if [ "$a" = "--no-scaling" ]; then SCALING=0; elif [ "$a" = "--phases" ]; then PHASES=1; else WORK=$a; fi
done
SHARED=${GRAINCAL_SHARED_DIR:-$(cd "$(dirname "$0")/../../.." && pwd)/shared}
P2000=$(cd "$(dirname "$0")/../data/dem" && pwd)/p2000_100kPa.h5
BENCH=$(cd "$BUILD" && pwd)/bench/bench_dem
[ -x "$BENCH" ] || { echo "build bench_dem first: cmake --build $BUILD --target bench_dem" >&2; exit 1; }
mkdir -p "$WORK" && cd "$WORK"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
if [ ! -f dense_100kPa.data ]; then
  sed 's/^unfix           3$/unfix           3\nwrite_data      dense_100kPa.data/' \
    "$SHARED/bench/lammps/in.dem_bench" > in.dem_bench_dump
  lmp -in in.dem_bench_dump -log log.prepare > /dev/null
fi
# the timed segment of in.dem_bench, read from the written state
sed -n '1,7p' "$SHARED/bench/lammps/in.dem_bench" > in.shear_from_data
cat >> in.shear_from_data <<'LMP'
read_data       dense_100kPa.data
pair_style      granular
pair_coeff      * * hertz/material 5.0e10 0.5 0.12 tangential mindlin NULL 1.0 0.23 damping tsuji
neighbor        2.0e-4 bin
neigh_modify    delay 0 every 1 check yes
timestep        1.0e-7
thermo_style    custom step atoms press pxy cpu
fix             1 all nve/sphere
change_box      all triclinic
fix             4 all deform 1 xy erate 1.0e-3 remap v
thermo          500
run             2000
LMP
n=$(awk '/ atoms$/{print $1; exit}' dense_100kPa.data)
# ROUNDS rounds, each engine and core count once per round, interleaved (LAMMPS 1, ours 1,
# LAMMPS 2, ours 2): this VM's speed drifts by tens of percent within minutes, so a ratio is
# taken within a round and the summary gives the median over rounds.
ROUNDS=${ROUNDS:-3}
RESULTS=$(mktemp)
for r in $(seq 1 "$ROUNDS"); do
  for c in 1 2; do
    if [ $c = 1 ]; then cmd="lmp"; else cmd="mpirun -np 2 lmp"; fi
    out=$($cmd -in in.shear_from_data -log none)
    loop=$(echo "$out" | awk '/^Loop time/{print $4}' | tail -1)
    cpu=$(echo "$out" | awk '/% CPU use/{print $1}' | tail -1 | tr -d %)
    p=$(echo "$out" | awk '$1=="2000"{print $3}' | tail -1)
    echo "round=$r lammps   cores=$c seconds=$loop cpu_use=${cpu}% particle_steps_per_s=$(python3 -c "print(f'{$n*2000/$loop:.3e}')") p_end_Pa=$p"
    ours=$(OMP_WAIT_POLICY=passive "$BENCH" --lammps-data dense_100kPa.data --threads $c --steps 2000 --repeat 3)
    echo "round=$r graincal cores=$c $ours"
    echo "$r $c $loop $(echo "$ours" | python3 -c "import json,sys; print(json.load(sys.stdin)['seconds_median'])")" >> "$RESULTS"
  done
done
python3 - "$RESULTS" <<'PY'
import statistics, sys
rows = [l.split() for l in open(sys.argv[1])]
for c in ("1", "2"):
    lam = [float(r[2]) for r in rows if r[1] == c]
    our = [float(r[3]) for r in rows if r[1] == c]
    ratios = [a / b for a, b in zip(lam, our)]
    print(f"summary cores={c}: LAMMPS median {statistics.median(lam):.3f} s, GrainCal median {statistics.median(our):.3f} s, "
          f"ratio per round {' '.join(f'{x:.2f}' for x in ratios)} -> median {statistics.median(ratios):.2f}x")
PY
rm -f "$RESULTS"
if [ $PHASES = 1 ]; then
  for opt in "--threads 1" "--threads 2" "--threads 2 --fork-join"; do
    echo "graincal phases $opt:"
    OMP_WAIT_POLICY=passive "$BENCH" --lammps-data dense_100kPa.data $opt --steps 2000 --repeat 1 --phases 2>&1 >/dev/null
  done
fi
[ $SCALING = 1 ] || exit 0
echo
rows() {  # JSON lines of bench_dem (ROUNDS per tiling) → one Markdown row per tiling: medians
  python3 -c "
import json, statistics, sys
by = {}
for l in sys.stdin:
    t, j = l.split(' ', 1); d = json.loads(j); by.setdefault(t, []).append(d)
for t, ds in by.items():
    w = [1e9 / d['particle_steps_per_s'] for d in ds]; c = [1e9 / d['particle_steps_per_cpu_s'] for d in ds]
    print('| %d (%s) | %.2f | %.1f (%.1f–%.1f) | %.1f |' % (ds[0]['n'], t, ds[0]['Z'], statistics.median(w), min(w), max(w), statistics.median(c)))
"
}
scaling() {  # $1: bench_dem input options, rest: tilings; ROUNDS passes over all tilings
  local input=$1; shift
  for r in $(seq 1 "$ROUNDS"); do
    for t in "$@"; do
      echo "$t $(OMP_WAIT_POLICY=passive "$BENCH" $input --replicate $t --threads 1 --steps 2000 --repeat 1)"
    done
  done | rows
}
echo "| spheres (p2000_100kPa.h5 tiled) | Z | wall ns / particle-step, median (range) of $ROUNDS | CPU ns / particle-step |"
echo "|---|---|---|---|"
scaling "--state $P2000" 1x1x1 1x1x2 1x2x2 2x2x2 2x2x4 3x3x3
echo
echo "| spheres (LAMMPS' 100 kPa state tiled) | Z | wall ns / particle-step, median (range) of $ROUNDS | CPU ns / particle-step |"
echo "|---|---|---|---|"
scaling "--lammps-data dense_100kPa.data" 1x1x1 1x1x2 1x2x2 2x2x2
