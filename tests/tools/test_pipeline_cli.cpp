// graincal pipeline end to end on tiny configs (2–4 logs, 300 spheres): the JSON keys, the
// loop closed in the DEM, the calibrated parameter file, the E and μ band, a report that
// links only files inside DIR that exist; the resume (unchanged stages skipped; a longer
// pressure list prepares only the new pressure).
// The numbers are checked against references of their own, not against themselves:
//  - Hardin's formula evaluated here at each sample's p′ and e (the target the file states);
//  - the frozen-network scaling of smooth Hertz–Mindlin: at fixed contact forces every k_n =
//    2E*a and k_t = 8G*a scales as E^{2/3} (a ∝ E^{−1/3}), so G_max(E) = G_max(E0)(E/E0)^{2/3}
//    (up to the geometric pre-stress terms, which do not scale: < 0.5 % here) and the best
//    E alone has a closed form, ln E = ln E0 − (3/2) mean_k ln(G_k/G_target,k) (clamped to
//    the bounds): the E-only calibration and the E-free check are held to it;
//  - the documented bound rule (lib/calibration/gmax_calibration.hpp: within 1e-3 of the
//    scaled range) for every at_*_bound flag, and the report's words agree with the flags;
//  - rough Hertz softens small contact forces most: with roughness > 0 the slope n must rise
//    toward the target; with roughness on 0 the force-matched n must equal the smooth one;
//  - μ's between-test σ recomputed from the diagnoses' μ and errors, the μ draws' mean and
//    variance against the truncated normal (z and χ² tests, 0.1 % false alarms each side),
//    and the band's low / median / high recomputed from its draws (median of an even count:
//    the mean of the middle two).
// And a real kill: SIGKILL during the DEM stage (after the first pressure's checkpoint),
// rerun, and the result equals an uninterrupted run's bit for bit.
#include <string>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include "tests/tools/run_command.hpp"
#include "data_formats/params/dem_params.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <regex>
#include <sstream>
#include <thread>

namespace fs = std::filesystem;

namespace {

const fs::path kLogs = fs::path(GRAINCAL_SOURCE_DIR) / "examples/pipeline/logs";

std::string run(const std::string& cmd, int* rc) {
  auto r = graincal::testing::run_shell(cmd);
  *rc = r.exit_code;
  return r.output;
}

// Two tangential tests, so that μ has a between-test spread to draw the band from.
fs::path write_config(const fs::path& dir) {
  fs::create_directories(dir);
  const fs::path cfg = dir / "tiny.toml";
  std::ofstream(cfg) << "[logs]\nfiles = [\"" << (kLogs / "normal/PX-N01.csv").string() << "\", \""
                     << (kLogs / "normal/PX-N03.csv").string() << "\", \""
                     << (kLogs / "tangential/PX-T02.csv").string() << "\", \""
                     << (kLogs / "tangential/PX-T05.csv").string() << "\"]\n"
                     << "[target]\nkind = \"hardin\"\nA = 6908\nB = 2.17\nn = 0.5\n"
                     << "[dem]\npressures_kPa = [100, 300]\nparticles = 300\nseed = 5\nthreads = 1\nmax_steps = 100000\ngas_strain_per_step = 6e-5\n"
                     << "[calibration]\nmax_evaluations = 15\n[uncertainty]\ndraws = 2\nmode = \"per_particle\"\n";
  return cfg;
}

// The smooth DEM only (no rough rerun, no band): what the resume checks need.
fs::path write_smooth_config(const fs::path& dir, const std::string& pressures) {
  fs::create_directories(dir);
  const fs::path cfg = dir / "smooth.toml";
  std::ofstream(cfg) << "[logs]\nfiles = [\"" << (kLogs / "normal/PX-N01.csv").string() << "\", \""
                     << (kLogs / "tangential/PX-T05.csv").string() << "\"]\n"
                     << "[target]\nkind = \"hardin\"\nA = 6908\nB = 2.17\nn = 0.5\n"
                     << "[dem]\npressures_kPa = " << pressures
                     << "\nparticles = 300\nseed = 5\nthreads = 1\nmax_steps = 100000\ngas_strain_per_step = 6e-5\n"
                     << "[calibration]\nmax_evaluations = 8\nrough_dem = false\n[uncertainty]\ndraws = 0\n";
  return cfg;
}

fs::path write_resume_config(const fs::path& dir) {
  fs::create_directories(dir);
  const fs::path cfg = dir / "resume.toml";
  std::ofstream(cfg) << "[logs]\nfiles = [\"" << (kLogs / "normal/PX-N01.csv").string() << "\", \""
                     << (kLogs / "tangential/PX-T05.csv").string() << "\"]\n"
                     << "[target]\nkind = \"hardin\"\nA = 6908\nB = 2.17\nn = 0.5\n"
                     << "[dem]\npressures_kPa = [100, 250]\nparticles = 200\nseed = 5\nthreads = 1\n"
                     << "max_steps = 60000\nattempts = 2\ngas_strain_per_step = 6e-5\n"
                     << "[calibration]\nmax_evaluations = 8\nrough_dem = false\n[uncertainty]\ndraws = 2\nmode = \"per_particle\"\n";
  return cfg;
}

// What may differ between two runs of the same inputs: wall times, which stages ran, and
// the output folder's name inside strings.
void strip_run_specifics(nlohmann::json& j, const std::string& dir, const std::string& as) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end();) {
      if (it.key().find("seconds") != std::string::npos || it.key() == "stages") it = j.erase(it);
      else strip_run_specifics(*it++, dir, as);
    }
  } else if (j.is_array()) {
    for (auto& e : j) strip_run_specifics(e, dir, as);
  } else if (j.is_string()) {
    std::string v = j.get<std::string>();
    for (std::size_t at; (at = v.find(dir)) != std::string::npos;) v.replace(at, dir.size(), as);
    j = v;
  }
}

