#include "lib/calibration/parameter_ranges.hpp"

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <gsl/gsl_statistics_double.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <stdexcept>

#include "lib/laws/contact_geometry.hpp"
#include "lib/laws/hertz.hpp"
#include "lib/laws/mindlin.hpp"
#include "lib/version.hpp"

namespace graincal::calibration {
namespace {

using nlohmann::json;
using formats::FitValue;
using formats::ModulusDistribution;

// A value at a dotted path ("log.radius1_m"), or null.
const json* at_path(const json& doc, const std::string& path) {
  const json* cur = &doc;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = path.find('.', start);
    const std::string part = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (!cur->is_object() || !cur->contains(part)) return nullptr;
    cur = &(*cur)[part];
    if (dot == std::string::npos) return cur;
    start = dot + 1;
  }
}

// The first number found at one of the paths, times its scale (mm -> m). Metadata carried
// from the log holds text ("0.72"), which is read as a number when the whole of it is one.
std::optional<double> find_number(const json& doc, std::initializer_list<std::pair<const char*, double>> paths) {
  for (const auto& [path, scale] : paths) {
    const json* v = at_path(doc, path);
    if (!v) continue;
    if (v->is_number()) return v->get<double>() * scale;
    if (v->is_object() && v->contains("value") && (*v)["value"].is_number()) return (*v)["value"].get<double>() * scale;
    if (v->is_string()) {
      const std::string text = v->get<std::string>();
      try {
        std::size_t used = 0;
        const double x = std::stod(text, &used);
        if (used == text.size()) return x * scale;
      } catch (const std::exception&) {
      }
    }
  }
  return std::nullopt;
}

std::string find_string(const json& doc, std::initializer_list<const char*> paths) {
  for (const char* path : paths) {
    const json* v = at_path(doc, path);
    if (v && v->is_string()) return v->get<std::string>();
  }
  return {};
}

// One input read into what the ranges need.
struct Result {
  const RangeInput* input = nullptr;
  std::string kind;  // fit | diagnosis
  std::string test;  // normal | tangential | combined
  std::string log_file, log_sha256;
  std::map<std::string, FitValue> parameters;
  std::optional<double> radius1_m, radius2_m, poisson, normal_force_N;
  bool asperity_layer = false;
};

std::map<std::string, FitValue> read_parameters(const json& obj) {
  std::map<std::string, FitValue> out;
  if (!obj.is_object()) return out;
  for (const auto& [name, v] : obj.items()) {
    FitValue f;
    if (v.is_number()) {
      f.value = v.get<double>();
      f.ci95 = {f.value, f.value};
    } else if (v.is_object() && v.contains("value") && v["value"].is_number()) {
      f.value = v["value"].get<double>();
      if (v.contains("stderr") && v["stderr"].is_number()) f.stderr_ = v["stderr"].get<double>();
      if (v.contains("ci95") && v["ci95"].is_array() && v["ci95"].size() == 2 && v["ci95"][0].is_number() &&
          v["ci95"][1].is_number())
        f.ci95 = {v["ci95"][0].get<double>(), v["ci95"][1].get<double>()};
      else
        f.ci95 = {f.value, f.value};
      if (v.contains("unit") && v["unit"].is_string()) f.unit = v["unit"].get<std::string>();
      if (v.value("at_bound", false)) continue;  // an interval that means nothing
    } else {
      continue;
    }
    out[name] = f;
  }
  return out;
}

bool names_asperity_layer(const json& effects) {
  if (!effects.is_array()) return false;
  for (const auto& e : effects) {
    std::string name;
    if (e.is_string()) name = e.get<std::string>();
    else if (e.is_object()) name = e.value("name", e.value("effect", std::string()));
    if (name == "asperity_layer") return true;
  }
  return false;
}

Result read_result(const RangeInput& in) {
  const json& d = in.document;
  Result r;
  r.input = &in;
  const bool diagnosis = d.contains("parameters_after") || d.contains("effects_found");
  r.kind = diagnosis ? "diagnosis" : "fit";
  r.test = find_string(d, {"test", "log.test", "fit.test"});
  r.log_file = find_string(d, {"provenance.source", "log_file", "log.file", "source.file", "log"});
  r.log_sha256 = find_string(d, {"provenance.sha256", "log_sha256", "log.sha256", "source.sha256"});
  r.parameters = read_parameters(diagnosis && d.contains("parameters_after") ? d["parameters_after"]
                                 : d.contains("parameters")                  ? d["parameters"]
                                                                             : json());
  r.radius1_m = find_number(d, {{"radius1_m", 1}, {"log.radius1_m", 1}, {"grains.radius1_m", 1}, {"geometry.radius1_m", 1},
                                {"metadata.radius1_m", 1}, {"metadata.radius1_mm", 1e-3}, {"grains.radius1_mm", 1e-3},
                                {"log.radius1_mm", 1e-3}, {"radius1_mm", 1e-3}});
  r.radius2_m = find_number(d, {{"radius2_m", 1}, {"log.radius2_m", 1}, {"grains.radius2_m", 1}, {"geometry.radius2_m", 1},
                                {"metadata.radius2_m", 1}, {"metadata.radius2_mm", 1e-3}, {"grains.radius2_mm", 1e-3},
                                {"log.radius2_mm", 1e-3}, {"radius2_mm", 1e-3}});
  r.poisson = find_number(d, {{"poisson", 1}, {"log.poisson", 1}, {"grains.poisson", 1}, {"geometry.poisson", 1}, {"metadata.poisson", 1}});
  r.normal_force_N = find_number(d, {{"normal_force_N", 1}, {"log.normal_force_N", 1}, {"parameters.normal_force_N", 1},
                                     {"normal_force_setpoint_N", 1}, {"log.normal_force_setpoint_N", 1},
                                     {"metadata.normal_force_setpoint_N", 1}});
  r.asperity_layer = names_asperity_layer(d.contains("effects_found") ? d["effects_found"] : json());
  return r;
}

double mean_of(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

}  // namespace

formats::RangeSummary summarize(std::vector<double> values, const std::vector<double>& stderrs) {
  formats::RangeSummary r;
  r.n = values.size();
  if (values.empty()) return r;
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  r.mean = gsl_stats_mean(values.data(), 1, n);
  r.std = n > 1 ? gsl_stats_sd_m(values.data(), 1, n, r.mean) : 0.0;
  r.min = values.front();
  r.max = values.back();
  r.q1 = gsl_stats_quantile_from_sorted_data(values.data(), 1, n, 0.25);
  r.median = gsl_stats_median_from_sorted_data(values.data(), 1, n);
  r.q3 = gsl_stats_quantile_from_sorted_data(values.data(), 1, n, 0.75);
  double ss = 0;
  for (double s : stderrs) ss += s * s;
  r.std_measurement = stderrs.empty() ? 0.0 : std::sqrt(ss / static_cast<double>(stderrs.size()));
  return r;
}

double mindlin_stiffness_ratio(double kt0, double N, double R1, double R2, double E, double nu, StiffnessRatio* out) {
  const ContactGeometry geometry(R1, R2, nu);  // validates radii and ν
  if (!(E > 0)) throw std::invalid_argument("stiffness ratio: E must be > 0");
  if (!(N > 0)) throw std::invalid_argument("stiffness ratio: the normal force must be > 0");
  if (!(kt0 > 0)) throw std::invalid_argument("stiffness ratio: k_t0 must be > 0");
  const double R_star = geometry.R_star();
  const double E_star = effective_modulus(E, nu);
  const double G_star = effective_shear_modulus(E, nu);
  const double delta = laws::hertz_overlap_at_force(N, E_star, R_star);
  const double a = laws::hertz_contact_radius(delta, R_star);
  const double kt_mindlin = laws::mindlin_no_slip_stiffness(G_star, a);
  if (out) {
    out->kt0_N_per_m = kt0;
    out->normal_force_N = N;
    out->R_star_m = R_star;
    out->E_Pa = E;
    out->poisson = nu;
    out->contact_radius_m = a;
    out->G_star_Pa = G_star;
    out->mindlin_kt_N_per_m = kt_mindlin;
    out->ratio = kt0 / kt_mindlin;
  }
  return kt0 / kt_mindlin;
}

ParameterRanges derive_parameter_ranges(const std::vector<RangeInput>& inputs, const RangeSettings& settings) {
  ParameterRanges out;
  formats::DemParams& p = out.params;

  // One result per log: a diagnosis supersedes a fit of the same log (by hash or name).
  std::vector<Result> results;
  for (const auto& in : inputs) {
    Result r = read_result(in);
    if (in.document.contains("usable") && in.document["usable"].is_boolean() && !in.document["usable"].get<bool>()) {
      out.warnings.push_back(in.file + ": marked not usable by its fit, skipped");
      continue;
    }
    const std::string key = !r.log_sha256.empty() ? r.log_sha256 : !r.log_file.empty() ? r.log_file : in.file;
    auto same = std::find_if(results.begin(), results.end(), [&](const Result& o) {
      const std::string k = !o.log_sha256.empty() ? o.log_sha256 : !o.log_file.empty() ? o.log_file : o.input->file;
      return k == key;
    });
    if (same == results.end()) {
      results.push_back(r);
    } else if (r.kind == "diagnosis" && same->kind == "fit") {
      if (r.test.empty()) r.test = same->test;
      using Field = std::optional<double> Result::*;
      for (Field field : {&Result::radius1_m, &Result::radius2_m, &Result::poisson, &Result::normal_force_N})
        if (!(r.*field)) r.*field = (*same).*field;
      out.warnings.push_back(in.file + ": diagnosis supersedes the fit " + same->input->file + " of the same log");
      *same = r;
    } else if (r.kind == "fit" && same->kind == "diagnosis") {
      using Field = std::optional<double> Result::*;
      for (Field field : {&Result::radius1_m, &Result::radius2_m, &Result::poisson, &Result::normal_force_N})
        if (!((*same).*field)) (*same).*field = r.*field;
      if (same->test.empty()) same->test = r.test;
      out.warnings.push_back(same->input->file + ": diagnosis supersedes the fit " + in.file + " of the same log");
    } else {
      out.warnings.push_back(in.file + ": a second result for the log " + key + ", kept the first");
    }
  }

  std::vector<const Result*> normal, tangential;
  bool asperity = false;
  for (const auto& r : results) {
    asperity = asperity || r.asperity_layer;
    if (r.parameters.count("E_Pa")) normal.push_back(&r);
    if (r.parameters.count("mu") && (r.test == "tangential" || r.test == "combined" || r.parameters.count("kt0_N_per_m")))
      tangential.push_back(&r);
    if (!r.parameters.count("E_Pa") && !r.parameters.count("mu"))
      out.warnings.push_back(r.input->file + ": neither E_Pa nor mu among its parameters, skipped");
  }
  if (normal.empty()) throw std::invalid_argument("params: no normal-test result with E_Pa among the inputs");
  if (tangential.empty()) throw std::invalid_argument("params: no tangential-test result with mu among the inputs");

  // Poisson's ratio: the command line, else the logs' (they must agree).
  std::optional<double> nu = settings.poisson;
  if (!nu) {
    for (const auto& r : results) {
      if (!r.poisson) continue;
      if (nu && std::abs(*nu - *r.poisson) > 1e-12)
        throw std::invalid_argument("params: the logs disagree on Poisson's ratio (" + std::to_string(*nu) + " vs " +
                                    std::to_string(*r.poisson) + " in " + r.input->file + "); give --poisson");
      nu = r.poisson;
    }
  }
  if (!nu) throw std::invalid_argument("params: no Poisson's ratio in the inputs; give --poisson");
  p.poisson = *nu;
  p.density_kg_m3 = settings.density_kg_m3;

  // E across grains.
  std::vector<double> E, E_se, offsets, crush;
  for (const Result* r : normal) {
    E.push_back(r->parameters.at("E_Pa").value);
    E_se.push_back(r->parameters.at("E_Pa").stderr_);
    if (r->parameters.count("plastic_offset_m")) offsets.push_back(r->parameters.at("plastic_offset_m").value);
    for (const char* k : {"soft_start_force_N", "soft_start_force_N"})
      if (r->parameters.count(k)) {
        crush.push_back(r->parameters.at(k).value);
        break;
      }
  }
  formats::RangeSummary Er = summarize(E, E_se);
  p.ranges["E_Pa"] = Er;
  const double between = between_test_std(Er);
  ModulusDistribution& dist = p.E;
  dist.mean_Pa = Er.mean;
  dist.seed = settings.seed;
  dist.kind = settings.E_kind.value_or(E.size() >= 2 ? ModulusDistribution::Kind::lognormal
                                                     : ModulusDistribution::Kind::fixed);
  if (dist.kind != ModulusDistribution::Kind::fixed && between > 0) {
    dist.std_Pa = between;
    dist.min_Pa = std::max(Er.mean - settings.truncation_sigmas * between, 0.1 * Er.mean);
    dist.max_Pa = Er.mean + settings.truncation_sigmas * between;
  } else {
    if (dist.kind != ModulusDistribution::Kind::fixed)
      p.provenance.notes.push_back("E: the spread across grains is within the fits' own error, so E is one value");
    dist.kind = ModulusDistribution::Kind::fixed;
  }

  // μ across tests.
  std::vector<double> mu, mu_se;
  for (const Result* r : tangential) {
    mu.push_back(r->parameters.at("mu").value);
    mu_se.push_back(r->parameters.at("mu").stderr_);
  }
  p.ranges["mu"] = summarize(mu, mu_se);
  p.mu = p.ranges["mu"].mean;
  p.mu_prep = settings.mu_prep;

  // k_t0 / (8 G* a) per tangential log.
  double w_sum = 0, wr_sum = 0;
  std::vector<double> ratios, ratio_se;
  for (const Result* r : tangential) {
    if (!r->parameters.count("kt0_N_per_m")) continue;
    if (!r->radius1_m || !r->radius2_m || !r->normal_force_N) {
      out.warnings.push_back(r->input->file + ": no radius1_m/radius2_m/normal_force_N, so no k_t ratio from it");
      continue;
    }
    StiffnessRatio s;
    s.file = r->input->file;
    const Result* same_pair = nullptr;
    for (const Result* n : normal)
      if (n->radius1_m && n->radius2_m &&
          ((std::abs(*n->radius1_m - *r->radius1_m) < 1e-9 && std::abs(*n->radius2_m - *r->radius2_m) < 1e-9) ||
           (std::abs(*n->radius1_m - *r->radius2_m) < 1e-9 && std::abs(*n->radius2_m - *r->radius1_m) < 1e-9)))
        same_pair = n;
    const double Ei = same_pair ? same_pair->parameters.at("E_Pa").value : Er.mean;
    s.E_stderr = same_pair ? same_pair->parameters.at("E_Pa").stderr_
                           : (E.size() > 1 ? Er.std / std::sqrt(static_cast<double>(E.size())) : E_se[0]);
    s.E_source = same_pair ? "normal test of the same grain pair (" + same_pair->input->file + ")"
                           : "mean E of the normal tests (no normal test of this grain pair)";
    const FitValue& kt = r->parameters.at("kt0_N_per_m");
    mindlin_stiffness_ratio(kt.value, *r->normal_force_N, *r->radius1_m, *r->radius2_m, Ei, *nu, &s);
    s.kt0_stderr = kt.stderr_;
    const double rel = std::hypot(kt.stderr_ / kt.value, (2.0 / 3.0) * s.E_stderr / Ei);
    s.ratio_stderr = s.ratio * rel;
    out.stiffness_ratios.push_back(s);
    ratios.push_back(s.ratio);
    ratio_se.push_back(s.ratio_stderr);
    if (s.ratio_stderr > 0) {
      w_sum += 1.0 / (s.ratio_stderr * s.ratio_stderr);
      wr_sum += s.ratio / (s.ratio_stderr * s.ratio_stderr);
    }
  }
  p.tangential.law = "mindlin";
  p.tangential.kt_ratio = 1.0;
  if (!ratios.empty()) {
    formats::RangeSummary rr = summarize(ratios, ratio_se);
    double m, se;
    if (w_sum > 0 && ratio_se.end() == std::find(ratio_se.begin(), ratio_se.end(), 0.0)) {
      m = wr_sum / w_sum;
      // the logs' scatter about each other, when larger than their stated errors allow,
      // says the errors are too small: take the larger of the two
      se = std::max(std::sqrt(1.0 / w_sum),
                    ratios.size() > 1 ? rr.std / std::sqrt(static_cast<double>(ratios.size())) : 0.0);
    } else {
      m = mean_of(ratios);
      se = ratios.size() > 1 ? rr.std / std::sqrt(static_cast<double>(ratios.size())) : 0.0;
    }
    rr.ci95 = std::array<double, 2>{m - 1.959963984540054 * se, m + 1.959963984540054 * se};
    p.ranges["kt_ratio"] = rr;
    out.kt_ratio_measured = m;
    out.kt_ratio_measured_stderr = se;
    const bool shows_ratio = (*rr.ci95)[0] > 1.0 || (*rr.ci95)[1] < 1.0;
    if (shows_ratio) {
      p.tangential.kt_ratio = m;
      p.provenance.notes.push_back("tangential.kt_ratio: the fitted k_t0 over Mindlin's 8 G* a, inverse-variance mean of " +
                                   std::to_string(ratios.size()) + " tangential logs; its 95 % interval excludes 1");
    } else {
      p.provenance.notes.push_back("tangential.kt_ratio = 1: the measured ratio's 95 % interval includes 1 (see [ranges.kt_ratio])");
    }
  }

  if (asperity) {
    formats::RoughnessParams rough;
    rough.model = "asperity_layer";
    if (offsets.empty())
      out.warnings.push_back("a diagnosis found an asperity layer but no result gives plastic_offset_m");
    rough.plastic_offset_m = mean_of(offsets);
    if (!crush.empty()) rough.soft_start_force_N = mean_of(crush);
    if (!offsets.empty()) {
      p.ranges["plastic_offset_m"] = summarize(offsets, {});
      p.roughness = rough;
    }
  }

  p.damping.restitution = settings.restitution;
  p.damping.local = settings.local_damping;
  p.damping.tangential_ratio = 1.0;

  p.provenance.tool = "graincal";
  p.provenance.tool_version = graincal::version();
  p.provenance.notes.push_back("material.density_kg_m3 is not measured by the apparatus: set by --density-kg-m3");
  p.provenance.notes.push_back("damping.restitution and damping.local are not fitted: set by --restitution, --local-damping");
  for (const auto& r : results) {
    formats::ProvenanceInput pi;
    pi.file = r.input->file;
    pi.sha256 = r.input->sha256;
    pi.kind = r.kind;
    pi.test = r.test;
    pi.log_file = r.log_file;
    pi.log_sha256 = r.log_sha256;
    pi.parameters = r.parameters;
    p.provenance.inputs.push_back(std::move(pi));
  }
  return out;
}

std::vector<double> draw_moduli(const formats::ModulusDistribution& d, std::size_t n) {
  std::vector<double> out(n, d.mean_Pa);
  if (d.is_fixed() || n == 0) return out;
  std::unique_ptr<gsl_rng, void (*)(gsl_rng*)> rng(gsl_rng_alloc(gsl_rng_mt19937), gsl_rng_free);
  gsl_rng_set(rng.get(), static_cast<unsigned long>(d.seed));
  const double lo = std::max(d.min_Pa, 0.0);
  // Lognormal with the given mean m and std s of E: σ² = ln(1 + s²/m²), μ = ln m − σ²/2.
  const double sigma_l = std::sqrt(std::log1p((d.std_Pa / d.mean_Pa) * (d.std_Pa / d.mean_Pa)));
  const double mu_l = std::log(d.mean_Pa) - 0.5 * sigma_l * sigma_l;
  for (auto& e : out) {
    for (int tries = 0;; ++tries) {
      if (tries == 100000)
        throw std::invalid_argument("E distribution: truncation [min, max] keeps almost no draws");
      const double v = d.kind == formats::ModulusDistribution::Kind::normal
                           ? d.mean_Pa + gsl_ran_gaussian_ziggurat(rng.get(), d.std_Pa)
                           : gsl_ran_lognormal(rng.get(), mu_l, sigma_l);
      if (v > lo && v <= d.max_Pa) {
        e = v;
        break;
      }
    }
  }
  return out;
}

double between_test_std(const formats::RangeSummary& r) {
  if (r.n < 2) return 0.0;
  return std::sqrt(std::max(0.0, r.std * r.std - r.std_measurement * r.std_measurement));
}

std::vector<double> draw_friction(const formats::RangeSummary& mu_range, double mean, double truncation_sigmas,
                                  std::uint64_t seed, std::size_t n) {
  formats::ModulusDistribution d;  // the truncated-normal draw of E, on μ's numbers
  d.kind = formats::ModulusDistribution::Kind::normal;
  d.mean_Pa = mean;
  d.std_Pa = between_test_std(mu_range);
  d.min_Pa = std::max(0.0, mean - truncation_sigmas * d.std_Pa);
  d.max_Pa = mean + truncation_sigmas * d.std_Pa;
  d.seed = seed;
  return draw_moduli(d, n);
}

}  // namespace graincal::calibration
