#include "lib/calibration/engine_mapping.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <stdexcept>

#include "lib/laws/contact_geometry.hpp"
#include "lib/laws/normal_law_registry.hpp"

namespace graincal::calibration {
namespace {

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace

const char* to_string(Engine e) {
  switch (e) {
    case Engine::lammps: return "lammps";
    case Engine::liggghts: return "liggghts";
    case Engine::yade: return "yade";
  }
  return "?";
}

double pair_equivalent_modulus(double Ei, double Ej) { return 2.0 / (1.0 / Ei + 1.0 / Ej); }

EngineMapping map_to_engine(const formats::DemParams& p, Engine engine, const std::vector<double>& particle_E,
                            std::size_t max_types) {
  EngineMapping m;
  formats::EngineContactLaw& law = m.law;
  law.poisson = p.poisson;
  law.density_kg_m3 = p.density_kg_m3;
  law.mu = p.mu;
  law.mu_prep = p.mu_prep;
  law.restitution = p.damping.restitution;
  law.tangential_damping_ratio = p.damping.tangential_ratio;
  law.local_damping = p.damping.local;
  auto& dev = law.deviations;

  // --- Young's modulus: one value, or types -------------------------------------------
  const bool varies = !particle_E.empty() && *std::max_element(particle_E.begin(), particle_E.end()) >
                                                  *std::min_element(particle_E.begin(), particle_E.end());
  if (engine == Engine::lammps && varies && max_types > 1) {
    const std::size_t n = particle_E.size();
    const std::size_t K = std::min(max_types, n);
    std::vector<std::size_t> order(n);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return particle_E[a] < particle_E[b]; });
    m.particle_type.assign(n, 1);
    std::vector<double> inv_sum(K, 0.0);
    std::vector<std::size_t> count(K, 0);
    for (std::size_t r = 0; r < n; ++r) {
      const std::size_t t = r * K / n;  // equal-count (quantile) bins
      m.particle_type[order[r]] = static_cast<int>(t + 1);
      inv_sum[t] += 1.0 / particle_E[order[r]];
      ++count[t];
    }
    for (std::size_t t = 0; t < K; ++t) law.type_E_Pa.push_back(static_cast<double>(count[t]) / inv_sum[t]);
    dev.push_back("per-particle E (" + std::string(formats::to_string(p.E.kind)) + ", mean " + num(p.E.mean_Pa) +
                  " Pa, std " + num(p.E.std_Pa) + " Pa) -> nearest written: " + std::to_string(K) +
                  " particle types of equal count, each with its bin's harmonic-mean E (" + num(law.type_E_Pa.front()) +
                  " .. " + num(law.type_E_Pa.back()) + " Pa); pairs mixed exactly (E*, G* of the two types)");
  } else {
    const double E = particle_E.empty() ? p.E.mean_Pa
                                        : static_cast<double>(particle_E.size()) /
                                              std::accumulate(particle_E.begin(), particle_E.end(), 0.0,
                                                              [](double s, double e) { return s + 1.0 / e; });
    law.type_E_Pa.push_back(E);
    if (varies || !p.E.is_fixed())
      dev.push_back("per-particle E (" + std::string(formats::to_string(p.E.kind)) + ", mean " + num(p.E.mean_Pa) +
                    " Pa, std " + num(p.E.std_Pa) + " Pa) -> nearest written: one E = " + num(E) +
                    " Pa for every particle" + (particle_E.empty() ? " (the distribution's mean)" : " (harmonic mean)"));
    if (!particle_E.empty()) m.particle_type.assign(particle_E.size(), 1);
  }
  const std::size_t K = law.type_E_Pa.size();
  law.pair_E_Pa.assign(K, std::vector<double>(K, 0.0));
  law.pair_kt_Pa.assign(K, std::vector<double>(K, 0.0));
  for (std::size_t i = 0; i < K; ++i)
    for (std::size_t j = 0; j < K; ++j) law.pair_E_Pa[i][j] = pair_equivalent_modulus(law.type_E_Pa[i], law.type_E_Pa[j]);

  // --- tangential stiffness ------------------------------------------------------------
  const double r = p.tangential.kt_ratio;
  if (std::abs(r - 1.0) > 1e-12) {
    if (engine == Engine::lammps) {
      for (std::size_t i = 0; i < K; ++i)
        for (std::size_t j = 0; j < K; ++j)
          law.pair_kt_Pa[i][j] = r * 8.0 * effective_shear_modulus(law.pair_E_Pa[i][j], p.poisson);
      law.header.push_back("tangential: k_t = " + num(r) + " x 8 G* a, written as the mindlin k_t coefficient " +
                           num(law.pair_kt_Pa[0][0]) + " Pa (LAMMPS multiplies it by a)");
    } else {
      dev.push_back("tangential.kt_ratio = " + num(r) + " (k_t0 / 8 G* a) -> nearest written: Mindlin's k_t = 8 G* a (ratio 1); " +
                    std::string(engine == Engine::liggghts ? "LIGGGHTS' hertz/history" : "YADE's MindlinPhys") +
                    " has no k_t scale, and no Poisson's ratio in (-1, 0.5) reaches this ratio with E* kept");
    }
  }
  // --- normal law: what the engine can write of the file's row ----------------------------
  const laws::NormalLawRow& row = laws::normal_law_row(laws::normal_law_index(p.normal.law));
  if (const laws::EngineExpression* how = row.engine(to_string(engine)); how && !how->expressible) {
    std::string values;
    const auto v = formats::normal_law_values(p.normal);
    for (const auto& spec : row.parameters)  // in the row's order
      values += (values.empty() ? "" : ", ") + std::string(spec.name) + " = " + num(v.at(std::string(spec.name)));
    dev.push_back("normal law " + std::string(row.name) + (values.empty() ? "" : " (" + values + ")") + ": " +
                  std::string(how->how));
  }
  // --- roughness -----------------------------------------------------------------------
  if (p.roughness)
    dev.push_back("roughness " + p.roughness->model + " (" + std::string(laws::kRoughness.name) + " = " +
                  num(p.roughness->plastic_offset_m) +
                  ") -> nearest written: smooth Hertz with the same E (no asperity layer in series)");
  // --- damping -------------------------------------------------------------------------
  if (engine == Engine::liggghts) {
    dev.push_back("damping.restitution = " + num(p.damping.restitution) +
                  " (Tsuji) -> nearest written: coefficientRestitution with LIGGGHTS' own viscoelastic damping "
                  "(same e, a different damping coefficient)");
    if (std::abs(p.damping.tangential_ratio - 1.0) > 1e-12)
      dev.push_back("damping.tangential_ratio = " + num(p.damping.tangential_ratio) +
                    " -> nearest written: LIGGGHTS' tangential damping (on, gamma_t = gamma_n)");
  }
  if (engine == Engine::yade)
    dev.push_back("damping.restitution = " + num(p.damping.restitution) +
                  " (Tsuji viscous) -> nearest written: no viscous contact damping (MindlinPhys betan = betas = 0)");
  if (engine != Engine::yade && p.damping.local > 0)
    dev.push_back("damping.local = " + num(p.damping.local) + " (non-viscous local damping) -> nearest written: none");
  return m;
}

}  // namespace graincal::calibration
