// Normal-test effects against closed forms written out here, their Jets against finite
// differences, a static stack fitted with FitProblem against the virtual apparatus, and
// the registry table.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "lib/apparatus/virtual_apparatus.hpp"
#include "lib/effects/asperity_layer.hpp"
#include "lib/effects/creep.hpp"
#include "lib/effects/displacement_drift.hpp"
#include "lib/effects/force_offset.hpp"
#include "lib/effects/normal_base.hpp"
#include "lib/effects/normal_compliance.hpp"
#include "lib/effects/registry.hpp"

using namespace graincal;
using namespace graincal::effects;

namespace {
const double kNu = 0.12, kR = 0.72e-3 * 0.81e-3 / (0.72e-3 + 0.81e-3);
// Hertz written out: δ = (3F/(4E*√R))^{2/3}, E* = E/(2(1−ν²)).
double hertz_delta(double F, double E) {
  const double Es = E / (2 * (1 - kNu * kNu));
  return std::pow(3 * F / (4 * Es * std::sqrt(kR)), 2.0 / 3.0);
}
Row contact_row(double F, double carried, double t) {
  Row r;
  r.kind = RowKind::contact;
  r.x = F;
  r.carried = carried;
  r.t = t;
  return r;
}
template <class M>
double at(const M& m, const double* p, const Row& r, const Data& d) {
  return m.eval(p, Point<double>{r.x, r.carried, 0.0, 0.0, &r, &d});
}
}  // namespace

TEST(EffectsNormal, EachLayerAddsItsClosedForm) {
  Data d;
  d.holds = {{100.0, 160.0}, {300.0, 330.0}};
  const HertzBase h{kNu, kR};
  const Row r = contact_row(4.0, 6.0, 320.0);
  const double E = 62e9, dc = 2e-6;
  {
    const double p[] = {E, dc};
    EXPECT_NEAR(at(h, p, r, d), dc + hertz_delta(4.0, E), 1e-15);
  }
  {
    const double p[] = {E, dc, 0.45e-6, 0.25};  // the layer crushed to the largest force carried, 6 N
    EXPECT_NEAR(at(AsperityLayer<HertzBase>{h}, p, r, d), dc + hertz_delta(4.0, E) + 0.45e-6 * (1 - std::exp(-6.0 / 0.25)), 1e-15);
  }
  {
    const double p[] = {E, dc, 3e-8};
    EXPECT_NEAR(at(NormalCompliance<HertzBase>{h}, p, r, d), dc + hertz_delta(4.0, E) + 3e-8 * 4.0, 1e-15);
  }
  {
    const double p[] = {E, dc, 2e-10};
    EXPECT_NEAR(at(DisplacementDrift<HertzBase>{h}, p, r, d), dc + hertz_delta(4.0, E) + 2e-10 * 320.0, 1e-15);
  }
  {
    const double p[] = {E, dc, 0.1};
    EXPECT_NEAR(at(ForceOffset<HertzBase>{h}, p, r, d), dc + hertz_delta(3.9, E), 1e-15);
    Row free = r;
    free.kind = RowKind::free;
    EXPECT_DOUBLE_EQ(at(ForceOffset<HertzBase>{h}, p, free, d), 0.1);  // the cell reads its zero error
  }
  {
    const double p[] = {E, dc, 30e-9, 10.0};
    // first hold complete (60 s), second 20 s in
    const double creep = 30e-9 * (std::log(1 + 60.0 / 10) + std::log(1 + 20.0 / 10));
    EXPECT_NEAR(at(Creep<HertzBase>{h}, p, r, d), dc + hertz_delta(4.0, E) + creep, 1e-15);
  }
}

TEST(EffectsNormal, JetDerivativesMatchFiniteDifferences) {
  Data d;
  d.holds = {{0.0, 50.0}};
  const Row r = contact_row(0.5, 0.6, 40.0);  // low force: every term matters
  using S = Creep<NormalCompliance<AsperityLayer<HertzBase>>>;
  const S s{{{HertzBase{kNu, kR}}}};
  const double p[] = {62e9, 2e-6, 0.4e-6, 0.3, 2e-8, 20e-9, 8.0};
  using J = ceres::Jet<double, 7>;
  J pj[7];
  for (int i = 0; i < 7; ++i) pj[i] = J(p[i], i);
  const J v = s.eval(pj, Point<J>{J(r.x), J(r.carried), J(0), J(0), &r, &d});
  for (int i = 0; i < 7; ++i) {
    double a[7], b[7];
    std::copy(p, p + 7, a);
    std::copy(p, p + 7, b);
    const double h = 1e-6 * std::abs(p[i]);
    a[i] -= h, b[i] += h;
    const double fd = (at(s, b, r, d) - at(s, a, r, d)) / (2 * h);
    EXPECT_NEAR(v.v[i], fd, 1e-5 * std::abs(fd) + 1e-24) << "parameter " << i;
  }
}

