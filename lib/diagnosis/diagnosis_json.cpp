#include "lib/diagnosis/diagnosis_json.hpp"

#include <cmath>

#include "lib/fit/fit_json.hpp"

namespace graincal::diagnosis {

namespace {
nlohmann::json number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }
nlohmann::json parameters(const fit::FitSummary& s) {
  const nlohmann::json j = fit::to_json(s);
  return j.contains("parameters") ? j["parameters"] : nlohmann::json::object();
}
}  // namespace

nlohmann::json to_json(const DiagnosisResult& r) {
  nlohmann::json j;
  j["schema"] = "graincal-diagnosis/1";
  j["test"] = r.test;
  j["base_law"] = r.base_law;
  j["base_includes"] = r.base_includes;
  j["usable"] = r.usable;
  j["message"] = r.message;
  j["white_rule"] = r.white_rule;
  j["residual_unit"] = r.residual_unit;
  nlohmann::json steps = nlohmann::json::array();
  for (const auto& s : r.steps) {
    nlohmann::json st;
    st["effect_added"] = s.effect_added;
    st["kept"] = s.kept;
    if (!s.note.empty()) st["note"] = s.note;
    st["parameters"] = parameters(s.fit);
    st["rmse_N"] = number(s.rmse_N);
    st["rmse_residual_unit"] = number(s.fit.goodness.rmse);
    st["bic"] = number(s.fit.goodness.bic);
    st["reduced_chi2"] = number(s.fit.goodness.reduced_chi2);
    st["delta_bic"] = number(s.delta_bic);
    st["verdict"] = s.verdict.verdict();
    st["p_value"] = number(s.verdict.p_value);
    nlohmann::json tests = nlohmann::json::array();
    for (const auto& t : s.verdict.tests)
      tests.push_back({{"name", t.name}, {"statistic", number(t.statistic)}, {"p_value", number(t.p_value)}, {"detail", t.detail}});
    st["tests"] = tests;
    nlohmann::json cands = nlohmann::json::array();
    for (const auto& c : s.trials) {
      nlohmann::json cj{{"effect", c.effect}, {"admissible", c.admissible}, {"rejected_because", c.rejected_because},
                        {"delta_bic", number(c.delta_bic)}, {"max_correlation", number(c.max_correlation)}};
      nlohmann::json own = nlohmann::json::object();
      for (const auto& p : c.own_parameters) own[p.name] = {{"value", number(p.value)}, {"stderr", number(p.std_error)}, {"unit", p.unit}};
      cj["parameters"] = own;
      cands.push_back(cj);
    }
    st["candidates"] = cands;
    steps.push_back(st);
  }
  j["steps"] = steps;
  j["effects_found"] = r.effects_found;
  j["unexplained_structure"] = r.unexplained_structure;
  if (r.unexplained_structure) j["unexplained_where"] = r.unexplained_where;
  j["verdict"] = r.verdict;
  j["verdict_text"] = r.verdict_text;
  if (r.implausible_explanation) {
    const auto& x = *r.implausible_explanation;
    nlohmann::json own = nlohmann::json::object();
    for (std::size_t i = 0; i < x.own_parameters.size(); ++i) {
      const auto& p = x.own_parameters[i];
      nlohmann::json pj{{"value", number(p.value)}, {"stderr", number(p.std_error)}, {"unit", p.unit}};
      if (i < x.plausible.size())
        pj["plausible"] = {{"abs_low", number(x.plausible[i].plausible_low)},
                           {"abs_high", number(x.plausible[i].plausible_high)},
                           {"source", x.plausible[i].why}};
      own[p.name] = pj;
    }
    j["implausible_explanation"] = {{"effect", x.effect},
                                    {"message", x.message},
                                    {"delta_bic", number(x.delta_bic)},
                                    {"p_value", number(x.verdict.p_value)},
                                    {"own_parameters", own},
                                    {"parameters_with_effect", parameters(x.with_effect)},
                                    {"parameters_without", parameters(r.after)}};
  }
  j["error_before"] = {{"rmse_N", number(r.error_before.rmse_N)}, {"rmse_pct_of_max", number(r.error_before.rmse_pct_of_max)}};
  j["error_after"] = {{"rmse_N", number(r.error_after.rmse_N)}, {"rmse_pct_of_max", number(r.error_after.rmse_pct_of_max)}};
  j["parameters_before"] = parameters(r.before);
  j["parameters_after"] = parameters(r.after);
  return j;
}

}  // namespace graincal::diagnosis
