#pragma once
// graincal::dem::System — the embedded DEM core: Hertz–Mindlin spheres with translation
// and rotation in a periodic, deformable cell driven by a velocity gradient L.
//
// Usage (what prepare/, io/ and the G_max probe build on):
//   Particles p;                       // SoA, SI units, one entry per sphere
//   p.resize(n); p.x[i] = ...; p.radius[i] = ...;   (mass/inertia filled from density)
//   System sys(PeriodicCell::cuboid(L, L, L), std::move(p), {Material{...}}, EngineSettings{});
//   sys.set_velocity_gradient(L);     // e.g. diag(-ε̇) to compress, L(0,1)=γ̇ to shear
//   sys.run(1000);                    // velocity-Verlet steps
//   const StepMeasures& m = sys.measures();   // σ (Love–Weber), p′, Z, ... of the last step
//   PackingMeasures pm = sys.packing_measures(); // + rattler-free Z, unbalanced force, ...
//   auto c = sys.contacts();  sys.set_contacts(c);  // checkpoint / restart of the history
//
// Conventions: SI inside; compression positive for σ and p′ (σ = (1/V) Σ_c f_c ⊗ l_c with
// f_c the force of i on j and l_c = x_j − x_i, so a repulsive contact adds a positive
// normal stress). Velocities v, ω are FLUCTUATIONS relative to the affine field L x
// (PeriodicCell). Particle ORDER changes at every neighbour rebuild (spatial sort);
// `id` is the stable identity (0..n−1 as given to the constructor).
// Determinism: same input, settings and thread count → identical bits.
#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "dem_core/cell/periodic_cell.hpp"
#include "dem_core/contact/normal_law_settings.hpp"

namespace graincal::dem {

// A grain material. Validated at System construction (message names the field).
struct Material {
  double E_Pa = 50.0e9;
  double poisson = 0.12;
  double friction = 0.23;          // Coulomb μ; a contact uses min(μ_i, μ_j)
  double density_kg_m3 = 2650.0;
};

// Instruction set of the force loop's vector paths (chosen once, at construction). Every
// path computes the same IEEE operations in the same order (no FMA, no approximate
// reciprocals), so they give the same bits; `automatic` takes the widest the CPU has.
enum class ForceLoopIsa { automatic, avx512, avx2, baseline };
const char* name(ForceLoopIsa isa);
bool cpu_supports(ForceLoopIsa isa);  // automatic and baseline: always

struct EngineSettings {
  double time_step_s = 0.0;        // 0: dt = dt_safety × Rayleigh dt of the smallest sphere
  double dt_safety = 0.17;
  double skin_m = 0.0;             // Verlet skin; 0: 0.1 × smallest diameter
  double restitution = 0.5;        // viscous damping η ∝ δ^¼ (Tsuji form) that returns e
  bool lammps_tsuji_polynomial = false;  // true: α(e) by the Tsuji polynomial as LAMMPS
                                   // 'damping tsuji' (gives e 0.616 for 0.5: see tsuji_damping.hpp)
  bool contact_damping = true;     // false: purely elastic contacts (energy conserved)
  double tangential_damping_ratio = 1.0;  // η_t = ratio × η_n (LAMMPS 'damping tsuji' with
                                          // 'tangential mindlin NULL 1.0 μ')
  double local_damping = 0.0;      // PFC non-viscous α: F −= α|F| sign(v) per component
  double density_scale = 1.0;      // mass (and inertia) scaling for quasi-static runs
  int threads = 0;                 // OpenMP threads; 0: omp_get_max_threads()
  NormalLawSettings normal_law;    // smooth Hertz (default) or rough Hertz, every pair
  ForceLoopIsa force_loop_isa = ForceLoopIsa::automatic;  // one the CPU lacks: refused
  bool persistent_team = true;     // run() keeps one parallel region for all its steps (two
                                   // spin barriers a step) and fuses each step's closing kick
                                   // with the next one's opening kick; false: one region per
                                   // phase and separate kick passes, as the engine was before
                                   // commit 9cf0976
                                   // (same bits; for comparisons)
};

// Where run() spends its time, per thread and phase (System::set_phase_timing). Wall and
// thread-CPU seconds; `wait` is the rest of the run's wall time: barriers, fork/join, and
// the serial phases of thread 0 seen from the others — the non-parallel share (Amdahl).
// With persistent_team, kick_drift also holds the previous step's closing half kick (one
// pass), and half_kick only that of run()'s last step.
struct PhaseTimes {
  enum Phase { kKickDrift, kSerial, kRebuild, kTouch, kPairs, kReduce, kHalfKick, kWait, kPhases };
  static const char* name(int phase);
  std::vector<std::vector<double>> wall_s, cpu_s;  // [thread][phase]
  double run_wall_s = 0;             // summed over the timed run() calls
  double process_cpu_s = 0;          // all threads, spinning included
  long steps = 0;
};

// Structure of arrays, one entry per sphere. Filled by the caller (positions, radius,
// material index, optional velocities); mass and inertia are computed by the System from
// the material density × density_scale when left empty.
struct Particles {
  std::vector<double> x, y, z;        // m, Cartesian; inside the cell after each rebuild
  std::vector<double> vx, vy, vz;     // m/s, fluctuation relative to L x
  std::vector<double> wx, wy, wz;     // rad/s
  std::vector<double> fx, fy, fz;     // N, contact force of the last evaluation
  std::vector<double> tx, ty, tz;     // N m, contact torque of the last evaluation
  std::vector<double> radius;         // m
  std::vector<double> mass;           // kg
  std::vector<double> inertia;        // kg m² (2/5 m r²)
  std::vector<std::uint16_t> material;  // index into the System's materials
  std::vector<std::uint32_t> id;      // stable identity
  std::size_t size() const { return radius.size(); }
  void resize(std::size_t n);         // every array to n (new entries zero, id = index)
};

// One contact's history, keyed by the stable ids (id_a < id_b); the tangential spring ξ
// is the displacement of b relative to a at the contact, in the current tangent plane.
struct ContactRecord {
  std::uint32_t id_a, id_b;
  double xi_x, xi_y, xi_z;            // m
};

// Accumulated during the force evaluation of every step (cheap).
struct StepMeasures {
  Eigen::Matrix3d stress_Pa = Eigen::Matrix3d::Zero();  // Love–Weber, contacts only
  double mean_stress_Pa = 0;          // p′ = tr σ / 3
  double deviator_stress_Pa = 0;      // q = √(3/2 s:s)
  std::size_t contacts = 0;           // pairs with overlap > 0
  std::size_t sliding_contacts = 0;   // at the Coulomb limit this step
  double coordination = 0;            // Z = 2 C / N (rattlers included)
  double kinetic_energy_J = 0;        // fluctuation KE, translation + rotation
};

struct PackingMeasures {
  StepMeasures step;
  Eigen::Matrix3d kinetic_stress_Pa = Eigen::Matrix3d::Zero();  // (1/V) Σ m u ⊗ u
  double mechanical_coordination = 0; // Z without rattlers (iteratively < 2 contacts removed)
  double rattler_fraction = 0;
  double unbalanced_force_ratio = 0;  // mean |Σ F_i| / mean |f_c|
  double sliding_fraction = 0;        // sliding / contacts
  double solid_fraction = 0;
  double elastic_energy_J = 0;        // normal law ∫F dδ (Hertz: 2/5 F δ) + tangential springs (½ k_t ξ²)
};

class System {
 public:
  System(PeriodicCell cell, Particles particles, std::vector<Material> materials,
         EngineSettings settings = {});
  ~System();
  System(System&&) noexcept;
  System& operator=(System&&) noexcept;

