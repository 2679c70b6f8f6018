#!/bin/bash
# Side-by-side: GrainCal DEM core vs the peer LAMMPS (shared/bench/lammps/in.dem_bench) on
# the SAME dense state. LAMMPS prepares the 100 kPa packing (its own 50,000 steps) and
# writes it (write_data, added before the timed segment); then both engines time the same
# 2,000 steps of simple shear (γ̇ = 1e-3 /s, dt = 1e-7 s) from that file, without the
# tangential history (a data file does not carry it), on 1 and 2 cores.
#   tests/bench/run_dem_vs_lammps.sh BUILD_DIR [WORK_DIR]
# Prints one line per run: engine, cores, seconds, CPU seconds, particle-steps/s.
set -euo pipefail
BUILD=${1:?usage: run_dem_vs_lammps.sh BUILD_DIR [WORK_DIR]}
WORK=${2:-$BUILD/dem_vs_lammps}
SHARED=$(cd "$(dirname "$0")/../../../shared" && pwd)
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
for np in 1 2; do
  if [ $np = 1 ]; then cmd="lmp"; else cmd="mpirun -np 2 lmp"; fi
  out=$($cmd -in in.shear_from_data -log none)
  loop=$(echo "$out" | awk '/^Loop time/{print $4}' | tail -1)
  cpu=$(echo "$out" | awk '/% CPU use/{print $1}' | tail -1 | tr -d %)
  p=$(echo "$out" | awk '$1=="2000"{print $3}' | tail -1)
  echo "lammps   cores=$np seconds=$loop cpu_use=${cpu}% particle_steps_per_s=$(python3 -c "print(f'{$n*2000/$loop:.3e}')") p_end_Pa=$p"
done
for t in 1 2; do
  OMP_WAIT_POLICY=passive "$BENCH" --lammps-data dense_100kPa.data --threads $t --steps 2000 --repeat 3 | sed "s/^/graincal cores=$t /"
done
