// bench_dem — particle-steps per second of the DEM core on a dense Hertz–Mindlin packing,
// the same segment LAMMPS times in shared/bench/lammps/in.dem_bench (2,000 steps of simple
// shear at γ̇ = 1e-3 /s, dt = 1e-7 s, E 50 GPa, ν 0.12, μ 0.23, e 0.5 Tsuji).
//
//   bench_dem --lammps-data FILE [--threads T] [--steps S] [--repeat R]
//       the state LAMMPS wrote (write_data, atom_style sphere) — the same packing
//   bench_dem --lammps-data FILE --replicate K ...   (or --replicate KXxKYxKZ, e.g. 1x1x2)
//       the same state tiled K×K×K (an exact periodic packing, K³ times as many spheres)
//   bench_dem ... --normal-law rough_hertz --roughness-m D --roughness-force-N F
//       the same segment with the rough-Hertz normal law (its iterative F(δ) per contact)
//   bench_dem --state FILE.h5 [--replicate ...] ...
//       a GrainCal state file (e.g. tests/data/dem/p2000_100kPa.h5, prepared READY by the
//       samples servo): its positions, radii, velocities and cell, without the contact
//       history (as the LAMMPS path), at the bench's material. Tiled, it gives the small and
//       the mid-size rows of the scaling table from one jammed packing.
//   bench_dem --generate N [--threads T] ...
//       its own dense packing: fcc sites (d_max spacing), d uniform 1–2 mm from a seed,
//       compressed by shrinking the cell with damping to ~100 kPa (bench-only helper, not
//       the samples servo). N is rounded to 4 n³.
//   bench_dem ... --phases
//       also the per-thread phase clocks of the timed run() (System::set_phase_timing) on
//       stderr, µs per step: where the wall time goes, what is serial, what is waiting
//   bench_dem ... --isa automatic|avx512|avx2|baseline
//       the force loop's vector path (EngineSettings::force_loop_isa); the JSON's "digest"
//       (FNV-1a of the final positions, velocities and spins) is the same on every path
//   bench_dem ... --fork-join
//       one OpenMP region per phase (EngineSettings::persistent_team = false), the engine's
//       structure before commit 9cf0976, for comparisons on one machine state (same bits)
// Prints one JSON object per run: n, threads, steps, seconds (median of R), particle-steps/s.
#include <omp.h>

#include <algorithm>
#include <cstring>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "data_formats/state/dem_state.hpp"
#include "dem_core/prepare/system_state.hpp"
#include "dem_core/system.hpp"

using namespace graincal::dem;