nlohmann::json read_json(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

}  // namespace

TEST(PipelineCli, ClosesTheLoopDrawsTheBandAndWritesASelfContainedReport) {
  const fs::path work = fs::temp_directory_path() / ("graincal_pipeline_cli_test_" + std::to_string(::getpid()));
  fs::remove_all(work);
  const fs::path out = work / "out";
  const std::string exe = GRAINCAL_EXE;
  int rc = 0;
  const std::string first = run(exe + " pipeline " + write_config(work).string() + " --out " + out.string(), &rc);
  ASSERT_EQ(rc, 0) << first;
  const auto j = read_json(out / "pipeline.json");
  for (const char* k : {"stages", "logs", "params", "dem", "target", "gmax", "sample_scale_loop", "uncertainty"})
    EXPECT_TRUE(j.contains(k)) << k;
  const auto& loop = j["sample_scale_loop"];
  for (const char* k : {"error_before", "error_after", "n_before", "n_after", "n_target"})
    ASSERT_TRUE(loop.contains(k) && loop[k].is_number()) << k << "\n" << first;
  EXPECT_GT(loop["dem_evaluations"].get<int>(), 2);

  // the target as stated (Hardin: A (B − e)²/(1 + e) p′ⁿ, kPa), evaluated here
  const auto& sm = j["gmax"]["smooth_hertz_mindlin"];
  const std::size_t np = sm["p_Pa"].size();
  ASSERT_EQ(np, 2u);
  std::vector<double> Gs(np), Gt(np), lnr(np);
  for (std::size_t k = 0; k < np; ++k) {
    const double p = sm["p_Pa"][k].get<double>(), e = sm["void_ratio"][k].get<double>();
    EXPECT_NEAR(sm["G_target_Pa"][k].get<double>() / (6908 * (2.17 - e) * (2.17 - e) / (1 + e) * std::sqrt(p / 1e3) * 1e3),
                1.0, 1e-9) << k;
    EXPECT_NEAR(p / (k == 0 ? 100e3 : 300e3), 1.0, 0.01) << "the sample's p' is the configured pressure";
    Gs[k] = sm["G_sim_Pa"][k].get<double>(), Gt[k] = sm["G_target_Pa"][k].get<double>();
    lnr[k] = std::log(Gs[k] / Gt[k]);
  }
  double ss = 0;
  for (double x : lnr) ss += x * x;
  EXPECT_NEAR(loop["error_before"].get<double>(), std::sqrt(ss / double(np)), 1e-9);
  // exponent through two points: ln(G2/G1)/ln(p2/p1)
  const double lnp = std::log(sm["p_Pa"][1].get<double>() / sm["p_Pa"][0].get<double>());
  EXPECT_NEAR(loop["n_before"].get<double>(), std::log(Gs[1] / Gs[0]) / lnp, 1e-9);
  EXPECT_NEAR(loop["n_target"].get<double>(), std::log(Gt[1] / Gt[0]) / lnp, 1e-9);

  // E-only calibration of the smooth law against its closed form (G ∝ E^{2/3})
  const double E0 = j["params"]["E_mean_Pa"].get<double>();
  const auto& cal_E = j["gmax"]["smooth_E_calibration"]["parameters"][0];
  const double E_lo = cal_E["lower"].get<double>(), E_hi = cal_E["upper"].get<double>();
  // the bounds: min..max of E over the normal tests (the per-log E in this file)
  std::vector<double> E_logs;
  for (const auto& l : j["logs"])
    if (l["test"] == "normal") E_logs.push_back(l["parameters"]["E_Pa"].get<double>());
  ASSERT_EQ(E_logs.size(), 2u);
  EXPECT_NEAR(E_lo / *std::min_element(E_logs.begin(), E_logs.end()), 1.0, 1e-12);
  EXPECT_NEAR(E_hi / *std::max_element(E_logs.begin(), E_logs.end()), 1.0, 1e-12);
  EXPECT_NEAR(E0 / ((E_logs[0] + E_logs[1]) / 2), 1.0, 1e-12);
  const double E_star_opt = E0 * std::exp(-1.5 * (lnr[0] + lnr[1]) / 2);  // unbounded optimum
  const double E_opt = std::clamp(E_star_opt, E_lo, E_hi);
  auto error_at = [&](double E) {
    double s2 = 0;
    for (std::size_t k = 0; k < np; ++k) s2 += std::pow(lnr[k] + 2.0 / 3.0 * std::log(E / E0), 2);
    return std::sqrt(s2 / double(np));
  };
  const double E_cal = cal_E["value"].get<double>();
  EXPECT_NEAR(E_cal / E_opt, 1.0, 0.01) << "closed-form optimum " << E_star_opt << " clamped to [" << E_lo << ", " << E_hi << "]";
  EXPECT_NEAR(j["gmax"]["smooth_E_calibrated"]["rms_log_error"].get<double>(), error_at(E_cal), 0.005);
  for (std::size_t k = 0; k < np; ++k)
    EXPECT_NEAR(j["gmax"]["smooth_E_calibrated"]["G_sim_Pa"][k].get<double>() / (Gs[k] * std::pow(E_cal / E0, 2.0 / 3.0)),
                1.0, 0.005) << k;

  // every bound flag by the documented rule, for every calibration in the file
  for (const auto* c : {&j["gmax"]["smooth_E_calibration"], &loop["calibration"], &loop["E_free_check"]})
    for (const auto& p : (*c)["parameters"]) {
      const double x = (p["value"].get<double>() - p["lower"].get<double>()) /
                       (p["upper"].get<double>() - p["lower"].get<double>());
      EXPECT_EQ(p["at_lower_bound"].get<bool>(), x <= 1e-3) << p.dump();
      EXPECT_EQ(p["at_upper_bound"].get<bool>(), x >= 1 - 1e-3) << p.dump();
      EXPECT_EQ(p["reading"].get<std::string>().find("ON ITS") != std::string::npos,
                p["at_lower_bound"].get<bool>() || p["at_upper_bound"].get<bool>()) << p.dump();
    }
  EXPECT_EQ(cal_E["at_upper_bound"].get<bool>(), E_star_opt > E_hi);  // the closed form says whether E is bound
  const auto& rough_E = loop["calibration"]["parameters"][0];
  const auto& rough_r = loop["calibration"]["parameters"][1];
  ASSERT_EQ(rough_E["name"], "E_Pa");
  ASSERT_EQ(rough_r["name"], "roughness_m");
  const std::string reading = loop["calibration_reading"].get<std::string>();
  EXPECT_EQ(reading.find("E ends ON ITS UPPER BOUND") != std::string::npos, rough_E["at_upper_bound"].get<bool>()) << reading;
  EXPECT_EQ(reading.find("The roughness is ON ITS LOWER BOUND") != std::string::npos,
            rough_r["at_lower_bound"].get<bool>()) << reading;
  // a calibration that ends on a bound is not written as calibrated
  const bool on_bound = std::any_of(loop["calibration"]["parameters"].begin(), loop["calibration"]["parameters"].end(),
                                    [](const nlohmann::json& p) { return p["at_lower_bound"].get<bool>() || p["at_upper_bound"].get<bool>(); });
  const std::string cal_file = on_bound ? "params_calibrated_at_bound.toml" : "params_calibrated.toml";
  EXPECT_FALSE(fs::exists(out / (on_bound ? "params_calibrated.toml" : "params_calibrated_at_bound.toml")));
  {
    std::ifstream f(out / cal_file);
    std::stringstream t;
    t << f.rdbuf();
    EXPECT_EQ(t.str().find("E sits on the upper bound") != std::string::npos, rough_E["at_upper_bound"].get<bool>());
    EXPECT_EQ(t.str().find("NOT CALIBRATED") != std::string::npos, on_bound) << t.str();
  }
  // the E-free check: E over 0.5..3 x the fitted mean, roughness as before; the smooth law
  // (roughness 0) at the closed-form optimum is one of its points, so it must do at least as well
  const auto& free_E = loop["E_free_check"]["parameters"][0];
  EXPECT_NEAR(free_E["lower"].get<double>() / (0.5 * E0), 1.0, 1e-12);
  EXPECT_NEAR(free_E["upper"].get<double>() / (3.0 * E0), 1.0, 1e-12);
  // (the smooth law at the closed-form optimum clamped to the check's range is one of its
  // points; with the grain tests' k_t0 carried, k_t/k_n ~ 0.2, the optimum can lie above 3 x E0)
  ASSERT_GT(E_star_opt, 0.5 * E0);
  const double E_check = std::min(E_star_opt, 3.0 * E0);
  EXPECT_LE(loop["E_free_check"]["final_error"].get<double>(), error_at(E_check) + 0.002)
      << "the E-free check stopped above the smooth law's own optimum in its range (" << error_at(E_check) << ")";
  EXPECT_EQ(reading.find("NOT reachable inside the fitted E range") != std::string::npos,
            free_E["value"].get<double>() > E_hi) << reading;

  // the slope: roughness softens the small forces of low p' most, so it raises n
  const double n_before = loop["n_before"].get<double>(), n_target = loop["n_target"].get<double>();
  const double n_fm = loop["n_after_force_matched"].get<double>();
  if (rough_r["at_lower_bound"].get<bool>()) {
    // no roughness: the calibrated law is smooth Hertz at another E, and E does not tilt G(p')
    EXPECT_NEAR(n_fm, n_before, 0.005);
  } else {
    EXPECT_GT(n_fm, n_before + 0.005) << "roughness " << rough_r["value"] << " m did not raise n";
    EXPECT_LT(std::abs(n_fm - n_target), std::abs(n_before - n_target) - 0.005);
  }
  // the DEM rerun: each smooth sample re-equilibrated under the engine's rough law, so the
  // fabric is the one the force-matched evaluation used and only the contact forces move:
  // the engine's G_max within 5 % of the force-matched value at every pressure
  ASSERT_TRUE(loop.contains("rough_dem")) << first;
  EXPECT_EQ(loop["rough_dem_start"], "prepared");
  const auto& fm = loop["rough_calibrated"]["G_sim_Pa"];
  const auto& dyn = loop["rough_dem"]["G_sim_Pa"];
  ASSERT_EQ(fm.size(), dyn.size());
  for (std::size_t k = 0; k < fm.size(); ++k)
    EXPECT_LT(std::abs(std::log(dyn[k].get<double>() / fm[k].get<double>())), 0.05) << k;
  EXPECT_EQ(j["dem"]["samples"].size(), 2u);
  EXPECT_EQ(j["stages"]["dem"], "ran");

  // the calibrated law as a parameter file the DEM reads back: the loop's E and δ_r
  const auto cal = graincal::formats::read_dem_params((out / cal_file).string());
  EXPECT_EQ(loop["law_after_file"], cal_file);
  EXPECT_EQ(cal.normal.law, "rough_hertz");
  EXPECT_DOUBLE_EQ(cal.normal.roughness_m, loop["law_after"]["roughness_m"].get<double>());
  EXPECT_NEAR(cal.E.mean_Pa / loop["law_after"]["E_Pa"].get<double>(), 1.0, 1e-12);

  // the band: μ's between-test σ from the diagnoses' μ and their errors (√max(0, s² − s_meas²))
  const auto& u = j["uncertainty"];
  ASSERT_EQ(u["mu"]["mode"], "per_sample") << u.dump(1);
  std::vector<double> mus, mu_se;
  for (const char* t : {"PX-T02", "PX-T05"}) {
    const auto d = read_json(out / "plots" / (std::string(t) + ".diagnosis.json"));
    mus.push_back(d["parameters_after"]["mu"]["value"].get<double>());
    mu_se.push_back(d["parameters_after"]["mu"]["stderr"].get<double>());
  }
  const double mu0 = j["params"]["mu"], s_mu = u["mu"]["between_test_std"];
  EXPECT_NEAR(mu0, (mus[0] + mus[1]) / 2, 1e-12);
  const double s2 = std::pow(mus[0] - mus[1], 2) / 2, s2m = (mu_se[0] * mu_se[0] + mu_se[1] * mu_se[1]) / 2;
  EXPECT_NEAR(s_mu, std::sqrt(std::max(0.0, s2 - s2m)), 1e-12);
  ASSERT_GT(s_mu, 0.0);
  // the draws against the configured distribution, a normal (mean μ0, σ) truncated at ±2σ:
  // its std is σ √(1 − 2·2φ(2)/(2Φ(2) − 1)) = 0.8796 σ. Mean: |m − μ0| <= 3.29 σ_t/√n; variance:
  // (n − 1) s²/σ_t² within the χ²(n − 1) 0.05 % and 99.95 % points (false alarms 0.1 % each).
  // With n = 2 draws both are weak (they catch a σ or a centre off by a factor of several),
  // but each can fail and states its rate; every draw is distinct (a seed per draw).
  const auto& draws = u["mu"]["draws"];
  ASSERT_EQ(draws.size(), 2u);
  const double sigma_t = 0.8796 * s_mu;
  const double m = (draws[0].get<double>() + draws[1].get<double>()) / 2;
  EXPECT_LE(std::abs(m - mu0), 3.29 * sigma_t / std::sqrt(2.0)) << draws.dump();
  const double chi = std::pow(draws[0].get<double>() - draws[1].get<double>(), 2) / 2 / (sigma_t * sigma_t);
  EXPECT_GT(chi, 3.9e-7) << draws.dump();  // χ²(1) 0.05 % point
  EXPECT_LT(chi, 12.12) << draws.dump();   // χ²(1) 99.95 % point
  EXPECT_NE(draws[0].get<double>(), draws[1].get<double>());
  // low / median / high of each pressure's G draws, recomputed (median of an even count: the
  // mean of the two middle values)
  ASSERT_EQ(u["G_low_Pa"].size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    auto v = u["G_draws_Pa"][k].get<std::vector<double>>();
    ASSERT_EQ(v.size(), 2u);
    std::sort(v.begin(), v.end());
    EXPECT_EQ(u["G_low_Pa"][k].get<double>(), v.front());
    EXPECT_EQ(u["G_high_Pa"][k].get<double>(), v.back());
    const double median = v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
    EXPECT_DOUBLE_EQ(u["G_median_Pa"][k].get<double>(), median) << "pressure " << k;
  }
  EXPECT_TRUE(fs::exists(out / "band_d1/sample_p1.h5"));  // each draw's re-equilibrated state
  EXPECT_EQ(u["mu"]["samples_not_ready"], 0) << first;  // every re-equilibrated sample met the criteria

  // the report: only relative links to files inside DIR, all present
  std::ifstream in(out / "index.html");
  std::stringstream html;
  html << in.rdbuf();
  const std::string h = html.str();
  EXPECT_EQ(h.find("http:"), std::string::npos);
  EXPECT_EQ(h.find("https:"), std::string::npos);
  const std::regex ref(R"((?:src|href)=\"([^\"#][^\"]*)\")");
  int files = 0;
  for (auto it = std::sregex_iterator(h.begin(), h.end(), ref); it != std::sregex_iterator(); ++it) {
    const std::string f = (*it)[1].str();
    EXPECT_FALSE(fs::path(f).is_absolute()) << f;
    EXPECT_EQ(f.find(".."), std::string::npos) << f;
    EXPECT_TRUE(fs::is_regular_file(out / f)) << f;
    ++files;
  }
  EXPECT_GE(files, 8);
  EXPECT_NE(h.find("plots/gmax_p.png"), std::string::npos);
}

