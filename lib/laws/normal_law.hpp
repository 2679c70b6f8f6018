#pragma once
// What a normal contact law row provides (lib/laws/normal_law_registry.hpp lists the rows;
// docs/how-to-add-a-law.md walks through adding one). A row is one struct, say `L`:
//
//   static constexpr std::string_view name;       "rough_hertz": the parameter file's [normal]
//                                                 law, the state files', the DEM's, export's
//   static constexpr std::string_view formula;    one line for messages and docs
//   static constexpr std::array<ParameterSpec, N> parameters;
//                                                 its own parameters beside E (E and ν are the
//                                                 grain's: lib/laws/material_parameters.hpp)
//   static constexpr std::array<EngineExpression, 3> engines;
//                                                 what LAMMPS, LIGGGHTS and YADE can write of it
//   static constexpr bool vectorizable;           closed form without loops: the DEM force loop
//                                                 runs it SIMD (dem_core/system_forces.cpp)
//   static L from(const double* p);               the policy from its N parameters (spec order)
//
//   kernels, stateless, templated on T (Ceres Jet in a fit, double elsewhere); p: the N
//   parameters in spec order; δ: overlap from first touch, F: elastic normal force (≥ 0):
//   template <class T> static T displacement_at_force(const T& F, const T& E_star, const T& R_star, const T* p);
//   template <class T> static T compliance_at_force(const T& F, ...);        dδ/dF
//   template <class T> static T stiffness_at_force(const T& F, ...);         k_n = dF/dδ (0 at F ≤ 0):
//                                                 the linear response's force-matched stiffness
//   template <class T> static T force_at_displacement(const T& delta, ...);  F(δ)
//   template <class T> static T energy_at_displacement(const T& delta, ...); ∫₀^δ F dδ′
//
//   the DEM policy (members, double), one pair at overlap δ > 0:
//   NormalResponse operator()(double delta, double E_star, double R_star) const;  F, k_n, a = k_n/(2E*)
//   double force(δ, E*, R*) const;  double elastic_energy(δ, E*, R*) const;
//   double stiffness_slope(δ, E*, R*) const;   dk_n/dδ (the linear response's Δk_t = 8G*Δa term)
//
// The Mindlin spring (k_t = 8G*a), the Tsuji damping (η_n ∝ √(m* k_n)) and the Coulomb
// limit use the law's a = k_n/(2E*) unchanged (dem_core/contact/hertz_mindlin_contact.hpp).
#include <array>
#include <string_view>

#include "lib/laws/parameter.hpp"

namespace graincal::laws {

// The elastic normal force, the tangent stiffness and the equivalent contact radius of a pair.
struct NormalResponse {
  double force_N = 0, stiffness_N_per_m = 0, contact_radius_m = 0;
};

// One engine's view of a law: whether its deck can write it, and what is written (or why
// not, and what is written instead). `engine` is "lammps" | "liggghts" | "yade".
struct EngineExpression {
  std::string_view engine;
  bool expressible = false;
  std::string_view how;  // expressible: the deck's model; else the reason and the nearest written
};

template <std::size_t N>
constexpr const EngineExpression* find_engine(const std::array<EngineExpression, N>& engines, std::string_view engine) {
  for (const auto& e : engines)
    if (e.engine == engine) return &e;
  return nullptr;
}

}  // namespace graincal::laws