namespace {

struct State {
  PeriodicCell cell;
  Particles p;
};

// Reads the Atoms (sphere: id type diameter density x y z [ix iy iz]) and Velocities
// sections of a LAMMPS data file with an orthogonal box.
State read_lammps_data(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  State s;
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  std::string line;
  std::size_t n = 0, lineno = 0;
  std::vector<double> d, rho, x, y, z, v[6];
  std::vector<long> ids;
  auto section = [&](const std::string& l) { return l.find_first_not_of(" \t") != std::string::npos && std::isalpha(l[l.find_first_not_of(" \t")]); };
  while (std::getline(in, line)) {
    ++lineno;
    if (line.find("atoms") != std::string::npos && n == 0) n = std::stoul(line);
    for (int k = 0; k < 3; ++k) {
      const char* tag[3] = {"xlo xhi", "ylo yhi", "zlo zhi"};
      if (line.find(tag[k]) != std::string::npos) {
        std::istringstream ss(line);
        ss >> lo[k] >> hi[k];
      }
    }
    if (line.find("xy xz yz") != std::string::npos)
      throw std::runtime_error(path + ":" + std::to_string(lineno) + ": triclinic box not supported by this bench reader");
    const bool atoms = line.rfind("Atoms", 0) == 0, vel = line.rfind("Velocities", 0) == 0;
    if (!atoms && !vel) continue;
    std::getline(in, line);  // blank
    ++lineno;
    std::size_t got = 0;
    while (got < n && std::getline(in, line)) {
      ++lineno;
      if (line.empty() || section(line)) continue;
      std::istringstream ss(line);
      long id;
      if (atoms) {
        int type;
        double dd, rr, a, b, c;
        if (!(ss >> id >> type >> dd >> rr >> a >> b >> c))
          throw std::runtime_error(path + ":" + std::to_string(lineno) + ": expected 'id type diameter density x y z'");
        ids.push_back(id); d.push_back(dd); rho.push_back(rr); x.push_back(a); y.push_back(b); z.push_back(c);
      } else {
        double q[6];
        if (!(ss >> id >> q[0] >> q[1] >> q[2] >> q[3] >> q[4] >> q[5]))
          throw std::runtime_error(path + ":" + std::to_string(lineno) + ": expected 'id vx vy vz wx wy wz'");
        if (v[0].empty()) for (auto& a : v) a.assign(n, 0.0);
        for (int k = 0; k < 6; ++k) v[k][id - 1] = q[k];
      }
      ++got;
    }
  }
  if (n == 0 || d.size() != n) throw std::runtime_error(path + ": no complete Atoms section");
  s.cell = PeriodicCell::cuboid(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
  s.p.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = std::size_t(ids[k] - 1);
    s.p.x[i] = x[k] - lo[0]; s.p.y[i] = y[k] - lo[1]; s.p.z[i] = z[k] - lo[2];
    s.p.radius[i] = 0.5 * d[k];
    s.p.mass[i] = rho[k] * M_PI / 6.0 * d[k] * d[k] * d[k];
    s.p.inertia[i] = 0.4 * s.p.mass[i] * 0.25 * d[k] * d[k];
    if (!v[0].empty()) {
      s.p.vx[i] = v[0][i]; s.p.vy[i] = v[1][i]; s.p.vz[i] = v[2][i];
      s.p.wx[i] = v[3][i]; s.p.wy[i] = v[4][i]; s.p.wz[i] = v[5][i];
    }
  }
  return s;
}

// A GrainCal state file through the engine's own reader (system_from_state): the cell and
// the particles in stable-id order; masses recomputed by the bench's System.
State read_graincal_state(const std::string& path) {
  const System sys = system_from_state(graincal::formats::read_dem_state(path), 1);
  State s;
  s.cell = sys.cell();
  s.cell.velocity_gradient.setZero();
  const Particles& q = sys.particles();
  s.p.resize(q.size());
  for (std::size_t k = 0; k < q.size(); ++k) {
    const std::size_t i = q.id[k];
    s.p.x[i] = q.x[k]; s.p.y[i] = q.y[k]; s.p.z[i] = q.z[k];
    s.p.vx[i] = q.vx[k]; s.p.vy[i] = q.vy[k]; s.p.vz[i] = q.vz[k];
    s.p.wx[i] = q.wx[k]; s.p.wy[i] = q.wy[k]; s.p.wz[i] = q.wz[k];
    s.p.radius[i] = q.radius[k];
  }
  s.p.mass.clear();
  s.p.inertia.clear();
  return s;
}

Material quartz() { return Material{50e9, 0.12, 0.23, 2650.0}; }

// fcc sites at d_max spacing, diameters uniform 1–2 mm, then cell-shrinking compression with
// mass scaling (fast) and viscous-like local damping to p ≈ p_target.
State generate_dense(std::size_t n_target, double p_target, unsigned seed) {
  const int nc = std::max(3, int(std::lround(std::cbrt(double(n_target) / 4.0))));
  const double a = 2.0e-3 * std::sqrt(2.0);
  State s;
  s.cell = PeriodicCell::cuboid(nc * a, nc * a, nc * a);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  for (int i = 0; i < nc; ++i)
    for (int j = 0; j < nc; ++j)
      for (int k = 0; k < nc; ++k)
        for (const auto& b : basis) {
          s.p.x.push_back((i + b[0] + 0.25) * a);
          s.p.y.push_back((j + b[1] + 0.25) * a);
          s.p.z.push_back((k + b[2] + 0.25) * a);
          s.p.radius.push_back(0.5e-3 * (1.0 + U(rng)));
        }
  const std::size_t n = s.p.radius.size();
  s.p.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    s.p.vx[i] = 0.01 * (U(rng) - 0.5); s.p.vy[i] = 0.01 * (U(rng) - 0.5); s.p.vz[i] = 0.01 * (U(rng) - 0.5);
  }
  EngineSettings prep;
  prep.density_scale = 1.0e4;   // quasi-static compression at 100× the step
  prep.local_damping = 0.3;
  prep.contact_damping = true;
  System sys(s.cell, s.p, {quartz()}, prep);
  double eps_rate = 0.2 / (4000 * sys.time_step());  // full rate: −20 % strain in 4000 steps
  for (int it = 0; it < 400; ++it) {
    const double p = sys.measures().mean_stress_Pa;
    const double err = (p_target - p) / p_target;  // > 0: compress further
    const double rate = eps_rate * std::clamp(err, -1.0, 1.0);
    sys.set_velocity_gradient(-rate * Eigen::Matrix3d::Identity());
    sys.run(50);
    if (it > 50 && std::abs(err) < 0.02 && sys.packing_measures().unbalanced_force_ratio < 0.01) break;
  }
  sys.set_velocity_gradient(Eigen::Matrix3d::Zero());
  sys.run(500);
  State out;
  out.cell = sys.cell();
  out.cell.velocity_gradient.setZero();
  out.p = sys.particles();
  out.p.mass.clear();      // recompute at the true density
  out.p.inertia.clear();
  for (auto* v : {&out.p.vx, &out.p.vy, &out.p.vz, &out.p.wx, &out.p.wy, &out.p.wz})
    for (auto& e : *v) e /= 100.0;  // velocities of the unscaled run: u ∝ 1/√m at equal energy
  return out;
}

