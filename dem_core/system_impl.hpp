#pragma once
// Internal state of graincal::dem::System (not part of the public API).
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
struct ThreadBuffer {
  std::vector<double> fx, fy, fz, tx, ty, tz;
  std::size_t lo = 0, hi = 0;       // rows i of this thread
  std::size_t touch_hi = 0;         // 1 + largest index written (rows and partners)
  double stress[9] = {};
  std::size_t contacts = 0, sliding = 0;
  double partial = 0;               // scratch for ordered reductions
  std::vector<Candidate> candidates;
};

struct System::Impl {
  PeriodicCell cell;
  Particles p;
  std::vector<Material> materials;
  EngineSettings settings;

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

  int thread_count() const { return int(threads.size()); }
  void setup();                      // validate, masses, dt, thread buffers
  void rebuild();                    // wrap, sort, list, transfer history
  bool needs_rebuild() const;
  void compute_forces(bool commit = true);  // false: no history advance (re-evaluation)
  void half_kick(bool measure_energy);
  void kick_drift();                 // half kick + drift in one pass (same bits)
  void measure_kinetic_energy();
  void step();
  void permute(const std::vector<std::uint32_t>& order);
  PairMaterial pair_material_of(std::size_t i, std::size_t j) const;
  void fill_pair_materials();        // uniform_pair or pair_material (list order)
  void fill_list_owner();            // list_owner from list.begin
  // The constants the kernel uses for list entry q = (i, j) (cold paths: measures).
  PairConstants pair_constants(std::size_t i, std::size_t j, std::size_t q) const;
};

}  // namespace graincal::dem
