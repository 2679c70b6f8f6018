#pragma once
// Input decks for other DEM engines — LAMMPS (pair_style granular), LIGGGHTS (pair_style
// gran) and YADE (a Python script) — written from a contact law ALREADY MAPPED onto what
// the engine can express (lib/calibration/engine_mapping.hpp does the mapping and lists
// every difference). Text only, no physics: numbers are written at %.17g.
//
// Every deck starts with a comment block: where the parameters came from, and for each
// thing the engine cannot express, what the file asks for and the nearest that was written.
// Probes print one parseable line:
//   GRAINCAL_CONTACT Fn_N=… Ft_N=… overlap_m=… shear_m=…           (two-sphere probe)
//   GRAINCAL_GMAX G_Pa=… G_load_Pa=… G_unload_Pa=… p_Pa=… phi=… Z=… gamma=… atoms=…
// and the G_max decks a second line naming the strain path the G belongs to:
//   GRAINCAL_GMAX_MODE simple_shear_xy   G = dσ_xy/dγ_xy      (LAMMPS, YADE)
//   GRAINCAL_GMAX_MODE pure_shear_xy     G = Δ(σ_xx−σ_yy)/(2Δ(ε_xx−ε_yy))   (LIGGGHTS)
// For a state read from a data file the contact history is lost (an engine's data file has
// none): the decks relax the packing at fixed volume first and write the relaxed packing
// (relaxed_data_file, LAMMPS data layout) — the exact state the probe measures, for a
// comparison with GrainCal's linear response on the same state.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace graincal::formats {

// The contact law as one engine is given it. Types are 1-based in the decks; type k here
// is index k-1. pair_* are K×K, symmetric.
struct EngineContactLaw {
  std::vector<double> type_E_Pa;               // per type
  std::vector<std::vector<double>> pair_E_Pa;  // single-material E giving the pair's E* and G*
  std::vector<std::vector<double>> pair_kt_Pa; // LAMMPS mindlin k_t coefficient (k_t = this·a); 0: NULL
  double poisson = 0, density_kg_m3 = 0;
  double mu = 0;
  std::optional<double> mu_prep;
  double restitution = 0.5;
  double tangential_damping_ratio = 1.0;
  double local_damping = 0.0;  // YADE NewtonIntegrator damping (others cannot)
  std::vector<std::string> header;      // provenance lines for the comment block
  std::vector<std::string> deviations;  // "cannot express X; nearest written: Y" lines
};

struct TwoSphereProbe {
  double R1_m = 0, R2_m = 0;  // sphere 1 at the origin, sphere 2 on +z
  double overlap_m = 0;       // δ = R1 + R2 − distance
  double shear_m = 0;         // sphere 2 moved along +x by this, at constant height
  double dt_s = 0;
  std::uint64_t steps = 1000;  // the shear is applied over this many steps
};

// G_max probe on a periodic packing: read from a data file (a DEM state) or generated in
// the deck as an fcc lattice of random diameters compressed to pressure_Pa (press/berendsen).
struct GmaxProbe {
  std::string data_file;                  // empty: generate
  std::vector<int> particle_type;         // N, 1-based (data_file only; empty: all type 1)
  bool data_is_triclinic = false;
  // generation
  int cells = 8;                          // 4·cells³ spheres
  double d_min_m = 1e-3, d_max_m = 2e-3;
  std::uint64_t seed = 4928459;
  double pressure_Pa = 1e5;
  // run
  double dt_s = 0;
  double skin_m = 0;
  double viscous_rate_1_s = 1.07e4;      // fix viscous γ = rate × mean mass (in.gmax3: 0.05 kg/s at 1.5 mm)
  double mean_mass_kg = 0;
  std::uint64_t compress_steps = 30000, damped_steps = 20000, relax_steps = 10000, ramp_steps = 10000;
  double gamma = 1e-6;                    // engineering shear strain of each ramp
  std::string relaxed_data_file = "relaxed.data";  // the relaxed packing, written before the probe
  double yade_local_damping = 0.2;        // YADE: NewtonIntegrator damping of relaxation and probe
};

void write_lammps_two_sphere(const std::string& path, const EngineContactLaw& law, const TwoSphereProbe& probe);
void write_liggghts_two_sphere(const std::string& path, const EngineContactLaw& law, const TwoSphereProbe& probe);
void write_yade_two_sphere(const std::string& path, const EngineContactLaw& law, const TwoSphereProbe& probe);
// LAMMPS: simple shear xy (fix deform xy erate, remap v), data file or generated packing.
void write_lammps_gmax(const std::string& path, const EngineContactLaw& law, const GmaxProbe& probe);
// LIGGGHTS: a data file only, orthogonal box only — its periodic ghosts are lost in a
// triclinic box, so simple shear cannot be written; pure shear in x–y (fix deform x, y
// erate, remap v) is the nearest (the same G for an isotropic sample; a GrainCal
// comparison takes the same combination of its stiffness tensor). Throws otherwise.
void write_liggghts_gmax(const std::string& path, const EngineContactLaw& law, const GmaxProbe& probe);
// YADE: the script reads the data file itself (Python), a periodic Cell of the box,
// simple shear xy by Cell.velGrad (homoDeform moves the particles affinely). One material.
void write_yade_gmax(const std::string& path, const EngineContactLaw& law, const GmaxProbe& probe);

}  // namespace graincal::formats
