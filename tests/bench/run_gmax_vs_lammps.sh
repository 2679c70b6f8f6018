#!/usr/bin/env bash
# Time to one sticking G_max on ONE state, side by side (issue 6, "Benchmark"):
#   1. our linear response      bench_gmax STATE --stick --no-probe, LIN_RUNS processes (median)
#   2. our strain probe         bench_gmax STATE --stick (load + unload ramps + no-strain control),
#                               on the same THREADS
#   3. LAMMPS' probe            the deck `graincal export --engine lammps --state STATE` writes
#                               (the in.gmax3 probe: fix deform xy erate, load then unload),
#                               mu_probe 1000 (sliding suppressed), mpirun -np NP, PLUS its
#                               no-strain control run (the same deck with -var gam 1e-30: the same steps, no strain)
# and prints the three times (wall and process CPU), the G values and the two ratios
# (LAMMPS: probe + control against our linear response; our probe against it).
# LAMMPS' time is the sum of the "Loop time" lines of the probe legs (the fixed-volume
# relaxation that precedes them is preparation, not probe, and is left out); its CPU time
# is that of the whole mpirun (relaxation included), so the CPU ratio favours LAMMPS.
# The G values are different strain modes: ours triaxial (G_triaxial) and simple shear
# (C_66, G_linear_xy), LAMMPS simple shear xy on its relaxed packing (a data file carries no
# tangential history, see tests/tools/test_gmax_cross_engine.cpp for the like-for-like check).
#
# Usage: tests/bench/run_gmax_vs_lammps.sh STATE.h5 [BUILD_DIR] [NP] [RAMP_STEPS] [RELAX_STEPS]
#   BUILD_DIR    where bench/bench_gmax and graincal are (default: build)
#   NP           MPI ranks of LAMMPS (default 2)
#   RAMP_STEPS   steps of each probe leg, ours and LAMMPS' (default 10000, in.gmax3's nL)
#   RELAX_STEPS  LAMMPS' fixed-volume relaxation before the probe (default 3000)
# Environment: THREADS (ours, default NP), LIN_RUNS (fresh linear-response processes whose
# median is compared, default 5).
# The state's material must be the one in PARAMS (default: E 50 GPa, ν 0.12, ρ 2650, μ 0.23,
# e 0.5, what the states in tests/data/dem/ were made with); override with
# PARAMS=file.toml. Run it on a quiet machine for figures; on a shared one quote CPU times.
set -euo pipefail
STATE=${1:?usage: run_gmax_vs_lammps.sh STATE.h5 [BUILD_DIR] [NP] [RAMP_STEPS] [RELAX_STEPS]}
BUILD=${2:-build}
NP=${3:-2}
THREADS=${THREADS:-$NP}       # our threads, linear and probe alike
LIN_RUNS=${LIN_RUNS:-5}       # fresh processes for the linear response (median)
RAMP=${4:-10000}
RELAX=${5:-3000}
BENCH="$BUILD/bench/bench_gmax"
GRAINCAL="$BUILD/graincal"
for exe in "$BENCH" "$GRAINCAL"; do [ -x "$exe" ] || { echo "missing $exe (build it first)" >&2; exit 2; }; done
command -v lmp >/dev/null || { echo "lmp not installed" >&2; exit 2; }
# the legs run nH = RAMP/2 steps per LAMMPS run: keep the relaxation's count different
[ "$RELAX" -ne $((RAMP / 2)) ] || { echo "RELAX_STEPS must differ from RAMP_STEPS/2" >&2; exit 2; }
WORK=$(mktemp -d "${TMPDIR:-/tmp}/gmax_vs_lammps.XXXXXX")
trap 'rm -rf "$WORK"' EXIT
if [ -z "${PARAMS:-}" ]; then
  PARAMS="$WORK/p.toml"
  printf 'format = "graincal-dem-params"\nversion = 1\n[material]\nE_Pa = 5e10\npoisson = 0.12\ndensity_kg_m3 = 2650\n[friction]\nmu = 0.23\n[damping]\nrestitution = 0.5\n' > "$PARAMS"
fi
cpu_of() { awk '/^CPU /{print $2 + $3}' "$1"; }   # user + sys of a /usr/bin/time -f record
json() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]))[sys.argv[2]])" "$1" "$2"; }

echo "== state $STATE  ($(date -u +%FT%TZ), load $(cut -d' ' -f1-3 /proc/loadavg))"
echo "-- 1: ours, linear response (--stick), $LIN_RUNS fresh processes, $THREADS threads"
# one G_max per process, as a user runs it; a single wall time on this kind of VM moves by
# ±15% with what ran before (first-touch of fresh memory), so the median of several is used
for k in $(seq "$LIN_RUNS"); do
  "$BENCH" "$STATE" --stick --no-probe --repeat 1 --threads "$THREADS" 2>/dev/null > "$WORK/linear_$k.json"