State replicate(const State& s, const int k[3]) {
  State out;
  out.cell.h = s.cell.h * Eigen::Vector3d(k[0], k[1], k[2]).asDiagonal();
  const std::size_t n = s.p.size();
  out.p.resize(n * k[0] * k[1] * k[2]);
  std::size_t q = 0;
  for (int a = 0; a < k[0]; ++a)
    for (int b = 0; b < k[1]; ++b)
      for (int c = 0; c < k[2]; ++c)
        for (std::size_t i = 0; i < n; ++i, ++q) {
          const Eigen::Vector3d x = Eigen::Vector3d(s.p.x[i], s.p.y[i], s.p.z[i]) +
                                    s.cell.h * Eigen::Vector3d(a, b, c);
          out.p.x[q] = x[0]; out.p.y[q] = x[1]; out.p.z[q] = x[2];
          out.p.vx[q] = s.p.vx[i]; out.p.vy[q] = s.p.vy[i]; out.p.vz[q] = s.p.vz[i];
          out.p.wx[q] = s.p.wx[i]; out.p.wy[q] = s.p.wy[i]; out.p.wz[q] = s.p.wz[i];
          out.p.radius[q] = s.p.radius[i];
          if (!s.p.mass.empty()) { out.p.mass[q] = s.p.mass[i]; out.p.inertia[q] = s.p.inertia[i]; }
        }
  if (s.p.mass.empty()) { out.p.mass.clear(); out.p.inertia.clear(); }  // the System derives them
  return out;
}

// The phase clocks as a Markdown table on stderr: µs per step, wall and CPU per thread.
void print_phases(const PhaseTimes& pt, int repeat_index) {
  const double us = 1e6 / double(std::max(1L, pt.steps));
  const std::size_t T = pt.wall_s.size();
  std::fprintf(stderr, "\nphases, repeat %d: %ld steps, run wall %.1f us/step, process CPU %.1f us/step\n",
               repeat_index, pt.steps, pt.run_wall_s * us, pt.process_cpu_s * us);
  std::fprintf(stderr, "| phase |");
  for (std::size_t t = 0; t < T; ++t) std::fprintf(stderr, " t%zu wall | t%zu CPU |", t, t);
  std::fprintf(stderr, "\n|---|");
  for (std::size_t t = 0; t < T; ++t) std::fprintf(stderr, "---|---|");
  std::fprintf(stderr, "\n");
  double cpu_sum = 0;
  for (int k = 0; k < PhaseTimes::kPhases; ++k) {
    std::fprintf(stderr, "| %s |", PhaseTimes::name(k));
    for (std::size_t t = 0; t < T; ++t) {
      cpu_sum += pt.cpu_s[t][k];
      if (k == PhaseTimes::kWait) std::fprintf(stderr, " %.1f | – |", pt.wall_s[t][k] * us);
      else std::fprintf(stderr, " %.1f | %.1f |", pt.wall_s[t][k] * us, pt.cpu_s[t][k] * us);
    }
    std::fprintf(stderr, "\n");
  }
  std::fprintf(stderr, "CPU outside the phases (waits: spinning, fork/join, sleeping wake-ups): %.1f us/step\n",
               (pt.process_cpu_s - cpu_sum) * us);
}

}  // namespace

// FNV-1a over the bits of the final positions, velocities and spins
std::uint64_t state_digest(const Particles& p) {
  std::uint64_t h = 1469598103934665603ull;
  for (const auto* a : {&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.wx, &p.wy, &p.wz})
    for (double v : *a) {
      std::uint64_t b;
      std::memcpy(&b, &v, 8);
      for (int k = 0; k < 8; ++k) h = (h ^ ((b >> (8 * k)) & 0xffu)) * 1099511628211ull;
    }
  return h;
}

