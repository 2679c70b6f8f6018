// graincal params FIT_OR_DIAGNOSIS_JSON... --out P.toml
// From fit results (DIR/<log>.fit.json) and/or diagnoses (DIR/<log>.diagnosis.json) to
// the DEM parameter file (data_formats/params/dem_params.hpp): E as one value or a
// per-particle distribution, ν, ρ, μ, the tangential k_t ratio when the data show one,
// the asperity layer when a diagnosis found it, damping, ranges and provenance (each
// input's SHA-256 and its log's). The physics is lib/calibration/parameter_ranges.hpp.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "data_formats/hash/sha256.hpp"
#include "data_formats/params/dem_params.hpp"
#include "data_formats/text/atomic_write.hpp"
#include "lib/calibration/parameter_ranges.hpp"
#include "tools/commands/command.hpp"

namespace graincal::cli {
namespace {

struct ParamsOptions {
  std::vector<std::string> inputs;
  std::string out;
  double density_kg_m3 = 2650.0;
  double poisson = -2;  // < -1: from the logs
  double restitution = 0.5;
  double local_damping = 0.0;
  double mu_prep = -1;  // < 0: not written
  std::string E_distribution;  // empty: automatic
  double truncation_sigmas = 2.0;
  std::uint64_t seed = 1;
};

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string command_line(const ParamsOptions& o) {
  std::ostringstream c;
  c << "graincal params";
  for (const auto& f : o.inputs) c << " " << f;
  c << " --out " << o.out << " --density-kg-m3 " << o.density_kg_m3 << " --restitution " << o.restitution
    << " --local-damping " << o.local_damping << " --seed " << o.seed;
  if (o.poisson >= -1) c << " --poisson " << o.poisson;
  if (o.mu_prep >= 0) c << " --mu-prep " << o.mu_prep;
  if (!o.E_distribution.empty()) c << " --E-distribution " << o.E_distribution;
  return c.str();
}

int run_params(const ParamsOptions& o) {
  std::vector<calibration::RangeInput> inputs;
  int rejected = 0;
  for (const auto& path : o.inputs) {
    try {
      calibration::RangeInput in;
      const std::string bytes = read_bytes(path);
      in.file = path;
      in.sha256 = sha256_hex(bytes);
      try {
        in.document = nlohmann::json::parse(bytes);
      } catch (const nlohmann::json::parse_error& e) {
        throw std::runtime_error(path + ": not JSON (byte " + std::to_string(e.byte) + "): " + e.what());
      }
      inputs.push_back(std::move(in));
    } catch (const std::exception& e) {
      std::cerr << "graincal params: " << e.what() << "\n";
      ++rejected;
    }
  }
  if (rejected) {
    std::cerr << "graincal params: " << rejected << " input(s) rejected, no parameter file written\n";
    return 1;
  }
  calibration::RangeSettings s;
  s.density_kg_m3 = o.density_kg_m3;
  if (o.poisson >= -1) s.poisson = o.poisson;
  s.restitution = o.restitution;
  s.local_damping = o.local_damping;
  if (o.mu_prep >= 0) s.mu_prep = o.mu_prep;
  if (o.E_distribution == "fixed") s.E_kind = formats::ModulusDistribution::Kind::fixed;
  else if (o.E_distribution == "normal") s.E_kind = formats::ModulusDistribution::Kind::normal;
  else if (o.E_distribution == "lognormal") s.E_kind = formats::ModulusDistribution::Kind::lognormal;
  s.truncation_sigmas = o.truncation_sigmas;
  s.seed = o.seed;

  calibration::ParameterRanges r = calibration::derive_parameter_ranges(inputs, s);
  r.params.provenance.command = command_line(o);
  // Validate what we write by reading it back with the one reader; then written whole or
  // not at all (a full disk must not leave an empty P.toml for `dem` or `gmax` to read).
  const std::string text = formats::format_dem_params(r.params);
  formats::parse_dem_params(text, o.out + " (as written)");
  formats::write_file_atomically(o.out, text);

  for (const auto& w : r.warnings) std::cerr << "graincal params: warning: " << w << "\n";
  const auto& E = r.params.ranges.at("E_Pa");
  const auto& mu = r.params.ranges.at("mu");
  std::printf("E_Pa: n=%zu mean=%.4g std=%.3g (fits' own error %.3g) quartiles %.4g %.4g %.4g -> %s\n", E.n,
              E.mean, E.std, E.std_measurement, E.q1, E.median, E.q3, formats::to_string(r.params.E.kind));
  std::printf("mu: n=%zu mean=%.4g std=%.3g\n", mu.n, mu.mean, mu.std);
  for (const auto& k : r.stiffness_ratios)
    std::printf("kt0/(8G*a) %s: kt0=%.4g N/m  N=%.3g N  a=%.4g m  8G*a=%.4g N/m  ratio=%.4f +- %.4f  (E from %s)\n",
                k.file.c_str(), k.kt0_N_per_m, k.normal_force_N, k.contact_radius_m, k.mindlin_kt_N_per_m, k.ratio,
                k.ratio_stderr, k.E_source.c_str());
  if (r.kt_ratio_measured)
    std::printf("kt_ratio: measured %.4f +- %.4f, written %.6g\n", *r.kt_ratio_measured, *r.kt_ratio_measured_stderr,
                r.params.tangential.kt_ratio);
  if (r.params.roughness)
    std::printf("roughness: asperity_layer, plastic_offset_m=%.4g\n", r.params.roughness->plastic_offset_m);
  std::printf("wrote %s\n", o.out.c_str());
  return 0;
}

}  // namespace

Action configure_params(CLI::App& sub) {
  auto o = std::make_shared<ParamsOptions>();
  sub.add_option("inputs", o->inputs, "fit results (<log>.fit.json) and/or diagnoses (<log>.diagnosis.json)")
      ->required()
      ->check(CLI::ExistingFile);
  sub.add_option("--out", o->out, "the DEM parameter file to write (TOML)")->required();
  sub.add_option("--density-kg-m3", o->density_kg_m3, "grain density (not measured by the apparatus)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub.add_option("--poisson", o->poisson, "Poisson's ratio (default: the logs')")->check(CLI::Range(-0.999999, 0.499999));
  sub.add_option("--restitution", o->restitution, "restitution coefficient for Tsuji damping")
      ->capture_default_str()
      ->check(CLI::Range(1e-9, 1.0));
  sub.add_option("--local-damping", o->local_damping, "non-viscous local damping alpha")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 0.999999));
  sub.add_option("--mu-prep", o->mu_prep, "friction while a sample is prepared (written as friction.mu_prep)")
      ->check(CLI::NonNegativeNumber);
  sub.add_option("--E-distribution", o->E_distribution, "per-particle E: fixed, normal or lognormal (default lognormal for >= 2 grains)")
      ->check(CLI::IsMember({"fixed", "normal", "lognormal"}));
  sub.add_option("--truncation-sigmas", o->truncation_sigmas, "E distribution truncated at mean -/+ this many std")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub.add_option("--seed", o->seed, "seed of the per-particle E draws")->capture_default_str();
  return [o] {
    try {
      return run_params(*o);
    } catch (const std::exception& e) {
      std::cerr << "graincal params: " << e.what() << "\n";
      return 1;
    }
  };
}

}  // namespace graincal::cli