TEST(EffectsNormal, StaticStackRecoversFrameComplianceFromTheVirtualApparatus) {
  apparatus::Config c = apparatus::lbs_normal_test(2);
  c.noise = apparatus::Noise{0.0, 0.0, 0.0, 0.0, 0.0};
  c.effects.normal_compliance_m_per_N = 4e-8;
  const auto run = apparatus::simulate_apparatus(c);
  auto data = std::make_shared<Data>();
  std::vector<fit::Sample> samples;
  double carried = 0;
  for (std::size_t i = 0; i < run.log.rows(); ++i) {
    carried = std::max(carried, run.log.normal_force_N[i]);
    if (run.log.normal_force_N[i] < 0.05) continue;
    data->rows.push_back(contact_row(run.log.normal_force_N[i], carried, run.log.time_s[i]));
    data->rows.back().y = run.log.normal_disp_m[i];
    fit::Sample s;
    s.x = data->rows.back().x;
    s.y = data->rows.back().y;
    s.sigma = 1e-9;
    s.group = int(data->rows.size() - 1);
    samples.push_back(s);
  }
  using Stack = NormalCompliance<AsperityLayer<HertzBase>>;
  LayerModel<Stack, 5> model{Stack{{HertzBase{kNu, kR}}}, data};
  std::vector<fit::FitParameterSpec> specs = {{"E_Pa", "Pa", 50e9, 1e9, 1e12, 1e9},
                                              {"contact_disp_m", "m", 2e-6, -1e-3, 1e-3, 1e-6},
                                              {"plastic_offset_m", "m", 0.3e-6, 0, 1e-5, 1e-6},
                                              {"soft_start_force_N", "N", 0.5, 1e-3, 10, 1},
                                              {"normal_compliance_m_per_N", "m/N", 1e-9, 0, 1e-6, 1e-8}};
  const auto s = fit::FitProblem<LayerModel<Stack, 5>>(model, specs, samples).solve({});
  EXPECT_NEAR(s.parameters[0].value / c.pair.E_Pa, 1.0, 1e-4);
  EXPECT_NEAR(s.parameters[4].value / 4e-8, 1.0, 1e-3);
  EXPECT_NEAR(s.parameters[2].value / c.grain.plastic_offset_m, 1.0, 1e-3);
}

TEST(EffectsRegistry, NamesAreUniqueAndTheRequiredOnesAreThere) {
  std::set<std::string> names;
  for (const auto& e : effect_registry()) EXPECT_TRUE(names.insert(e.name).second) << e.name;
  for (const char* n : {"normal_compliance", "tangential_compliance", "displacement_drift", "force_offset", "asperity_layer",
                        "sled_friction", "slip_hardening", "creep"})
    EXPECT_TRUE(names.count(n)) << n;
  try {
    find_effect("thermal_ghost");
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("normal_compliance"), std::string::npos);
  }
}

TEST(EffectsRegistry, FactoriesAddTheirParametersWithSaneRanges) {
  Data d;
  d.max_force_N = 10;
  d.rows.push_back(contact_row(1.0, 1.0, 0));
  const auto base = erase(HertzBase{kNu, kR});
  for (const auto& e : effect_registry()) {
    const EffectInstance inst = e.factory(base, d);
    ASSERT_TRUE(inst.layer) << e.name;
    EXPECT_EQ(inst.layer->parameter_count(), 2 + int(inst.parameters.size())) << e.name;
    for (const auto& p : inst.parameters) {
      EXPECT_LT(p.lower, p.upper) << p.name;
      EXPECT_LT(p.plausible_low, p.plausible_high) << p.name;
      EXPECT_LE(p.plausible_high, std::max(std::abs(p.lower), std::abs(p.upper))) << p.name;
      EXPECT_FALSE(p.why.empty()) << p.name;
    }
  }
  // creep needs holds, drift a branch where force falls: both say why not here
  EXPECT_FALSE(find_effect("creep").factory(base, d).not_applicable.empty());
  EXPECT_FALSE(find_effect("displacement_drift").factory(base, d).not_applicable.empty());
}