TEST(PipelineCli, ARerunSkipsUnchangedStagesAndANewPressureIsPreparedAlone) {
  const fs::path work = fs::temp_directory_path() / ("graincal_pipeline_cli_resume_" + std::to_string(::getpid()));
  fs::remove_all(work);
  const fs::path out = work / "out";
  const std::string exe = GRAINCAL_EXE;
  int rc = 0;
  const std::string first =
      run(exe + " pipeline " + write_smooth_config(work, "[100, 300]").string() + " --out " + out.string(), &rc);
  ASSERT_EQ(rc, 0) << first;
  const auto j = read_json(out / "pipeline.json");
  EXPECT_EQ(j["stages"]["dem"], "ran");

  // rerun: nothing changed, every stage that has a hash is skipped
  const std::string second = run(exe + " pipeline " + (work / "smooth.toml").string() + " --out " + out.string(), &rc);
  ASSERT_EQ(rc, 0) << second;
  const auto j2 = read_json(out / "pipeline.json");
  for (const char* s : {"import", "fit", "diagnose", "params", "dem"}) EXPECT_EQ(j2["stages"][s], "skipped") << s;
  EXPECT_EQ(j2["sample_scale_loop"]["error_after"], j["sample_scale_loop"]["error_after"]);  // same numbers

  // one more pressure: the first two samples are reused, only the new one is prepared
  const std::string third =
      run(exe + " pipeline " + write_smooth_config(work, "[100, 300, 600]").string() + " --out " + out.string(), &rc);
  ASSERT_EQ(rc, 0) << third;
  EXPECT_NE(third.find("1 of 3 pressures prepared"), std::string::npos) << third;
  EXPECT_EQ(read_json(out / "pipeline.json")["dem"]["samples"].size(), 3u);
}

