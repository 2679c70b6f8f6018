#include "tools/plot/fit_plots.hpp"

#include <cmath>

#include "lib/laws/mindlin_deresiewicz.hpp"
#include "tools/plot/gnuplot.hpp"

namespace graincal::plot {

namespace {
constexpr double um = 1e6;
}

std::string plot_normal_fit(const fit::NormalFitResult& r, const std::filesystem::path& png, const std::string& title) {
  Series data{"data (window)", {}, {}, "points pt 7 ps 0.3 lc rgb '#1f77b4'"};
  Series curve{"fit: Hertz with plastic offset", {}, {}, "lines lw 2 lc rgb '#d62728'"};
  Series resid{"residual", {}, {}, "points pt 7 ps 0.3 lc rgb '#2ca02c'"};
  fit::HertzPlasticOffsetModel model;
  model.poisson = r.poisson;
  model.R_star_m = r.R_star_m;
  double p[4];
  for (int i = 0; i < 4; ++i) p[i] = r.summary.parameters[i].value;
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    data.x.push_back(r.samples[i].y * um);
    data.y.push_back(r.samples[i].x);
    resid.x.push_back(r.samples[i].y * um);
    resid.y.push_back(r.summary.residuals[i] * 1e9);
  }
  const double Fmax = r.summary.window.force_upper_N;
  for (int k = 0; k <= 200; ++k) {
    fit::Sample s;
    s.x = Fmax * std::pow(k / 200.0, 2.0);
    curve.x.push_back(model(p, s) * um);
    curve.y.push_back(s.x);
  }
  Panel top{"normal displacement (um)", "normal force above baseline (N)", {data, curve}, 2.0, false, {}};
  Panel bottom{"normal displacement (um)", "displacement residual (nm)", {resid}, 1.0, false, {}};
  if (!r.samples.empty()) top.vertical_lines_x = bottom.vertical_lines_x = {r.samples.front().y * um, r.samples.back().y * um};
  return render_png(Figure{title + ": normal fit (window between dashed lines)", {top, bottom}}, png);
}

std::string plot_tangent_stiffness(const fit::NormalFitResult& r, const std::filesystem::path& png,
                                   const std::string& title) {
  const auto& k = r.stiffness;
  Series data{"data: smoothed dF/d(delta)", {}, {}, "points pt 7 ps 0.3 lc rgb '#1f77b4'"};
  Series law{"fitted law: tangent stiffness", {}, {}, "lines lw 2 lc rgb '#d62728'"};
  Series hertz{"2E*a (Hertz part)", {}, {}, "lines lw 1 dt 2 lc rgb 'black'"};
  for (std::size_t i = 0; i < k.disp_m.size(); ++i) {
    data.x.push_back(k.disp_m[i] * um), data.y.push_back(k.data_N_per_m[i] * 1e-6);
    law.x.push_back(k.disp_m[i] * um), law.y.push_back(k.law_N_per_m[i] * 1e-6);
    hertz.x.push_back(k.disp_m[i] * um), hertz.y.push_back(k.hertz_2Ea_N_per_m[i] * 1e-6);
  }
  Panel panel{"normal displacement (um)", "tangent stiffness k_n = dF/d(delta) (N/um)", {data, law, hertz}, 1.0, false, {}};
  return render_png(Figure{title + ": normal tangent stiffness", {panel}, 900, 500}, png);
}

std::string plot_tangential_fit(const fit::TangentialFitResult& r, const std::filesystem::path& png,
                                const std::string& title) {
  Panel top{"tangential displacement (um)", "tangential force (N)", {}, 2.0, false, {}};
  Panel bottom{"tangential displacement (um)", "force residual (N)", {}, 1.0, false, {}};
  for (const auto& lf : r.legs) {
    const std::string name = "leg " + std::to_string(lf.leg.index);
    Series data{name + " data", {}, {}, "points pt 7 ps 0.3"};
    for (const auto& s : lf.leg.samples) data.x.push_back(s.x * um), data.y.push_back(s.y);
    top.series.push_back(data);
    if (lf.summary.parameters.size() < 3) continue;
    fit::MindlinLegModel model;
    model.legs = {lf.leg};
    const double p[3] = {lf.summary.parameters[0].value, lf.summary.parameters[1].value, lf.summary.parameters[2].value};
    Series curve{name + " Mindlin-Deresiewicz fit" + (lf.summary.usable ? "" : " (NOT usable)"), {}, {}, "lines lw 2"};
    Series resid{name, {}, {}, "points pt 7 ps 0.3"};
    for (std::size_t i = 0; i < lf.leg.samples.size(); ++i) {
      fit::Sample s = lf.leg.samples[i];
      s.group = 0;
      curve.x.push_back(s.x * um), curve.y.push_back(model(p, s));
      resid.x.push_back(s.x * um), resid.y.push_back(lf.summary.residuals[i]);
    }
    top.series.push_back(curve);
    bottom.series.push_back(resid);
  }
  return render_png(Figure{title + ": tangential fit per shear leg", {top, bottom}}, png);
}

std::string plot_slip_scaling(const fit::SlipScalingResult& s,
                              const std::vector<std::pair<std::string, fit::ShearLegFit>>& legs,
                              const std::filesystem::path& png, const std::string& title) {
  Series ds{"per-leg fit", {}, {}, "points pt 7 ps 1.2"};
  Series kt{"per-leg fit", {}, {}, "points pt 7 ps 1.2"};
  double lo = 1e300, hi = 0;
  for (const auto& [log, lf] : legs) {
    ds.x.push_back(lf.leg.normal_force_N), ds.y.push_back(lf.summary.find("delta_slip_m")->value * um);
    kt.x.push_back(lf.leg.normal_force_N), kt.y.push_back(lf.summary.find("kt0_N_per_m")->value * 1e-6);
    lo = std::min(lo, lf.leg.normal_force_N), hi = std::max(hi, lf.leg.normal_force_N);
  }
  auto curve = [&](const fit::FitSummary& f, const std::string& name, const std::string& style, bool stiffness) {
    Series c{name, {}, {}, style};
    const double mu = f.parameters[0].value, ref = f.parameters[1].value, beta = f.parameters[2].value;
    for (int k = 0; k <= 100; ++k) {
      const double N = 0.8 * lo + (1.2 * hi - 0.8 * lo) * k / 100.0;
      const double d = ref * std::pow(N / s.reference_force_N, beta);
      c.x.push_back(N);
      c.y.push_back(stiffness ? laws::mindlin_initial_stiffness(mu, N, d) * 1e-6 : d * um);
    }
    return c;
  };
  Panel top{"normal force N (N)", "delta_slip (um)",
            {ds, curve(s.mindlin, "joint fit, delta_slip ~ N^(2/3)", "lines lw 2", false),
             curve(s.free, "joint fit, free exponent", "lines lw 1 dt 2", false)}, 1.0, false, {}};
  Panel bottom{"normal force N (N)", "k_t0 = 3 mu N / (2 delta_slip) (N/um)",
               {kt, curve(s.mindlin, "joint fit, Mindlin 2/3", "lines lw 2", true)}, 1.0, false, {}};
  return render_png(Figure{title + ": slip displacement and initial tangential stiffness vs N (data support " +
                               s.preferred + ")", {top, bottom}}, png);
}

}  // namespace graincal::plot