done
python3 - "$WORK" "$LIN_RUNS" <<'EOF2'
import json, statistics, sys
runs = [json.load(open(f"{sys.argv[1]}/linear_{k}.json")) for k in range(1, int(sys.argv[2]) + 1)]
print("   linear_seconds per process:", " ".join(f"{r['linear_seconds']:.3f}" for r in runs))
best = sorted(runs, key=lambda r: r["linear_seconds"])[len(runs) // 2]   # the median run
json.dump(best, open(f"{sys.argv[1]}/linear.json", "w"))
EOF2
echo "-- 2: ours, strain probe + no-strain control (--stick, $RAMP steps per ramp, $THREADS threads)"
"$BENCH" "$STATE" --stick --repeat 1 --threads "$THREADS" --probe-steps "$RAMP" 2>/dev/null > "$WORK/ours.json"
cat "$WORK/ours.json"

echo "-- 3: LAMMPS, mpirun -np $NP, mu_probe 1000: probe, then the no-strain control"
"$GRAINCAL" export "$PARAMS" --engine lammps --state "$STATE" --out "$WORK/deck" \
  --relax-steps "$RELAX" --ramp-steps "$RAMP" > /dev/null
MPI="env OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 mpirun --oversubscribe -np $NP"
(cd "$WORK/deck" && /usr/bin/time -f "CPU %U %S" -o ../probe.time \
  $MPI lmp -in in.graincal -var mu_probe 1000 -log none -echo none > ../probe.out 2>&1)
(cd "$WORK/deck" && /usr/bin/time -f "CPU %U %S" -o ../control.time \
  $MPI lmp -in in.graincal -var mu_probe 1000 -var gam 1e-30 -log none -echo none > ../control.out 2>&1) || true
legs() {  # sum of the loop times of the probe legs (runs of RAMP/2 steps)
  awk -v n=$((RAMP / 2)) '/^Loop time of/ { if ($9 == n) s += $4 } END { printf "%.4g", s }' "$1"
}
G_LMP=$(grep -o 'GRAINCAL_GMAX .*' "$WORK/probe.out" | tr ' ' '\n' | awk -F= '$1=="G_Pa"{print $2}')
[ -n "$G_LMP" ] || { echo "LAMMPS printed no G; its output:" >&2; tail -30 "$WORK/probe.out" >&2; exit 1; }

T_LIN=$(json "$WORK/linear.json" linear_seconds); C_LIN=$(json "$WORK/linear.json" linear_cpu_seconds)
T_PRB=$(json "$WORK/ours.json" probe_seconds);  C_PRB=$(json "$WORK/ours.json" probe_cpu_seconds)
T_LP=$(legs "$WORK/probe.out"); T_LC=$(legs "$WORK/control.out")
C_LP=$(cpu_of "$WORK/probe.time"); C_LC=$(cpu_of "$WORK/control.time")
python3 - "$T_LIN" "$C_LIN" "$T_PRB" "$C_PRB" "$T_LP" "$T_LC" "$C_LP" "$C_LC" "$G_LMP" "$WORK/linear.json" "$NP" "$WORK/ours.json" <<'EOF'
import json, sys
tl, cl, tp, cp, tlp, tlc, clp, clc, g_lmp = map(float, sys.argv[1:10])
o = json.load(open(sys.argv[10])); np_ = sys.argv[11]; pr = json.load(open(sys.argv[12]))
print(f"{'method':44s} {'wall s':>9s} {'CPU s':>9s}  G")
print(f"{'ours, linear response (--stick), median':44s} {tl:9.3f} {cl:9.3f}  G_triaxial {o['G_linear_Pa']/1e6:.4g} MPa, G_xy (C66) {o['G_linear_xy_Pa']/1e6:.4g} MPa")
print(f"{'ours, strain probe + control (--stick)':44s} {tp:9.3f} {cp:9.3f}  G_triaxial {pr['G_probe_Pa']/1e6:.4g} MPa")
print(f"{'LAMMPS probe legs + control legs, np ' + np_:44s} {tlp + tlc:9.3f} {clp + clc:9.3f}  G_xy {g_lmp/1e6:.4g} MPa (probe {tlp:.3f} s + control {tlc:.3f} s)")
print(f"ratio ours probe / ours linear : wall {tp/tl:.2f}x  CPU {cp/cl:.2f}x   (goal >= 10)")
print(f"ratio LAMMPS / ours linear     : wall {(tlp+tlc)/tl:.2f}x  CPU {(clp+clc)/cl:.2f}x   (goal >= 20; CPU: whole mpirun incl. relaxation)")
print(f"factorisation {o['stick_factorisation_s']:.3g} s, nnz(L) {o['factor_nonzeros']/1e6:.3g} M "
      f"(supernodal storage {o['factor_entries']/1e6:.3g} M), {o['factor_flops']/1e9:.3g} Gflop; dofs {o['dofs']}")
EOF