// A fit depends on the log's metadata as well as its bytes: a corrected radius in a sidecar
// (same CSV bytes) must never reuse the stored fit of the old radius. Reference: Hertz, F = (4/3) E*
// √R* δ^{3/2}, so at the same data E* √R* is fixed and E* scales as √(R*_old / R*_new).
TEST(PipelineCli, ACorrectedRadiusFitsAgainThoughTheLogBytesAreTheSame) {
  const fs::path work = fs::temp_directory_path() / ("graincal_pipeline_cli_meta_" + std::to_string(::getpid()));
  fs::remove_all(work);
  fs::create_directories(work / "logs");
  fs::copy_file(kLogs / "normal/PX-N01.csv", work / "logs/PX-N01.csv");
  fs::copy_file(kLogs / "tangential/PX-T05.csv", work / "logs/PX-T05.csv");
  const fs::path cfg = work / "meta.toml";
  std::ofstream(cfg) << "[logs]\nfiles = [\"" << (work / "logs/PX-N01.csv").string() << "\", \""
                     << (work / "logs/PX-T05.csv").string() << "\"]\n"
                     << "[target]\nkind = \"hardin\"\nA = 6908\nB = 2.17\nn = 0.5\n"
                     << "[dem]\npressures_kPa = [100, 200]\nparticles = 200\nseed = 5\nthreads = 1\nmax_steps = 60000\n"
                     << "gas_strain_per_step = 6e-5\n[calibration]\nmax_evaluations = 4\nrough_dem = false\n"
                     << "[uncertainty]\ndraws = 0\n";
  const fs::path out = work / "out";
  const std::string exe = GRAINCAL_EXE;
  int rc = 0;
  const std::string first = run(exe + " pipeline " + cfg.string() + " --out " + out.string(), &rc);
  ASSERT_EQ(rc, 0) << first;
  const auto E_of = [](const nlohmann::json& j) {
    for (const auto& l : j["logs"])
      if (l["test"] == "normal") return l["parameters"]["E_Pa"].get<double>();
    return 0.0;
  };
  const auto j1 = read_json(out / "pipeline.json");
  // One fit writer: the pipeline's fit document of a log is `graincal fit`'s, but for the tool.
  const std::string fitted = run(exe + " fit " + (work / "logs/PX-N01.csv").string() + " --out " +
                                 (work / "fit").string(), &rc);
  ASSERT_EQ(rc, 0) << fitted;
  auto mine = read_json(work / "fit" / "PX-N01.fit.json"), theirs = read_json(out / "plots" / "PX-N01.fit.json");
  EXPECT_EQ(mine["provenance"]["tool"], "graincal fit");
  EXPECT_EQ(theirs["provenance"]["tool"], "graincal pipeline");
  mine["provenance"].erase("tool");
  theirs["provenance"].erase("tool");
  EXPECT_EQ(mine, theirs) << nlohmann::json::diff(mine, theirs).dump(1);
  // PX-N01 says radius1_mm 0.72, radius2_mm 0.81; the sidecar corrects radius1 to 0.5 mm.
  std::ofstream(work / "logs/PX-N01.meta.toml") << "radius1_mm = 0.5\n";
  // The store keeps the log with the metadata it was imported with: the same output folder
  // refuses the changed metadata and names both values; a new one fits with the correction.
  const std::string second = run(exe + " pipeline " + cfg.string() + " --out " + out.string(), &rc);
  EXPECT_NE(rc, 0) << second;
  EXPECT_NE(second.find("radius1_mm"), std::string::npos) << second;
  EXPECT_NE(second.find("0.72"), std::string::npos) << second;
  EXPECT_NE(second.find("0.5"), std::string::npos) << second;
  EXPECT_EQ(read_json(out / "pipeline.json")["logs"], j1["logs"]) << "the refused run changed the results";
  const std::string third = run(exe + " pipeline " + cfg.string() + " --out " + (work / "out2").string(), &rc);
  ASSERT_EQ(rc, 0) << third;
  const auto j2 = read_json(work / "out2" / "pipeline.json");
  const double R_old = 0.72 * 0.81 / (0.72 + 0.81), R_new = 0.5 * 0.81 / (0.5 + 0.81);
  // E from E*: the grain pair's E* = E / (2(1 − ν²)) for two equal materials, so E scales as E*.
  EXPECT_NEAR(E_of(j2) / E_of(j1), std::sqrt(R_old / R_new), 2e-3) << "E " << E_of(j1) << " -> " << E_of(j2);
  fs::remove_all(work);
}

