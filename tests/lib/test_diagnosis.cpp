// Diagnosis on virtual-apparatus logs whose effects the log does not declare.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

#include "lib/apparatus/virtual_apparatus.hpp"
#include "lib/diagnosis/diagnosis.hpp"

using namespace graincal;
using namespace graincal::apparatus;
using namespace graincal::diagnosis;

namespace {

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : "+") + x;
  return s.empty() ? "-" : s;
}

double param(const fit::FitSummary& s, const char* name) {
  const auto* p = s.find(name);
  return p ? p->value : std::nan("");
}

void show(const char* label, const Config& c, const DiagnosisResult& r) {
  std::printf("%-28s seed %2llu found %-40s E %.4f -> %.4f  mu %.4f -> %.4f  p0 %.2g p1 %.2g unexpl %d rmse %.4g->%.4g\n", label,
              (unsigned long long)c.seed, joined(r.effects_found).c_str(), param(r.before, "E_Pa") / c.pair.E_Pa,
              param(r.after, "E_Pa") / c.pair.E_Pa, param(r.before, "mu"), param(r.after, "mu"),
              r.steps.front().verdict.p_value, r.steps.back().verdict.p_value, int(r.unexplained_structure),
              r.error_before.rmse_N, r.error_after.rmse_N);
  for (const auto& s : r.steps) {
    std::printf("    step %-22s bic %.1f dBIC %.1f verdict %s p=%.3g :", s.effect_added.c_str(), s.fit.goodness.bic, s.delta_bic,
                s.verdict.verdict(), s.verdict.p_value);
    for (const auto& t : s.verdict.tests) std::printf(" %s=%.2g", t.name.c_str(), t.p_value);
    std::printf("\n");
    for (const auto& t : s.trials)
      std::printf("        try %-22s dBIC %9.1f rho %.3f %s\n", t.effect.c_str(), t.delta_bic, t.max_correlation,
                  t.rejected_because.c_str());
  }
}

}  // namespace

TEST(DiagnosisExplore, Cases) {
  for (std::uint64_t seed = 1; seed <= 1; ++seed) {
    Config c = lbs_normal_test(seed);
    show("clean normal", c, diagnose(simulate_apparatus(c).log));
    Config h = c;
    h.normal.hold_top_s = 120;
    show("clean normal+hold", h, diagnose(simulate_apparatus(h).log));
    Config a = c;
    a.effects.normal_compliance_m_per_N = 3e-8;
    show("normal_compliance", a, diagnose(simulate_apparatus(a).log));
    a = c;
    a.effects.normal_drift_m_per_s = 2e-10;
    show("drift", a, diagnose(simulate_apparatus(a).log));
    a = c;
    a.effects.normal_force_baseline_N = 0.1;
    show("force_offset", a, diagnose(simulate_apparatus(a).log));
    a = h;
    a.effects.creep_law = CreepLaw::logarithmic;
    a.effects.creep_amplitude_m = 30e-9;
    show("creep", a, diagnose(simulate_apparatus(a).log));
    DiagnosisSettings hs;
    hs.base_law = "hertz";
    show("plain hertz (asperity)", c, diagnose(simulate_apparatus(c).log, hs));
    a = c;
    a.disturbances.ripple_amplitude_N = 0.05;
    a.disturbances.ripple_period_s = 40;
    show("ripple", a, diagnose(simulate_apparatus(a).log));
    a = c;
    a.disturbances.step_m = 0.1e-6;
    a.disturbances.step_at_force_N = 4.0;
    show("step", a, diagnose(simulate_apparatus(a).log));
    Config t = lbs_tangential_test(10.0, seed);
    show("clean tangential", t, diagnose(simulate_apparatus(t).log));
    a = t;
    a.effects.tangential_compliance_m_per_N = 2e-7;
    show("tangential_compliance", a, diagnose(simulate_apparatus(a).log));
    a = t;
    a.effects.sled_friction_N = 0.05;
    show("sled_friction", a, diagnose(simulate_apparatus(a).log));
    a = t;
    a.effects.slip_hardening_per_m = 1000;
    show("slip_hardening", a, diagnose(simulate_apparatus(a).log));
  }
}

TEST(DiagnosisExplore, DumpTangential) {
  Config t = lbs_tangential_test(10.0, 1);
  const auto run = simulate_apparatus(t);
  const auto r = diagnose(run.log);
  show("clean tangential", t, r);
  FILE* f = std::fopen("/tmp/diag/tan.txt", "w");
  for (std::size_t i = 0; i < r.time_s.size(); ++i)
    std::fprintf(f, "%g %g %g\n", r.time_s[i], r.force_N[i], r.residual_before_N[i]);
  std::fclose(f);
}

TEST(DiagnosisExplore, NoiselessTangential) {
  Config t = lbs_tangential_test(10.0, 1);
  t.noise = Noise{0.0, 0.0, 0.0, 0.0, 0.0};
  const auto run = simulate_apparatus(t);
  const auto r = diagnose(run.log);
  std::printf("truth ds %g mu %g ; fit ds %g mu %g rmse %g\n", slip_displacement_m(t, 10.0), t.grain.mu,
              param(r.before, "delta_slip_m"), param(r.before, "mu"), r.error_before.rmse_N);
  FILE* f = std::fopen("/tmp/diag/tan0.txt", "w");
  for (std::size_t i = 0; i < r.time_s.size(); ++i)
    std::fprintf(f, "%g %g %g\n", r.time_s[i], r.force_N[i], r.residual_before_N[i]);
  std::fclose(f);
}
