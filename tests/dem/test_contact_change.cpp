// dem_core/prepare/contact_change: a prepared state under another normal law, E or μ.
// References: rough Hertz with δ_r = 0 IS Hertz (lib/laws/rough_hertz.hpp), so the changed
// state must give the Hertz state's pressure; the rough layer only adds compliance, so at the
// same positions the pressure must drop; the Rayleigh step scales as 1/√E at fixed ν and ρ.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "data_formats/state/dem_state.hpp"
#include "dem_core/prepare/contact_change.hpp"
#include "dem_core/prepare/system_state.hpp"

using namespace graincal;
using namespace graincal::dem;

namespace {

formats::DemState committed_state() {
  return formats::read_dem_state(
      (std::filesystem::path(GRAINCAL_SOURCE_DIR) / "tests/data/dem/p500_100kPa.h5").string());
}

NormalLawSettings law(NormalLawSettings::Kind kind, double roughness_m = 0, double force_N = 0.25) {
  NormalLawSettings s;
  s.kind = kind;
  s.roughness_m = roughness_m;
  s.roughness_force_N = force_N;
  return s;
}

// p′ after one step from the changed state (the first step evaluates the law at the
// stored positions).
double pressure_after_one_step(const ContactChange& change) {
  formats::DemState st = committed_state();
  apply_contact_change(st, change);
  System sys = system_from_state(st, 1);
  sys.run(1);
  return sys.packing_measures().step.mean_stress_Pa;
}

}  // namespace

TEST(ContactChange, RoughHertzWithoutRoughnessGivesTheHertzPressure) {
  const double hertz = pressure_after_one_step({law(NormalLawSettings::Kind::hertz), std::nullopt, std::nullopt});
  const double rough0 =
      pressure_after_one_step({law(NormalLawSettings::Kind::rough_hertz, 0.0), std::nullopt, std::nullopt});
  EXPECT_NEAR(hertz, 1e5, 0.02e5);  // the committed state is at 100 kPa
  EXPECT_NEAR(rough0 / hertz, 1.0, 1e-10);
}

TEST(ContactChange, AnAsperityLayerSoftensTheContactsAtTheSamePositions) {
  const double hertz = pressure_after_one_step({law(NormalLawSettings::Kind::hertz), std::nullopt, std::nullopt});
  const double rough =
      pressure_after_one_step({law(NormalLawSettings::Kind::rough_hertz, 50e-9, 0.2), std::nullopt, std::nullopt});
  EXPECT_LT(rough, 0.95 * hertz);
  EXPECT_GT(rough, 0.0);
}

TEST(ContactChange, ANewModulusRescalesTheTimeStepAndANewMuReachesTheMaterials) {
  formats::DemState a = committed_state(), b = committed_state();
  const double E = a.run.at("E_Pa");
  apply_contact_change(a, {std::nullopt, E, std::nullopt});
  apply_contact_change(b, {std::nullopt, 2 * E, 0.05});
  EXPECT_FALSE(a.extra_arrays.count("force_N"));  // the old law's forces are not reused
  const System sa = system_from_state(a, 1), sb = system_from_state(b, 1);
  EXPECT_NEAR(sa.time_step() / sb.time_step(), std::sqrt(2.0), 1e-12);
  for (const Material& m : sb.materials()) {
    EXPECT_DOUBLE_EQ(m.friction, 0.05);
    EXPECT_DOUBLE_EQ(m.E_Pa, 2 * E);
  }
}

TEST(ContactChange, OutOfRangeSettingsAreRefusedByName) {
  formats::DemState st = committed_state();
  auto message = [&](const ContactChange& c) {
    try {
      apply_contact_change(st, c);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message({std::nullopt, -1.0, std::nullopt}).find("E_Pa must be > 0"), std::string::npos);
  EXPECT_NE(message({std::nullopt, std::nullopt, NAN}).find("mu must be >= 0"), std::string::npos);
  EXPECT_NE(message({law(NormalLawSettings::Kind::rough_hertz, 1e-7, 0.0), std::nullopt, std::nullopt})
                .find("roughness_force_N = 0 N is outside"),
            std::string::npos);
}
