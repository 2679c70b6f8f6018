#include "tools/commands/fit_document.hpp"

#include "lib/fit/fit_json.hpp"
#include "lib/version.hpp"

namespace graincal::cli {

namespace {

nlohmann::json header_json(const ApparatusLog& log, const std::string& robust, const std::string& tool) {
  nlohmann::json j;
  j["schema"] = "graincal-fit/1";
  j["test"] = to_string(log.test);
  j["specimen"] = log.specimen;
  j["provenance"] = {{"source", log.source_path}, {"sha256", log.source_sha256}, {"tool", tool},
                     {"tool_version", version()}, {"robust_loss", robust}};
  j["metadata"] = log.metadata;
  return j;
}

nlohmann::json normal_json(const fit::NormalFitResult& r) {
  nlohmann::json n = fit::to_json(r.summary);
  n["noise"] = {{"baseline_force_N", r.noise.baseline_force_N}, {"baseline_force_stderr_N", r.noise.baseline_force_stderr_N},
                {"force_sigma_N", r.noise.force_sigma_N}, {"disp_sigma_m", r.noise.disp_sigma_m}, {"approach_rows", r.noise.rows}};
  n["noise"]["source"] = r.noise.source;
  n["scales"] = fit::to_json(r.scales, false);
  n["contact_disp_initial_m"] = r.contact_disp_initial_m;
  n["unloading_recovery"] = r.unloading_recovery ? nlohmann::json(*r.unloading_recovery) : nlohmann::json();
  nlohmann::json pop_ins = nlohmann::json::array();
  for (const auto& p : r.pop_ins)
    pop_ins.push_back({{"row", p.row}, {"force_N", p.force_N}, {"disp_m", p.disp_m}, {"size_m", p.size_m}});
  n["pop_ins"] = pop_ins;
  n["E_star_Pa"] = r.summary.usable || r.summary.point_estimate ? nlohmann::json(r.E_star_Pa) : nlohmann::json();
  n["R_star_m"] = r.R_star_m;
  n["stiffness"] = {{"disp_m", r.stiffness.disp_m}, {"data_N_per_m", r.stiffness.data_N_per_m},
                    {"law_N_per_m", r.stiffness.law_N_per_m}, {"hertz_2Ea_N_per_m", r.stiffness.hertz_2Ea_N_per_m}};
  return n;
}

nlohmann::json tangential_json(const fit::TangentialFitResult& r) {
  nlohmann::json t = fit::to_json(r.combined);
  t["normal_force_N"] = r.normal_force_N;
  t["scales"] = fit::to_json(r.scales, true);
  nlohmann::json legs = nlohmann::json::array();
  for (const auto& lf : r.legs) {
    nlohmann::json l = fit::to_json(lf.summary);
    l["index"] = lf.leg.index;
    l["direction"] = lf.leg.direction;
    l["virgin"] = lf.leg.virgin;
    l["normal_force_N"] = lf.leg.normal_force_N;
    l["normal_force_stderr_N"] = lf.leg.normal_force_stderr_N;
    l["origin_disp_m"] = lf.leg.origin_disp_m;
    l["origin_force_N"] = lf.leg.origin_force_N;
    l["reached_plateau"] = lf.reached_plateau;
    legs.push_back(l);
  }
  t["legs"] = legs;
  return t;
}

// A normal or tangential test has its section's keys at the top; a combined test nests both.
void add_section(nlohmann::json& doc, const nlohmann::json& section, const ApparatusLog& log, const char* key) {
  if (log.test != TestKind::combined)
    for (auto& [k, v] : section.items()) doc[k] = v;
  else
    doc[key] = section;
}

// A point estimate (converged, no intervals) is a result, with its message in the table and
// the JSON ("point_estimate": true); only a fit with no values is a problem.
void add_problem(std::string& problems, const fit::FitSummary& s) {
  if (!s.usable && !s.point_estimate) problems += (problems.empty() ? "" : "; ") + s.message;
}

}  // namespace

LogFit fit_log(const ApparatusLog& log, const FitSettings& settings) {
  LogFit f;
  f.doc = header_json(log, settings.robust, settings.tool);
  if (log.test == TestKind::normal || log.test == TestKind::combined) {
    f.normal = fit::fit_normal_test(log, settings.normal);
    add_section(f.doc, normal_json(*f.normal), log, "normal");
    add_problem(f.problems, f.normal->summary);
  }
  if (log.test == TestKind::tangential || log.test == TestKind::combined) {
    f.tangential = fit::fit_tangential_test(log, settings.tangential);
    add_section(f.doc, tangential_json(*f.tangential), log, "tangential");
    add_problem(f.problems, f.tangential->combined);
  }
  return f;
}

}  // namespace graincal::cli
