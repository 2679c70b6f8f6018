#pragma once
// The DEM parameter file (TOML, format "graincal-dem-params", version 1): what `graincal
// params` writes from fitted ranges and what `graincal dem prepare` / `graincal export`
// read. Files only, no physics: values are checked against their physical range, not
// derived here (lib/calibration/parameter_ranges.hpp does that).
//
// Units are in the key names, SI only (E_Pa, density_kg_m3, roughness_m,
// roughness_force_N); dimensionless keys (poisson, mu, kt_ratio, restitution) have none.
// Inside a distribution table the entries take the unit of the table's key
// ([material.E_Pa] mean/std/min/max are in Pa).
//
//   format = "graincal-dem-params"
//   version = 1
//   [material]   E_Pa = 6.2e10  (or a table [material.E_Pa], below), poisson, density_kg_m3
//   [material.E_Pa]  distribution = "fixed"|"normal"|"lognormal", mean, std, min, max, seed
//                    (normal/lognormal: mean and std of E itself; min/max truncate, optional)
//   [friction]   mu, mu_prep (optional: friction while a sample is prepared)
//   [tangential] law = "mindlin", kt_ratio (k_t0 / Mindlin's 8 G* a; 1 = Mindlin as is)
//   [normal]     optional: law = a normal law of lib/laws/normal_law_registry.hpp ("hertz", the
//                default, "rough_hertz", "linear_hertz"), with that law's parameters under
//                their spec names, each required and checked against its spec: rough_hertz
//                roughness_m (δ_r), roughness_force_N (F_r); linear_hertz linear_limit_force_N
//                (F_c). Another law's parameter is refused, naming its law.
//   [roughness]  optional: model = "asperity_layer", roughness_m, roughness_force_N (optional)
//                (what the diagnosis found in the grain tests; informational for the engine);
//                the former keys plastic_offset_m, soft_start_force_N are read with a warning
//   [damping]    restitution (Tsuji, (0,1]), local (PFC non-viscous α, [0,1)),
//                tangential_ratio (η_t/η_n)
//   [ranges.<name>]  optional, informational: n, mean, std, std_measurement, min, q1,
//                    median, q3, max, ci95 = [lo, hi] of the values across the inputs
//   [provenance] tool, tool_version, command, notes = [..];
//                [[provenance.inputs]] file, sha256, kind, test, log_file, log_sha256,
//                parameters = { NAME = { value, stderr, ci95 = [lo, hi], unit } }
//
// Errors (DemParamsError) name file:line:column and the key: syntax errors, an unknown key,
// a key without its unit (`E` for `E_Pa`) or with another unit (`E_GPa`), a wrong type,
// a value outside its physical range (E ≤ 0, ν ∉ (−1, 0.5), ρ ≤ 0, μ < 0, e ∉ (0, 1], …),
// a missing required key (at the line of its table).
#include <array>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace graincal::formats {

class DemParamsError : public std::runtime_error {
 public:
  DemParamsError(const std::string& file, int line, int column, const std::string& key,
                 const std::string& what);
  const std::string& file() const { return file_; }
  int line() const { return line_; }
  int column() const { return column_; }
  const std::string& key() const { return key_; }  // dotted, e.g. "material.E_Pa"

 private:
  std::string file_, key_;
  int line_, column_;
};

// Young's modulus: one value for every particle, or a distribution drawn per particle.
struct ModulusDistribution {
  enum class Kind { fixed, normal, lognormal };
  Kind kind = Kind::fixed;
  double mean_Pa = 0;  // fixed: the value
  double std_Pa = 0;
  double min_Pa = 0;   // truncation; 0 / +inf when absent (a normal is cut at 0 anyway)
  double max_Pa = std::numeric_limits<double>::infinity();
  std::uint64_t seed = 1;
  bool is_fixed() const { return kind == Kind::fixed || std_Pa == 0; }
};
const char* to_string(ModulusDistribution::Kind kind);

struct TangentialParams {
  std::string law = "mindlin";
  double kt_ratio = 1.0;  // fitted k_t0 / (8 G* a)
};

// [roughness]: the asperity layer the grain tests' diagnosis found. In the file its keys are
// the laws' names, roughness_m and roughness_force_N (lib/laws/rough_hertz.hpp); the former
// plastic_offset_m / soft_start_force_N are read with a warning.
struct RoughnessParams {
  std::string model = "asperity_layer";
  double plastic_offset_m = 0;                // δ_r, the file's roughness_m
  std::optional<double> soft_start_force_N;   // F_r, the file's roughness_force_N
};

// The engine's normal contact law ([normal]): a row of lib/laws/normal_law_registry.hpp by
// name and its parameters by their spec names.
struct NormalLawParams {
  std::string law = "hertz";  // "hertz" | "rough_hertz" | "linear_hertz" | ...
  std::map<std::string, double, std::less<>> parameters;  // the row's, e.g. {"roughness_m", 4.5e-7}
  // rough_hertz's two parameters as fields: filled by the reader, and read by the writer when
  // `parameters` is empty (tools/commands/pipeline.cpp and dem_core/prepare/sample_recipe.cpp
  // use them; to go once they use `parameters`).
  double roughness_m = 0;        // δ_r (rough_hertz)
  double roughness_force_N = 0;  // F_r (rough_hertz)
};
// The row's parameters of `normal` by name (spec defaults for those not given).
std::map<std::string, double, std::less<>> normal_law_values(const NormalLawParams& normal);

struct DampingParams {
  double restitution = 0.5;
  double local = 0.0;
  double tangential_ratio = 1.0;
};

// Statistics of one quantity across the input fits (informational).
struct RangeSummary {
  std::size_t n = 0;
  double mean = 0, std = 0, std_measurement = 0;
  double min = 0, q1 = 0, median = 0, q3 = 0, max = 0;
  std::optional<std::array<double, 2>> ci95;
};

struct FitValue {
  double value = 0, stderr_ = 0;
  std::array<double, 2> ci95{0, 0};
  std::string unit;
};

struct ProvenanceInput {
  std::string file, sha256, kind, test, log_file, log_sha256;
  std::map<std::string, FitValue> parameters;
};

struct Provenance {
  std::string tool = "graincal", tool_version, command;
  std::vector<std::string> notes;
  std::vector<ProvenanceInput> inputs;
};

struct DemParams {
  ModulusDistribution E;
  double poisson = 0;
  double density_kg_m3 = 0;
  double mu = 0;
  std::optional<double> mu_prep;
  TangentialParams tangential;
  NormalLawParams normal;
  std::optional<RoughnessParams> roughness;
  DampingParams damping;
  std::map<std::string, RangeSummary> ranges;
  Provenance provenance;
  // What the reader accepted but the file should change (a key under its former name), one
  // line each with file:line:column; the tools print them.
  std::vector<std::string> warnings;
};

inline constexpr const char* kDemParamsFormat = "graincal-dem-params";
inline constexpr int kDemParamsVersion = 1;

DemParams parse_dem_params(std::string_view text, const std::string& source_name);
DemParams read_dem_params(const std::string& path);

// TOML text with a comment per key; doubles at %.17g so a read gives the same bits.
std::string format_dem_params(const DemParams& params);
void write_dem_params(const std::string& path, const DemParams& params);

}  // namespace graincal::formats