// On the bench's sensors (0.02 N, 0.01 µm steps) every effect's plausible range is the
// number docs/methods.md gives with its source; the same Data in other units (force ×
// 10^k, displacement × 10^m, steps with them) gives every start, bound, scale and range
// multiplied by the power its unit implies (dimensional analysis), so the same fitted
// value in the new units gets the same verdict.
namespace {
Data bench_like(double f, double d) {
  Data data;
  data.max_force_N = 10 * f;
  data.force_resolution_N = 0.02 * f;
  data.disp_resolution_m = 0.01e-6 * d;
  data.force_sigma_N = 0.006 * f;
  data.disp_sigma_m = 0.003e-6 * d;
  data.rows.push_back(contact_row(0.1 * f, 0.1 * f, 0));
  data.rows.back().y = 2e-6 * d;
  data.rows.push_back(contact_row(10 * f, 10 * f, 1));
  data.rows.back().y = 7.8e-6 * d;
  return data;
}
// The power of 10^k (force) and 10^m (displacement) a unit carries.
std::pair<double, double> powers_of(const std::string& unit) {
  if (unit == "N") return {1, 0};
  if (unit == "m" || unit == "m/s") return {0, 1};
  if (unit == "m/N") return {-1, 1};
  if (unit == "1/m") return {0, -1};
  if (unit == "s") return {0, 0};
  ADD_FAILURE() << "no powers known for unit " << unit;
  return {0, 0};
}
}  // namespace

TEST(EffectsRegistry, OnTheBenchThePlausibleRangesAreTheDocumentedOnes) {
  const Data data = bench_like(1, 1);
  const auto base = erase(HertzBase{kNu, kR});
  struct Documented {
    const char* effect;
    std::size_t parameter;
    double low, high;
  };
  for (const Documented& doc : std::vector<Documented>{{"normal_compliance", 0, 1e-10, 2e-7},
                                                       {"displacement_drift", 0, 1e-12, 2e-9},
                                                       {"force_offset", 0, 2e-3, 0.5},
                                                       {"asperity_layer", 0, 5e-9, 5e-6},
                                                       {"asperity_layer", 1, 0.011, 3.0},
                                                       {"creep", 0, 5e-10, 1e-6},
                                                       {"creep", 1, 0.05, 1e4},
                                                       {"tangential_compliance", 0, 1e-10, 1e-6},
                                                       {"sled_friction", 0, 5e-3, 0.5},
                                                       {"slip_hardening", 0, 10, 5000}}) {
    const auto p = find_effect(doc.effect).factory(base, data).parameters.at(doc.parameter);
    EXPECT_NEAR(p.plausible_low / doc.low, 1.0, 1e-12) << doc.effect << " " << p.name;
    EXPECT_NEAR(p.plausible_high / doc.high, 1.0, 1e-12) << doc.effect << " " << p.name;
  }
}

TEST(EffectsRegistry, EveryParameterScalesWithTheLogsUnits) {
  const auto base = erase(HertzBase{kNu, kR});
  const Data reference = bench_like(1, 1);
  for (const auto& [k, m] : std::vector<std::pair<int, int>>{{-6, 0}, {0, -3}, {-9, -3}, {3, 3}}) {
    const Data scaled = bench_like(std::pow(10.0, k), std::pow(10.0, m));
    for (const auto& e : effect_registry()) {
      const auto a = e.factory(base, reference).parameters;
      const auto b = e.factory(base, scaled).parameters;
      ASSERT_EQ(a.size(), b.size()) << e.name;
      for (std::size_t i = 0; i < a.size(); ++i) {
        const auto [pk, pm] = powers_of(a[i].unit);
        const double factor = std::pow(10.0, pk * k + pm * m);
        const std::string what = std::string(e.name) + " " + a[i].name + " at 1e" + std::to_string(k) + " N, 1e" +
                                 std::to_string(m) + " m";
        for (const auto& [x, y] : std::vector<std::pair<double, double>>{{a[i].initial, b[i].initial},
                                                                          {a[i].lower, b[i].lower},
                                                                          {a[i].upper, b[i].upper},
                                                                          {a[i].scale, b[i].scale},
                                                                          {a[i].plausible_low, b[i].plausible_low},
                                                                          {a[i].plausible_high, b[i].plausible_high}})
          EXPECT_NEAR(y / factor, x, 1e-12 * std::abs(x)) << what;
      }
    }
  }
}
