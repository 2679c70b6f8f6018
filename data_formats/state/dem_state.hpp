#pragma once
// A DEM state as plain arrays in SI units: what a checkpoint must hold for a restart to
// continue bit-identically, and what `graincal dem prepare` hands to the later stages.
// No physics here — the engine (dem_core) fills and reads these arrays; this header only
// says what each array means and its shape. Vectors of 3 are stored flat, xyz per row.
#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace graincal::formats {

struct DemState {
  // --- particles (N) ---
  std::vector<double> position_m;        // 3N, Cartesian, inside or outside the cell
  std::vector<double> velocity_m_s;      // 3N
  std::vector<double> spin_rad_s;        // 3N angular velocity
  std::vector<double> radius_m;          // N
  std::vector<double> density_kg_m3;     // N (true density; any density scaling is in run)
  std::vector<double> E_Pa;              // N or empty (empty: material E in `run`)
  std::vector<double> poisson;           // N or empty
  std::vector<double> mu;                // N or empty
  // --- periodic cell: h = [a b c] with lattice vectors as COLUMNS, row-major 3x3 ---
  std::array<double, 9> cell_m{};
  std::array<double, 3> cell_origin_m{};      // lower corner of the cell
  std::array<double, 9> strain_rate_1_s{};    // cell velocity gradient L, ḣ = L h
  // --- contacts (M) with tangential history ---
  std::vector<std::uint64_t> contact_i, contact_j;  // particle indices, i < j not required
  std::vector<std::int32_t> contact_image;          // 3M: periodic image of j relative to i
  std::vector<double> contact_tangential_m;         // 3M: tangential spring displacement
  // --- time stepping, reproducibility ---
  std::uint64_t step = 0;
  double time_s = 0;
  double dt_s = 0;
  std::uint64_t seed = 0;
  std::string rng_state;  // engine's RNG serialised as text ("" when none in use)
  // --- engine-defined extras that a bit-identical restart needs (e.g. the positions at
  // the last neighbour-list build), and run parameters/statistics ---
  std::map<std::string, std::vector<double>> extra_arrays;
  std::map<std::string, double> run;         // E_Pa, poisson, mu, mu_prep, damping, …
  std::map<std::string, std::string> text;   // statistics_json, provenance, …

  std::size_t particles() const { return radius_m.size(); }
  std::size_t contacts() const { return contact_i.size(); }
  // Throws std::invalid_argument naming the array whose length is inconsistent.
  void check_shapes() const;
};

// HDF5 layout (format "graincal-dem-state", version 1):
//   /particles/{position,velocity,spin} N×3, /particles/{radius,density[,E,poisson,mu]} N
//   /cell/{h,strain_rate} 3×3, /cell/origin 3
//   /contacts/{i,j} M (uint64), /contacts/image M×3 (int32), /contacts/tangential M×3
//   /extra/<name> 1-D double; /run attributes (double): one per `run` entry
//   root attributes: format, version, step, time_s, dt_s, seed, rng_state; /text/<name> strings
void write_dem_state(const std::string& path, const DemState& state);
DemState read_dem_state(const std::string& path);  // errors name the file and the dataset

}  // namespace graincal::formats
