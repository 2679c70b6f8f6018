// The law registry: every row builds its law, kinds and names agree, parameters are
// validated with a message, and unknown names list the known ones.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

#include "lib/laws/hertz.hpp"
#include "lib/laws/registry.hpp"

using namespace graincal;
using namespace graincal::laws;


TEST(LawsRegistry, EveryRowBuildsAValidatedLawOfItsKind) {
  std::set<std::string> names;
  LawContext ctx{ContactGeometry(0.72e-3, 0.81e-3, 0.12), 5.0};
  for (const auto& entry : law_registry()) {
    EXPECT_TRUE(names.insert(entry.name).second) << "duplicate " << entry.name;
  }
  // Rows whose parameters we know are built and checked; any other row (added by another
  // unit) must at least reject an empty parameter set with a message naming its law.
  const std::map<std::string, ParameterValues> known = {
      {"hertz", {{"E_Pa", 62e9}}},
      {"hertz_plastic_offset", {{"E_Pa", 62e9}, {"roughness_m", 0.0}}},
      {"mindlin_deresiewicz", {{"mu", 0.21}, {"delta_slip_m", 3.7e-6}}},
  };
  for (const auto& entry : law_registry()) {
    const auto it = known.find(entry.name);
    if (it == known.end()) {
      try {
        entry.factory({}, ctx);
        ADD_FAILURE() << entry.name << " accepted no parameters";
      } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find(entry.name), std::string::npos) << e.what();
      }
      continue;
    }
    const auto law = entry.factory(it->second, ctx);
    EXPECT_STREQ(law->name(), entry.name);
    EXPECT_EQ(law->kind(), entry.kind);
    for (const auto& d : law->parameters()) {
      EXPECT_FALSE(d.unit.empty()) << d.name;
      EXPECT_LT(d.lower, d.upper) << d.name;
      EXPECT_FALSE(d.meaning.empty()) << d.name;
    }
  }
  for (const auto& [name, values] : known) EXPECT_NO_THROW(find_law(name)) << name;
}

TEST(LawsRegistry, LawsEvaluateTheirKernels) {
  LawContext ctx{ContactGeometry(0.72e-3, 0.81e-3, 0.12), 5.0};
  const double E_star = effective_modulus(62e9, 0.12), R_star = ctx.geometry.R_star();
  const auto hertz = make_law("hertz", {{"E_Pa", 62e9}}, ctx);
  EXPECT_NEAR(hertz->force(3e-6), hertz_force(3e-6, E_star, R_star), 1e-12);
  EXPECT_NEAR(hertz->tangent_stiffness(3e-6), 2 * E_star * std::sqrt(R_star * 3e-6), 1e-6);
  // with no offset, the plastic-offset law is Hertz
  const auto hpo = make_law("hertz_plastic_offset", {{"E_Pa", 62e9}, {"roughness_m", 0.0}}, ctx);
  EXPECT_NEAR(hpo->force(3e-6) / hertz->force(3e-6), 1.0, 1e-9);
  const auto md = make_law("mindlin_deresiewicz", {{"mu", 0.21}, {"delta_slip_m", 3.7e-6}}, ctx);
  EXPECT_NEAR(md->tangent_stiffness(0.0), 3 * 0.21 * 5.0 / (2 * 3.7e-6), 1e-6);
  EXPECT_NEAR(md->force(10e-6), 0.21 * 5.0, 1e-12);
}

TEST(LawsRegistry, UnknownLawAndBadParametersSayWhatIsWrong) {
  LawContext ctx;
  try {
    find_law("jkr");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("known laws: hertz"), std::string::npos) << e.what();
  }
  try {
    make_law("hertz", {{"E_Pa", 62e9}, {"youngs", 1.0}}, ctx);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("unknown parameter 'youngs'"), std::string::npos) << e.what();
  }
  try {
    make_law("mindlin_deresiewicz", {{"mu", 0.2}, {"delta_slip_m", 1e-6}}, ctx);  // no normal force
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("normal force"), std::string::npos) << e.what();
  }
}
