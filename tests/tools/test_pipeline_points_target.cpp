// graincal pipeline with a measured G_max–p′ target ([target] kind = "points",
// data_formats/pipeline_config/pipeline_config.hpp) end to end on a small run (two logs,
// 200 spheres, two pressures, no rough rerun, no band): the comparison in pipeline.json must
// use those points — G_target at each sample's p′ is the log–log interpolation of the points
// (computed here), the errors and exponents follow from it, and a Hardin target with its
// default constants would give other numbers. The report is then rendered in headless
// Chromium: its five sections, every figure drawn (the screenshot is not blank).
#include <unistd.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>
#include <vector>

#include "tests/test_data.hpp"
#include "tests/tools/chromium.hpp"
#include "tests/tools/run_command.hpp"

namespace fs = std::filesystem;

namespace {

const fs::path kLogs = fs::path(GRAINCAL_SOURCE_DIR) / "examples/pipeline/logs";

// A kinked measured curve (n = 0.51 below 150 kPa, 0.78 above), well below Hardin's round
// sand (by 35–40 % at these samples' e), so that interpolating the right segment matters and
// neither a single power law nor the Hardin default reproduces it.
const std::vector<double> kP_kPa = {50, 150, 400}, kG_MPa = {40, 70, 150};

// Log–log interpolation between the points, extrapolation along the end segments.
double target_G_Pa(double p_Pa) {
  const double p = p_Pa / 1e3;
  std::size_t k = 1;
  while (k + 1 < kP_kPa.size() && kP_kPa[k] < p) ++k;
  const double t = std::log(p / kP_kPa[k - 1]) / std::log(kP_kPa[k] / kP_kPa[k - 1]);
  return 1e6 * std::exp(std::log(kG_MPa[k - 1]) + t * (std::log(kG_MPa[k]) - std::log(kG_MPa[k - 1])));
}

nlohmann::json read_json(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

}  // namespace

TEST(PipelinePointsTarget, TheComparisonUsesTheMeasuredPointsAndTheReportRenders) {
  const fs::path work = fs::temp_directory_path() / ("graincal_pipeline_points_target_" + std::to_string(::getpid()));
  fs::remove_all(work);
  fs::create_directories(work);
  const fs::path cfg = work / "points.toml", out = work / "out";
  std::ofstream(cfg) << "[logs]\nfiles = [\"" << (kLogs / "normal/PX-N01.csv").string() << "\", \""
                     << (kLogs / "tangential/PX-T05.csv").string() << "\"]\n"
                     << "[target]\nkind = \"points\"\nname = \"measured bender elements (test)\"\n"
                     << "p_kPa = [50, 150, 400]\nG_MPa = [40, 70, 150]\n"
                     << "[dem]\npressures_kPa = [100, 250]\nparticles = 200\nseed = 5\nthreads = 1\n"
                     << "max_steps = 100000\nattempts = 2\ngas_strain_per_step = 6e-5\n"
                     << "[calibration]\nmax_evaluations = 8\nrough_dem = false\n[uncertainty]\ndraws = 0\n";
  const auto r = graincal::testing::run_graincal("pipeline " + cfg.string() + " --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = read_json(out / "pipeline.json");
  EXPECT_EQ(j["target"]["kind"], "points");
  EXPECT_EQ(j["target"]["name"], "measured bender elements (test)");
  EXPECT_FALSE(j["target"].contains("hardin"));
  // "every number is in pipeline.json": the points compared with, as the Hardin target's A, B,
  // n are (any array in [target] holding the three G values, in Pa or MPa)
  std::function<bool(const nlohmann::json&)> holds_points = [&](const nlohmann::json& v) {
    if (v.is_array() && v.size() == kG_MPa.size()) {
      bool pa = true, mpa = true;
      for (std::size_t k = 0; k < v.size(); ++k) {
        const double x = v[k].is_number() ? v[k].get<double>() : NAN;
        pa = pa && std::abs(x - kG_MPa[k] * 1e6) < 1e-3;
        mpa = mpa && std::abs(x - kG_MPa[k]) < 1e-9;
      }
      if (pa || mpa) return true;
    }
    if (v.is_structured())
      for (const auto& e : v)
        if (holds_points(e)) return true;
    return false;
  };
  EXPECT_TRUE(holds_points(j["target"])) << "pipeline.json does not record the target's points: " << j["target"].dump();

  const auto& sm = j["gmax"]["smooth_hertz_mindlin"];
  ASSERT_EQ(sm["p_Pa"].size(), 2u);
  std::vector<double> p(2), Gs(2), Gt(2);
  for (std::size_t k = 0; k < 2; ++k) {
    p[k] = sm["p_Pa"][k].get<double>();
    Gs[k] = sm["G_sim_Pa"][k].get<double>();
    Gt[k] = sm["G_target_Pa"][k].get<double>();
    EXPECT_NEAR(p[k] / (k == 0 ? 100e3 : 250e3), 1.0, 0.01) << "the sample's p' is the configured pressure";
    EXPECT_NEAR(Gt[k] / target_G_Pa(p[k]), 1.0, 1e-9) << "G_target at p' " << p[k] << " Pa is not the points' value";
    // and not what Hardin's default (A 6908, B 2.17, n 0.5) would give at the sample's e
    const double e = sm["void_ratio"][k].get<double>();
    const double hardin = 6908 * (2.17 - e) * (2.17 - e) / (1 + e) * std::sqrt(p[k] / 1e3) * 1e3;
    EXPECT_GT(std::abs(std::log(Gt[k] / hardin)), 0.2) << "indistinguishable from the Hardin default";
  }
  // the two pressures sit on the two segments: 100 kPa on 50–150, 250 kPa on 150–400
  EXPECT_NEAR(Gt[0] / 1e6, 40 * std::pow(100.0 / 50.0, std::log(70.0 / 40.0) / std::log(3.0)), 0.02 * 57);
  EXPECT_NEAR(Gt[1] / 1e6, 70 * std::pow(250.0 / 150.0, std::log(150.0 / 70.0) / std::log(400.0 / 150.0)), 0.02 * 104);
  const double rms = std::sqrt((std::pow(std::log(Gs[0] / Gt[0]), 2) + std::pow(std::log(Gs[1] / Gt[1]), 2)) / 2);
  EXPECT_NEAR(sm["rms_log_error"].get<double>(), rms, 1e-9);
  const double n_target = std::log(Gt[1] / Gt[0]) / std::log(p[1] / p[0]);
  EXPECT_NEAR(sm["n_target"].get<double>(), n_target, 1e-9);
  // the nominal exponent of a points target: the least-squares slope through the points
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t k = 0; k < 3; ++k) {
    const double x = std::log(kP_kPa[k] / 100.0), y = std::log(kG_MPa[k]);
    sx += x, sy += y, sxx += x * x, sxy += x * y;
  }
  EXPECT_NEAR(sm["n_target_nominal"].get<double>(), (3 * sxy - sx * sy) / (3 * sxx - sx * sx), 1e-9);
  const auto& loop = j["sample_scale_loop"];
  EXPECT_NEAR(loop["error_before"].get<double>(), rms, 1e-9);
  EXPECT_NEAR(loop["n_target"].get<double>(), n_target, 1e-9);
  // every other comparison in the file is against the same target values
  for (const auto* c : {&j["gmax"]["smooth_E_calibrated"], &loop["rough_calibrated"], &loop["rough_with_measured_roughness"]}) {
    ASSERT_TRUE(c->is_object());
    for (std::size_t k = 0; k < 2; ++k) EXPECT_NEAR((*c)["G_target_Pa"][k].get<double>(), Gt[k], 1e-6 * Gt[k]);
    double s = 0;
    for (std::size_t k = 0; k < 2; ++k)
      s += std::pow(std::log((*c)["G_sim_Pa"][k].get<double>() / Gt[k]), 2);
    EXPECT_NEAR((*c)["rms_log_error"].get<double>(), std::sqrt(s / 2), 1e-9);
  }
  // the smooth E-only calibration: G ∝ E^{2/3} at fixed contact forces, so its optimum is
  // ln E = ln E0 − (3/2) mean ln(G_sim/G_target), clamped to the grain tests' E range (one
  // normal test here: ±20 % of its E)
  const double E0 = j["params"]["E_mean_Pa"].get<double>();
  const auto& cal_E = j["gmax"]["smooth_E_calibration"]["parameters"][0];
  EXPECT_NEAR(cal_E["lower"].get<double>() / (0.8 * E0), 1.0, 1e-12);
  EXPECT_NEAR(cal_E["upper"].get<double>() / (1.2 * E0), 1.0, 1e-12);
  const double E_opt = std::clamp(E0 * std::exp(-0.75 * (std::log(Gs[0] / Gt[0]) + std::log(Gs[1] / Gt[1]))),
                                  cal_E["lower"].get<double>(), cal_E["upper"].get<double>());
  EXPECT_NEAR(cal_E["value"].get<double>() / E_opt, 1.0, 0.01);

  // --- the report as Chromium renders it
  GRAINCAL_REQUIRE_PEER("chromium");
  const std::string dom = graincal::test::chromium_dom(out / "index.html");
  ASSERT_NE(dom.find("</html>"), std::string::npos) << dom.substr(0, 2000);
  std::vector<std::string> titles;
  const std::regex h2("<h2[^>]*>([^<]*)</h2>");
  for (auto it = std::sregex_iterator(dom.begin(), dom.end(), h2); it != std::sregex_iterator(); ++it)
    titles.push_back((*it)[1].str());
  EXPECT_EQ(titles, (std::vector<std::string>{"Summary", "Grain tests: fits and diagnosis",
                                              "Contact stiffness from the grain tests", "G_max - p' against the target",
                                              "Contacts in the DEM samples"}));
  EXPECT_NE(dom.find("measured bender elements (test)"), std::string::npos) << "the target's name is not on the page";
  // every figure an <img> of a PNG in DIR; the G_max–p′ plot among them
  std::size_t imgs = 0;
  const std::regex img("<img src=\"([^\"]+)\"");
  for (auto it = std::sregex_iterator(dom.begin(), dom.end(), img); it != std::sregex_iterator(); ++it, ++imgs) {
    const std::string f = (*it)[1].str();
    EXPECT_TRUE(fs::is_regular_file(out / f)) << f;
    std::string why;
    const auto png = graincal::test::read_png(out / f, &why);
    ASSERT_TRUE(png) << why;
    EXPECT_GT(graincal::test::count_not_white(*png), std::size_t(png->width) * std::size_t(png->height) / 100)
        << f << " is blank";
  }
  std::size_t figures = 0;
  for (std::size_t at = dom.find("<figure"); at != std::string::npos; at = dom.find("<figure", at + 1)) ++figures;
  EXPECT_EQ(imgs, figures);
  EXPECT_GE(imgs, 6u);  // 2 fits, 2 residual plots, k_n(δ), G_max–p′, ...
  EXPECT_NE(dom.find("src=\"plots/gmax_p.png\""), std::string::npos);
  const fs::path shot = work / "report.png";
  ASSERT_TRUE(graincal::test::chromium_screenshot(out / "index.html", shot, 1200, 1600));
  std::string why;
  const auto page = graincal::test::read_png(shot, &why);
  ASSERT_TRUE(page) << why;
  const std::size_t ink = graincal::test::count_not_white(*page);
  EXPECT_GT(ink, std::size_t(1200 * 1600) / 50) << "the rendered report is (nearly) blank: " << ink << " pixels";
}