TEST(PipelineCli, ABadConfigSaysWhereAndWhat) {
  const fs::path work = fs::temp_directory_path() / ("graincal_pipeline_cli_bad_" + std::to_string(::getpid()));
  fs::create_directories(work);
  std::ofstream(work / "bad.toml") << "[logs]\nfiles = []\n[target]\nkind = \"hardin\"\nA = 6908\nB = 2.17\nn = 0.5\n"
                                   << "[dem]\npressures_kPa = [100]\n";
  int rc = 0;
  const std::string out = run(std::string(GRAINCAL_EXE) + " pipeline " + (work / "bad.toml").string() + " --out " +
                                  (work / "out").string(), &rc);
  EXPECT_NE(rc, 0);
  EXPECT_NE(out.find("bad.toml:1:1: logs: no log named"), std::string::npos) << out;
}

TEST(PipelineCli, AKilledRunResumesFromTheCheckpointAndEqualsAnUninterruptedOne) {
  const fs::path work = fs::temp_directory_path() / ("graincal_pipeline_cli_kill_" + std::to_string(::getpid()));
  fs::remove_all(work);
  const fs::path cfg = write_resume_config(work);
  const fs::path whole = work / "whole", killed = work / "killed";
  const std::string exe = GRAINCAL_EXE;
  int rc = 0;
  const std::string ref = run(exe + " pipeline " + cfg.string() + " --out " + whole.string(), &rc);
  ASSERT_EQ(rc, 0) << ref;

  // start it, wait for the first pressure's line (its checkpoint and store entry are
  // written before it is printed), then SIGKILL it while the second pressure runs
  const fs::path log = work / "killed.log";
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    FILE* f = std::freopen(log.c_str(), "w", stdout);
    if (!f || ::dup2(::fileno(stdout), 2) < 0) ::_exit(127);
    ::execl(exe.c_str(), exe.c_str(), "pipeline", cfg.c_str(), "--out", killed.c_str(), (char*)nullptr);
    ::_exit(127);
  }
  bool seen = false;
  for (int i = 0; i < 6000 && !seen; ++i) {  // ≤ 60 s
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    std::ifstream in(log);
    std::stringstream ss;
    ss << in.rdbuf();
    seen = ss.str().find("dem: sample at p' 100 kPa") != std::string::npos;
  }
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(seen) << "no progress line for the first pressure";
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "the run ended before it was killed";
  EXPECT_TRUE(fs::exists(killed / "dem/sample_p0.h5"));   // the checkpoint it resumes from
  EXPECT_FALSE(fs::exists(killed / "dem/sample_p1.h5"));  // killed inside the second pressure
  EXPECT_FALSE(fs::exists(killed / "pipeline.json"));

  const std::string resumed = run(exe + " pipeline " + cfg.string() + " --out " + killed.string(), &rc);
  ASSERT_EQ(rc, 0) << resumed;
  EXPECT_NE(resumed.find("2 logs (unchanged: skipped)"), std::string::npos) << resumed;
  EXPECT_NE(resumed.find("0 of 2 logs fitted"), std::string::npos) << resumed;
  EXPECT_NE(resumed.find("0 of 2 logs diagnosed"), std::string::npos) << resumed;
  EXPECT_NE(resumed.find("1 of 2 pressures prepared"), std::string::npos) << resumed;
  EXPECT_EQ(resumed.find("dem: sample at p' 100 kPa"), std::string::npos) << resumed;  // not prepared again
  EXPECT_NE(resumed.find("dem: sample at p' 250 kPa"), std::string::npos) << resumed;

  // bit for bit: one thread, and the uninterrupted run also continues from the re-read
  // checkpoint (tools/pipeline/dem_samples.hpp), so every number must be the same double
  auto a = read_json(whole / "pipeline.json"), b = read_json(killed / "pipeline.json");
  strip_run_specifics(a, whole.string(), "DIR");
  strip_run_specifics(b, killed.string(), "DIR");
  EXPECT_EQ(a["sample_scale_loop"], b["sample_scale_loop"]);
  EXPECT_EQ(a["dem"], b["dem"]);
  EXPECT_TRUE(a == b) << nlohmann::json::diff(a, b).dump(1).substr(0, 4000);
}