int main(int argc, char** argv) {
  std::string data, state_file;
  std::size_t generate = 0;
  int threads = 1, repeat = 3, tiles[3] = {1, 1, 1};
  long steps = 2000;
  double shear = 1.0e-3, dt = 1.0e-7;
  NormalLawSettings law;
  bool phases = false, fork_join = false;
  ForceLoopIsa isa = ForceLoopIsa::automatic;
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    auto next = [&]() -> std::string {
      if (k + 1 >= argc) { std::cerr << a << " needs a value\n"; std::exit(2); }
      return argv[++k];
    };
    if (a == "--lammps-data") data = next();
    else if (a == "--state") state_file = next();
    else if (a == "--generate") generate = std::stoul(next());
    else if (a == "--replicate") {
      const std::string v = next();
      if (std::sscanf(v.c_str(), "%dx%dx%d", &tiles[0], &tiles[1], &tiles[2]) != 3) tiles[0] = tiles[1] = tiles[2] = std::stoi(v);
    }
    else if (a == "--threads") threads = std::stoi(next());
    else if (a == "--steps") steps = std::stol(next());
    else if (a == "--repeat") repeat = std::stoi(next());
    else if (a == "--shear-rate") shear = std::stod(next());
    else if (a == "--dt") dt = std::stod(next());
    else if (a == "--normal-law") law.kind = normal_law_kind(next());
    else if (a == "--roughness-m") law.roughness_m = std::stod(next());
    else if (a == "--roughness-force-N") law.roughness_force_N = std::stod(next());
    else if (a == "--phases") phases = true;
    else if (a == "--fork-join") fork_join = true;
    else if (a == "--isa") {
      const std::string v = next();
      bool known = false;
      for (ForceLoopIsa c : {ForceLoopIsa::automatic, ForceLoopIsa::avx512, ForceLoopIsa::avx2, ForceLoopIsa::baseline})
        if (v == name(c)) { isa = c; known = true; }
      if (!known) { std::cerr << "--isa: automatic, avx512, avx2 or baseline, got " << v << "\n"; return 2; }
    }
    else { std::cerr << "unknown option " << a << "\n"; return 2; }
  }
  if (int(!data.empty()) + int(!state_file.empty()) + int(generate != 0) != 1) {
    std::cerr << "usage: bench_dem (--lammps-data FILE | --state FILE.h5 | --generate N) [--replicate K|KXxKYxKZ] "
                 "[--threads T] [--steps S] [--repeat R]\n";
    return 2;
  }
  try {
    const auto t0 = std::chrono::steady_clock::now();
    State s = !data.empty()         ? read_lammps_data(data)
              : !state_file.empty() ? read_graincal_state(state_file)
                                    : generate_dense(generate, 1.0e5, 4928459u);
    if (tiles[0] * tiles[1] * tiles[2] > 1) s = replicate(s, tiles);
    const double prep_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::vector<double> times, cpu;
    auto cpu_now = [] {
      timespec t;
      clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
      return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
    };
    double p0 = 0, p1 = 0, z = 0;
    long rebuilds = 0;
    std::uint64_t digest = 0;
    ForceLoopIsa isa_used = isa;
    for (int r = 0; r < repeat; ++r) {
      EngineSettings es;
      es.time_step_s = dt;
      es.threads = threads;
      es.restitution = 0.5;
      es.lammps_tsuji_polynomial = true;  // the peer's damping, same α
      es.normal_law = law;
      es.persistent_team = !fork_join;
      es.force_loop_isa = isa;
      System sys(s.cell, s.p, {quartz()}, es);
      sys.set_phase_timing(phases);
      p0 = sys.measures().mean_stress_Pa;
      Eigen::Matrix3d L = Eigen::Matrix3d::Zero();
      L(0, 1) = shear;  // v_x = γ̇ y, as LAMMPS fix deform xy erate
      sys.set_velocity_gradient(L);
      const auto a = std::chrono::steady_clock::now();
      const double c0 = cpu_now();
      sys.run(steps);
      cpu.push_back(cpu_now() - c0);
      times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count());
      p1 = sys.measures().mean_stress_Pa;
      z = sys.measures().coordination;
      rebuilds = sys.neighbour_rebuilds();
      digest = state_digest(sys.particles());
      isa_used = sys.force_loop_isa();
      if (phases) print_phases(sys.phase_times(), r);
    }
    std::sort(times.begin(), times.end());
    std::sort(cpu.begin(), cpu.end());
    const double med = times[times.size() / 2], cmed = cpu[cpu.size() / 2];
    std::printf("{\"n\": %zu, \"threads\": %d, \"steps\": %ld, \"seconds_median\": %.4f, "
                "\"seconds_min\": %.4f, \"particle_steps_per_s\": %.4e, \"cpu_seconds_median\": %.4f, "
                "\"particle_steps_per_cpu_s\": %.4e, \"p_start_Pa\": %.1f, "
                "\"p_end_Pa\": %.1f, \"Z\": %.3f, \"rebuilds\": %ld, \"prep_s\": %.1f, \"normal_law\": \"%s\", "
                "\"isa\": \"%s\", \"digest\": \"%016llx\", \"state\": \"%s\"}\n",
                s.p.size(), threads, steps, med, times.front(), double(s.p.size()) * steps / med, cmed,
                double(s.p.size()) * steps / cmed, p0, p1, z,
                rebuilds, prep_s, to_string(law.kind), name(isa_used), (unsigned long long)digest, !data.empty() ? data.c_str() : !state_file.empty() ? state_file.c_str() : "generated");
  } catch (const std::exception& e) {
    std::cerr << "bench_dem: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
