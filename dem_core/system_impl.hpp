#pragma once
// Internal state of graincal::dem::System (not part of the public API).
#include <atomic>
#include <chrono>
#include <ctime>
#include <vector>

#include "dem_core/contact/hertz_mindlin_contact.hpp"
#include "dem_core/neighbor/neighbor_list.hpp"
#include "dem_core/system.hpp"

namespace graincal::dem {

// Material constants of a pair: per pair (in list order) when the materials differ, one
// value for all pairs otherwise. damping_E = α² (4/3) E*: η_n = √(damping_E m* a).
struct PairMaterial {
  double E_star, G_star, mu, damping_E;
};

// A touching pair found by the first pass of the force loop.
struct Candidate {
  std::uint32_t i, q;
};

// Per-thread accumulators; thread 0 writes forces straight into the particles' arrays.
// One cache line boundary per buffer (alignas 64): the per-step scalars each thread writes
// (partials, stress, counts, phase clocks) never share a line with another thread's.
struct alignas(64) ThreadBuffer {
  std::vector<double> fx, fy, fz, tx, ty, tz;
  std::size_t lo = 0, hi = 0;       // rows i of this thread (pair loop, kicks, reduction)
  // Partners j ∉ [lo, hi) of this thread's pairs (sorted, distinct): other threads' rows. The
  // thread adds forces on its own rows straight into the particles' arrays and only these
  // into its buffers fx..tz, which the rows' owners add and re-zero (reduce_forces).
  std::vector<std::uint32_t> foreign;
  double stress[9] = {};
  std::size_t contacts = 0, sliding = 0;
  double disp2_partial = 0;         // max |Δs|² of the rows, from the kick-drift
  double energy_partial = 0;        // kinetic energy of the rows, from the closing half kick
  double spin_budget_s = 100e-6;    // SpinBarrier: how long this thread spins before sleeping
  std::vector<Candidate> candidates;
  // phase clocks (System::set_phase_timing): seconds per PhaseTimes phase
  double phase_wall[PhaseTimes::kPhases] = {}, phase_cpu[PhaseTimes::kPhases] = {};
};

// A generation barrier for the persistent team of System::run: spins first (the waits
// inside a step are microseconds, below one futex sleep/wake round trip), then sleeps on
// the futex (C++20 atomic wait) once a wait outlasts an adaptive budget — an oversubscribed
// machine, a descheduled partner. Independent of OMP_WAIT_POLICY (with `passive`, every
// `omp barrier` and every fork of the old one-region-per-phase step slept).
class SpinBarrier {
 public:
  explicit SpinBarrier(int n) : n_(unsigned(n)) {}
  void wait(double& spin_budget_s);  // the calling thread's spin budget (adapted here)
 private:
  alignas(64) std::atomic<unsigned> arrived_{0};
  alignas(64) std::atomic<unsigned> generation_{0};
  unsigned n_;
};

// Phase clocks of one thread: wall (steady clock) and the thread's CPU time, each lap
// charged to a PhaseTimes phase of the buffer. A null buffer: timing off, no clock read.
class PhaseClock {
 public:
  explicit PhaseClock(ThreadBuffer* b) : b_(b) {
    if (b_) { w_ = wall_now(); c_ = thread_cpu_now(); }
  }
  void lap(int phase) {
    if (!b_) return;
    const double w = wall_now(), c = thread_cpu_now();
    b_->phase_wall[phase] += w - w_;
    b_->phase_cpu[phase] += c - c_;
    w_ = w;
    c_ = c;
  }
  static double wall_now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  }
  static double thread_cpu_now() { return cpu_clock(CLOCK_THREAD_CPUTIME_ID); }
  static double process_cpu_now() { return cpu_clock(CLOCK_PROCESS_CPUTIME_ID); }

 private:
  static double cpu_clock(clockid_t id) {
    timespec t;
    clock_gettime(id, &t);
    return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
  }
  ThreadBuffer* b_;
  double w_ = 0, c_ = 0;
};

struct System::Impl {
  PeriodicCell cell;
  Particles p;
  std::vector<Material> materials;
  EngineSettings settings;

  ForceLoopIsa isa = ForceLoopIsa::baseline;  // resolved from settings (never automatic)
  bool uniform_material = true;
  std::vector<double> inv_mass, inv_inertia;
  double dt = 0, dt_rayleigh = 0, skin = 0, r_max = 0, time = 0;
  long steps = 0, rebuilds = 0;
  bool list_valid = false;
  double alpha_n = 0;
  bool affine = false;              // L ≠ 0

  NeighbourList list;
  std::vector<std::uint32_t> list_owner;     // row i of each list entry (flat scans of the list)
  PairMaterial uniform_pair{};               // uniform_material: every pair's constants
  std::vector<PairMaterial> pair_material;   // !uniform_material: per list entry
  Eigen::Matrix3d h_at_rebuild = Eigen::Matrix3d::Identity();
  std::vector<double> dsx, dsy, dsz;  // non-affine displacement since the rebuild
  double max_disp2 = 0;

  std::vector<ContactRecord> pending_history;  // from set_contacts / invalidate
  bool pending_history_set = false;

  std::vector<ThreadBuffer> threads;
  StepMeasures measures;

  bool phase_timing = false;        // set_phase_timing: per-thread phase clocks in run()
  double timed_run_wall = 0, timed_process_cpu = 0;
  long timed_steps = 0;

  int thread_count() const { return int(threads.size()); }
  void setup();                      // validate, masses, dt, thread buffers
  void rebuild();                    // wrap, sort, list, transfer history
  double affine_growth() const;      // bound on the pair-distance change by the cell's strain
  // disp2: max non-affine |Δs|² since the rebuild (run_team inlines the same test)
  bool needs_rebuild(double disp2, double growth) const;
  void compute_forces(bool commit = true);  // false: no history advance (re-evaluation)
  // the pieces of compute_forces, for the persistent team of run():
  void force_rows(int t, bool commit);      // thread t's pairs into its buffer (zeroed here)
  void reduce_forces(int t);                // the other threads' buffers into t's rows
  void finish_force_measures();             // stress, p', q, Z from the threads' sums
  double half_kick_rows(int t, bool measure_energy);  // closing half kick of t's rows
  // opening half kick + drift (after the previous step's closing half kick, in the same
  // pass, when close_previous); max |Δs|²
  double kick_drift_rows(int t, bool close_previous = false);
  void advance_cell();                      // h ← (I + L dt) h after the drift
  void half_kick(bool measure_energy);
  void kick_drift();                 // half kick + drift in one pass (same bits)
  void measure_kinetic_energy();
  void step();                       // one step, one parallel region per phase
  void run_team(long steps);         // `steps` steps in one parallel region (persistent_team)
  void permute(const std::vector<std::uint32_t>& order);
  PairMaterial pair_material_of(std::size_t i, std::size_t j) const;
  void fill_pair_materials();        // uniform_pair or pair_material (list order)
  void fill_list_owner();            // list_owner from list.begin
  void partition_threads();          // rows and foreign partners of each thread (list order)
  // The constants the kernel uses for list entry q = (i, j) (cold paths: measures).
  PairConstants pair_constants(std::size_t i, std::size_t j, std::size_t q) const;
};

}  // namespace graincal::dem