  void run(long steps);               // velocity Verlet, rebuilding neighbours as needed
  void set_velocity_gradient(const Eigen::Matrix3d& L_per_s);
  void set_time_step(double dt_s);
  void set_local_damping(double alpha);
  void set_contact_damping(bool on);

  double time_step() const;
  double rayleigh_time_step() const;  // of the smallest sphere (unscaled density)
  double time() const;                // s since construction
  long steps_done() const;
  const PeriodicCell& cell() const;
  const Particles& particles() const;
  const std::vector<Material>& materials() const;
  const EngineSettings& settings() const;
  ForceLoopIsa force_loop_isa() const;  // the path in use (automatic resolved)
  const StepMeasures& measures() const;     // of the last force evaluation
  PackingMeasures packing_measures() const; // O(N + C), not for every step
  long neighbour_rebuilds() const;
  // Phase clocks for profiling (off by default; on: two clock reads per phase and thread).
  // Turning them on resets the sums.
  void set_phase_timing(bool on);
  PhaseTimes phase_times() const;

  // Contact history for checkpoint/restart: records of every pair in contact.
  std::vector<ContactRecord> contacts() const;
  void set_contacts(const std::vector<ContactRecord>& records);

  // Replace the state (positions/velocities/cell) keeping settings; for restarts and
  // for the samples servo. Forces the neighbour list to rebuild.
  void set_cell(const PeriodicCell& cell);
  Particles& mutable_particles();     // any edit must be followed by invalidate()
  void invalidate();

  // ---- exact restart (checkpoint → restore continues bit-identically) ----
  // Beyond particles, cell and contact history, the next step reads the forces of the last
  // step (first half kick), the neighbour list (its pair order fixes the summation order
  // of the forces) and the non-affine displacement since the list was built (it decides
  // when the next rebuild, with its re-wrap and re-sort, happens). RestartList carries the
  // last two; rows are storage rows (particles().id[row] is the stable id).
  struct RestartList {
    std::vector<std::uint32_t> begin, j, image;  // CSR half list; image code incl. live bit
    std::vector<double> dsx, dsy, dsz;           // per row, m, non-affine since the rebuild
    Eigen::Matrix3d h_at_rebuild = Eigen::Matrix3d::Identity();
  };
  RestartList restart_list() const;
  // Sets everything exactly: `particles` in the storage order of the System that wrote the
  // checkpoint, WITH fx..tz of its last step (mass/inertia recomputed when left empty), the
  // cell (h and L), the contact history by stable id, and the list. No re-wrap, no re-sort,
  // and the forces are not re-evaluated into the dynamics (measures() is refreshed from a
  // side evaluation). Same thread count as the writer → the same bits afterwards.
  void restore(const PeriodicCell& cell, const Particles& particles,
               const std::vector<ContactRecord>& contacts, const RestartList& list);

  struct Impl;  // internal (dem_core/system_impl.hpp)

 private:
  std::unique_ptr<Impl> impl_;
};

// Inertial number I = γ̇ d √(ρ/p′) (GDR MiDi 2004); γ̇ is taken as √(2 D':D') of the
// velocity gradient's symmetric deviator when called with L.
double inertial_number(double shear_rate_per_s, double diameter_m, double density_kg_m3,
                       double pressure_Pa);
double shear_rate(const Eigen::Matrix3d& velocity_gradient);

}  // namespace graincal::dem
