#pragma once
// How a GrainCal DEM parameter file maps onto another engine's contact law, and every
// way it cannot: the physics behind `graincal export` (the deck text is
// data_formats/params/engine_decks.hpp).
//
// Same law in all three engines (checked against lib/laws by tests/tools/test_export_engines):
//   F_n = 4/3 E* √R* δ^{3/2},  k_t = 8 G* a,  a = √(R* δ)
//   LAMMPS  pair_style granular, hertz/material E e ν: E_eff = [(1−ν_i²)/E_i + (1−ν_j²)/E_j]⁻¹
//           = our E*; `tangential mindlin NULL` gives k_t = 8 G_eff a with our G*; a number
//           k_t there is a coefficient in Pa, k_t = k_t·a, so a ratio r is written exactly
//           as r·8 G*. Damping tsuji from e (as the DEM core).
//   LIGGGHTS pair_style gran model hertz tangential history: Y*, G* as ours, k_t = 8 G* a;
//           no k_t ratio, no Tsuji damping (its own viscoelastic form from e).
//   YADE    Ip2_FrictMat_FrictMat_MindlinPhys + Law2_ScGeom_MindlinPhys_Mindlin: E* as
//           ours, k_s = 4 a G/(2−ν) = 8 G* a for one material; no k_t ratio; viscous
//           contact damping not written (local damping in NewtonIntegrator is).
// The normal law: each row of lib/laws/normal_law_registry.hpp says per engine whether the
// deck can write it (hertz: all three) and, when not, why and what is written instead (smooth
// Hertz with the same E); that line goes into `deviations`.
// A pair of types i, j of one ν is written as ONE equivalent modulus E_ij = 2/(1/E_i + 1/E_j)
// (harmonic mean): E_ij/(2(1−ν²)) is the pair's E* and E_ij/(4(1+ν)(2−ν)) its G*, both exact.
// A per-particle E becomes K types (quantile bins of the particles' E; each type gets its
// bin's harmonic mean) — the nearest a per-type engine can write; said in `deviations`.
#include <cstddef>
#include <string>
#include <vector>

#include "data_formats/params/dem_params.hpp"
#include "data_formats/params/engine_decks.hpp"

namespace graincal::calibration {

enum class Engine { lammps, liggghts, yade };
const char* to_string(Engine engine);

double pair_equivalent_modulus(double E_i, double E_j);

struct EngineMapping {
  formats::EngineContactLaw law;
  std::vector<int> particle_type;  // N, 1-based; empty when there are no particles
};

// particle_E: one E per particle (a state's, or drawn from the file's distribution), or
// empty (two-sphere probe, generated packing): then one type with the distribution's mean.
// max_types bounds K for LAMMPS; LIGGGHTS and YADE decks get one type here.
EngineMapping map_to_engine(const formats::DemParams& params, Engine engine, const std::vector<double>& particle_E,
                            std::size_t max_types = 8);

}  // namespace graincal::calibration
