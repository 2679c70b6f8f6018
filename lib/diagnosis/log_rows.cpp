#include "lib/diagnosis/log_rows.hpp"

#include <gsl/gsl_fit.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "data_formats/log/phase_segmentation.hpp"
#include "lib/effects/asperity_layer.hpp"
#include "lib/effects/normal_base.hpp"
#include "lib/effects/tangential_base.hpp"
#include "lib/fit/log_access.hpp"
#include "lib/fit/log_scales.hpp"
#include "lib/fit/noise_floor.hpp"
#include "lib/fit/tangential_fit.hpp"
#include "lib/laws/hertz_plastic_offset.hpp"
#include "lib/laws/mindlin_deresiewicz.hpp"

namespace graincal::diagnosis {

namespace {

using effects::Row;
using effects::RowKind;

PreparedLog prepare_normal(const ApparatusLog& log, const std::string& base_law) {
  PreparedLog out;
  out.base_law = base_law;
  auto data = std::make_shared<effects::Data>();
  // Resolutions, starts and bounds from the log's own scales (lib/fit/log_scales.hpp), as
  // the fits take them: the same log in other units gives the same diagnosis.
  const fit::LogScales scales = fit::log_scales(log);
  const double res_F = scales.force_resolution.step, res_d = scales.disp_resolution.step;
  const ContactGeometry geometry = fit::geometry_of(log);
  const auto phases = fit::phases_of(log, res_F, res_d);
  const auto& F = log.normal_force_N;
  const auto& D = log.normal_disp_m;
  const auto& t = log.time_s;
  const fit::LoadingBranch branch = fit::first_loading_branch(phases, F);
  if (!branch.found) {
    out.message = "no loading branch in this log (no 'load' phase that carries the force to half its peak): nothing "
                  "to diagnose; a log with a phase column names it 'load'";
    return out;
  }
  std::size_t ab = branch.begin, ae = branch.begin;
  const fit::NoiseFloor noise = fit::branch_noise_floor(log, phases, branch, scales, &ab, &ae);
  const double Fb = noise.baseline_force_N;
  const double threshold = 3.0 * noise.force_sigma_N;
  const double F_lo = std::max(2.0 * res_F, threshold);
  std::size_t contact = log.rows();
  for (std::size_t i = std::min(ab, branch.begin); i + 5 <= log.rows(); ++i) {
    bool above = true;
    for (std::size_t j = i; j < i + 5 && above; ++j) above = F[j] - Fb > threshold;
    if (above) { contact = i; break; }
  }
  if (contact >= log.rows()) {
    out.message = "force never stays above the noise floor (3 sigma_F = " + std::to_string(threshold) +
                  " N above the baseline) for 5 rows: no contact to diagnose; if the load cell is finer than " +
                  fit::describe(scales.force_resolution, "N") + ", declare force_resolution_N";
    return out;
  }
  // Free rows end well before the force leaves the floor: the contact starts before its
  // force clears 3 sigma_F, as long before as the force then takes to climb that far again
  // (a tare between two load-cell steps reads +-res/2 and inflates sigma_F 2x: a fixed
  // 10-row margin left rows in contact among the free ones, a false trend at 0.04 N).
  std::size_t rise = 0;
  while (contact + rise < log.rows() && F[contact + rise] - Fb <= 2.0 * threshold) ++rise;
  const std::size_t free_margin = 10 + 2 * rise;
  const auto kinds = phase_kind_per_row(phases, log.rows());
  double carried = -1e300;
  for (std::size_t i = ab; i < log.rows(); ++i) {
    if (i >= contact) carried = std::max(carried, F[i]);
    Row r;
    r.t = t[i];
    r.log_row = i;
    if (i < contact && kinds[i] == PhaseKind::approach && i + free_margin < contact) {
      r.kind = RowKind::free;
      r.x = F[i];
      r.y = F[i];
    } else if (i >= contact && F[i] - Fb >= F_lo &&
               (kinds[i] == PhaseKind::load || kinds[i] == PhaseKind::hold || kinds[i] == PhaseKind::unload)) {
      r.kind = RowKind::contact;
      r.x = F[i];
      r.y = D[i];
      r.carried = carried;
      data->max_force_N = std::max(data->max_force_N, F[i] - Fb);
    } else {
      continue;
    }
    data->rows.push_back(r);
  }
  for (const Phase& p : phases)
    if (p.kind == PhaseKind::hold && p.end > p.begin + 2) data->holds.push_back({t[p.begin], t[p.end - 1]});
  data->duration_s = t.back() - t.front();
  data->force_sigma_N = noise.force_sigma_N;
  data->disp_sigma_m = noise.disp_sigma_m;
  data->force_resolution_N = res_F;
  data->disp_resolution_m = res_d;

  // Starting values: F^{2/3} linear in δ on the upper half of the first loading branch.
  std::vector<double> xs, ys;
  for (std::size_t i = branch.begin; i < branch.end; ++i)
    if (F[i] - Fb >= 0.5 * data->max_force_N) xs.push_back(D[i]), ys.push_back(std::cbrt((F[i] - Fb) * (F[i] - Fb)));
  // The log's scales for the parameters: the travel from the contact to the peak of the
  // branch, its force, and the modulus a Hertz contact needs to carry one over the other.
  std::size_t peak = branch.begin;
  for (std::size_t i = branch.begin; i < branch.end; ++i)
    if (F[i] > F[peak]) peak = i;
  const double travel = D[peak] - D[contact] > 0 ? D[peak] - D[contact] : scales.disp_span_m;
  const double force_scale = std::max(data->max_force_N, F_lo);
  const double E_scale = 2.0 * (1.0 - geometry.nu * geometry.nu) * 3.0 / (4.0 * std::sqrt(geometry.R_star())) *
                         force_scale / std::pow(travel, 1.5);
  double E0 = E_scale, origin = D[contact];
  if (xs.size() >= 3) {
    double c0, c1, c00, c01, c11, ss;
    gsl_fit_linear(xs.data(), 1, ys.data(), 1, xs.size(), &c0, &c1, &c00, &c01, &c11, &ss);
    if (c1 > 0) {
      const double E_star = 3.0 * std::pow(c1, 1.5) / (4.0 * std::sqrt(geometry.R_star()));
      E0 = 2.0 * (1.0 - geometry.nu * geometry.nu) * E_star;
      origin = -c0 / c1;
    }
  }
  effects::HertzBase hertz{geometry.nu, geometry.R_star()};
  const auto& desc = laws::hertz_plastic_offset_parameters();
  // Six decades of modulus about the log's scale either way; the contact point within the
  // log's displacement span (three spans either side of its readings); the offset within
  // ten travels.
  const double d_lo = *std::min_element(D.begin(), D.end()), span = scales.disp_span_m;
  const double contact_lo = d_lo - 3.0 * span, contact_hi = d_lo + 4.0 * span;
  out.base_specs = {{"E_Pa", "Pa", std::clamp(E0, 1e-3 * E_scale, 1e3 * E_scale), 1e-6 * E_scale, 1e6 * E_scale,
                     E_scale, false}};
  if (base_law == "hertz") {
    out.base_layer = effects::erase(hertz);
    out.base_specs.push_back({"contact_disp_m", "m", origin, contact_lo, contact_hi, travel, false});
  } else {
    out.base_layer = effects::erase(effects::AsperityLayer<effects::HertzBase>{hertz});
    const double d0 = std::clamp(origin - D[contact], 2e-3 * travel, travel);
    out.base_specs.push_back({"contact_disp_m", "m", D[contact], contact_lo, contact_hi, travel, false});
    out.base_specs.push_back({"plastic_offset_m", "m", d0, 0.0, 10.0 * travel, travel, false});
    // F_y well below the window's lowest force makes the layer a sharp offset, collinear
    // with contact_disp_m: bound it at a third of that force.
    out.base_specs.push_back({"soft_start_force_N", "N", 0.05 * force_scale, F_lo / 3.0, force_scale, force_scale,
                              false});
    out.base_includes = {"asperity_layer"};
  }
  // First weights: Hertz slope at E0.
  const double E_star0 = effective_modulus(out.base_specs[0].initial, geometry.nu);
  for (std::size_t k = 0; k < data->rows.size(); ++k) {
    const Row& r = data->rows[k];
    fit::Sample s;
    s.x = r.x;
    s.y = r.y;
    s.t = r.t;
    s.group = int(k);
    if (r.kind == RowKind::free) {
      s.sigma = noise.force_sigma_N;
    } else {
      const double f = std::max(r.x - Fb, F_lo);
      const double c = 2.0 / 3.0 * laws::hertz_overlap_at_force(f, E_star0, geometry.R_star()) / f;
      s.sigma = std::sqrt(noise.disp_sigma_m * noise.disp_sigma_m + c * c * noise.force_sigma_N * noise.force_sigma_N);
    }
    out.samples.push_back(s);
  }
  out.data = data;
  return out;
}

PreparedLog prepare_tangential(const ApparatusLog& log, const std::string& base_law) {
  PreparedLog out;
  out.base_law = base_law;
  out.tangential = true;
  fit::TangentialFitSettings settings;
  const fit::LogScales scales = fit::log_scales(log);
  const double res_T = scales.tangential_force_resolution.step;
  double sT = 0, sd = 0;
  const auto legs = fit::extract_shear_legs(log, settings, &sT, &sd);
  if (legs.empty()) {
    out.message = "no shear legs in this log: nothing to diagnose";
    return out;
  }
  auto data = std::make_shared<effects::Data>();
  data->force_sigma_N = sT;
  data->disp_sigma_m = sd;
  data->force_resolution_N = res_T;
  data->disp_resolution_m = scales.tangential_disp_resolution.step;
  double mu0 = 0, N0 = 0;
  for (const auto& leg : legs) {
    effects::LegInfo info;
    // The origin displacement from a line through 10 rows of the ramp (start of a virgin
    // leg, end of the leg before a reversal) rather than one noisy reading: at k_t0 ~ 5e5
    // N/m a single 0.01 um reading error is 5 mN on the whole rising branch.
    info.origin_disp_m = leg.origin_disp_m;
    {
      const auto& D = log.tangential_disp_m;
      const auto& T = log.time_s;
      auto line = [&](std::size_t b, std::size_t e, double& c0, double& c1) {
        double c00, c01, c11, ss;
        return e > b + 3 && gsl_fit_linear(T.data() + b, 1, D.data() + b, 1, e - b, &c0, &c1, &c00, &c01, &c11, &ss) == 0;
      };
      double a0, a1, b0, b1;
      if (leg.virgin) {
        if (line(leg.begin, std::min(leg.begin + 10, leg.end), a0, a1)) info.origin_disp_m = a0 + a1 * T[leg.begin];
      } else {
        // A reversal: where the ramps before and after it meet (robust to a phase
        // boundary one row off).
        const std::size_t pe = legs[data->legs.size() - 1].end;
        if (pe >= 12 && line(pe - 12, pe - 2, a0, a1) && line(leg.begin + 2, std::min(leg.begin + 12, leg.end), b0, b1) &&
            std::abs(a1 - b1) > 0) {
          const double t_apex = (b0 - a0) / (a1 - b1);
          info.origin_disp_m = a0 + a1 * t_apex;
        }
      }
    }
    info.origin_force_N = leg.origin_force_N;
    if (leg.virgin && leg.begin < 10 && leg.end > leg.begin + 12) {
      // A log that starts with the sled already moving (LBS-T10: first reading 0.05 um,
      // 0.02 N): T = To + f(d - do) from that reading puts To into the plateau and a
      // constant offset on the whole rising branch. The contact left rest, at zero force,
      // somewhere before the first row: that displacement is fitted with the law
      // (first_leg_origin_m, lib/effects/tangential_base.hpp). The initial ramp,
      // extrapolated in time to a zero reading, only starts it: a line through the first
      // 10 rows of the concave Mindlin start reaches zero 26 nm before the fitted origin on
      // LBS-T02, and held fixed that offset made a series compliance "significant".
      // The start is kept within [-3, +0.5] rows of the first reading: a sled friction s
      // puts the zero reading s/k_t0 before the contact's origin (3.5 rows at 75 mN,
      // 10 N), and the fit moves the origin from there.
      const auto& T = log.tangential_force_N;
      const auto& D = log.tangential_disp_m;
      const auto& tt = log.time_s;
      double f0, f1, d0, d1, c00, c01, c11, ss;
      const std::size_t b = leg.begin, e = leg.begin + 10;
      if (gsl_fit_linear(tt.data() + b, 1, D.data() + b, 1, e - b, &d0, &d1, &c00, &c01, &c11, &ss) == 0) {
        const double dt = tt[b + 1] - tt[b];
        double t_rest = tt[b];
        if (gsl_fit_linear(tt.data() + b, 1, T.data() + b, 1, e - b, &f0, &f1, &c00, &c01, &c11, &ss) == 0 &&
            std::abs(f1) > 0 && std::isfinite(-f0 / f1))
          t_rest = std::clamp(-f0 / f1, tt[b] - 3 * dt, tt[b] + 0.5 * dt);
        info.origin_disp_m = d0 + d1 * t_rest;  // starting value of first_leg_origin_m
        info.origin_force_N = 0.0;
        info.origin_fitted = true;
      }
    }
    if (leg.virgin && leg.begin >= 10) {
      // A first leg from rest: the contact force at its origin is the load cell's reading
      // while idle, whose mean over the rest rows is known to far better than the one
      // reading at the leg's start (one 0.02 N step there offsets the whole rising branch).
      const auto& T = log.tangential_force_N;
      double lo = 1e300, hi = -1e300, sum = 0;
      for (std::size_t i = leg.begin - 10; i < leg.begin; ++i) lo = std::min(lo, T[i]), hi = std::max(hi, T[i]), sum += T[i];
      if (hi - lo <= 4 * res_T + 6 * sT) info.origin_force_N = sum / 10.0;
    }
    if (!leg.virgin && !data->legs.empty()) {
      // A reversal from full sliding: the force there is the previous leg's plateau, flat
      // over its last rows, so their mean is the origin force; one reading at the apex
      // carries the whole noise + quantisation error into every row of the new leg (a
      // constant offset of the returning branch that sled_friction then "explains").
      const auto& prev = legs[data->legs.size() - 1].samples;
      if (prev.size() >= 20) {
        double lo = 1e300, hi = -1e300, sum = 0;
        for (std::size_t i = prev.size() - 10; i < prev.size(); ++i)
          lo = std::min(lo, prev[i].y), hi = std::max(hi, prev[i].y), sum += prev[i].y;
        const double mean = sum / 10.0;
        if (hi - lo <= 0.05 * std::abs(mean) + 4 * res_T) info.origin_force_N = mean;
      }
    }
    info.normal_force_N = leg.normal_force_N;
    info.normal_force_stderr_N = leg.normal_force_stderr_N;
    info.direction = leg.direction;
    info.virgin = leg.virgin;
    info.origin_moving = !leg.virgin || leg.begin < 10;  // rest rows before the first leg: sled idle
    info.end_disp_m = leg.samples.empty() ? leg.origin_disp_m : leg.samples.back().x;
    info.travel_m = std::abs(info.end_disp_m - leg.origin_disp_m);
    if (!leg.samples.empty()) {
      const std::size_t m = std::min<std::size_t>(10, leg.samples.size());
      double sum = 0;
      for (std::size_t i = leg.samples.size() - m; i < leg.samples.size(); ++i) sum += leg.samples[i].y;
      info.end_force_N = sum / double(m);
    }
    const int li = int(data->legs.size());
    data->legs.push_back(info);
    for (const auto& s : leg.samples) {
      Row r;
      r.kind = RowKind::shear;
      r.t = s.t;
      r.x = s.x;
      r.y = s.y;
      r.leg = li;
      r.log_row = leg.begin + std::size_t(&s - leg.samples.data());
      data->rows.push_back(r);
      data->max_force_N = std::max(data->max_force_N, std::abs(s.y));
    }
    const auto& last = leg.samples.back();
    mu0 += (leg.virgin ? std::abs(last.y) : 0.5 * std::abs(last.y - leg.origin_force_N)) / leg.normal_force_N;
    N0 += leg.normal_force_N;
  }
  mu0 /= double(legs.size());
  N0 /= double(legs.size());
  data->duration_s = log.time_s.back() - log.time_s.front();
  // δ_slip start: force reaching 60 % of μN on the first leg ≈ 0.45 δ_slip... use the
  // initial slope over the first rows instead: k_t0 = 3μN/(2δ_slip).
  // The first leg's travel: the scale of δ_slip and of where the contact left rest.
  double travel = 0;
  {
    const auto& s = legs.front().samples;
    double lo = s.empty() ? 0 : s.front().x, hi = lo;
    for (const auto& p : s) lo = std::min(lo, p.x), hi = std::max(hi, p.x);
    travel = hi - lo > 0 ? hi - lo : scales.tangential_disp_span_m;
  }
  double ds0 = 0.1 * travel;
  {
    const auto& s = legs.front().samples;
    std::vector<double> x, y;
    for (const auto& p : s)
      if (std::abs(p.y - legs.front().origin_force_N) < 0.4 * mu0 * N0) x.push_back(p.x), y.push_back(p.y);
    if (x.size() >= 3) {
      double c0, c1, c00, c01, c11, ss;
      gsl_fit_linear(x.data(), 1, y.data(), 1, x.size(), &c0, &c1, &c00, &c01, &c11, &ss);
      if (std::abs(c1) > 0) ds0 = std::clamp(3 * mu0 * N0 / (2 * std::abs(c1)), 1e-4 * travel, 10.0 * travel);
    }
  }
  const auto& desc = laws::mindlin_deresiewicz_parameters();
  out.base_specs = {{"mu", "1", std::clamp(mu0, 2e-3, 2.9), desc[0].lower, desc[0].upper, 0.1, false},
                    {"delta_slip_m", "m", ds0, 1e-5 * travel, 100.0 * travel, 0.05 * travel, false}};
  const bool fitted_origin = !data->legs.empty() && data->legs.front().origin_fitted;
  if (fitted_origin) {
    // Where the contact left rest: within 5 % of the leg's travel of the extrapolated ramp
    // (a micrometre on the bench, tens of rows); the scale, 5e-4 of the travel (nanometres
    // there), is the size of the question.
    const double o = data->legs.front().origin_disp_m;
    out.base_specs.push_back({"first_leg_origin_m", "m", o, o - 0.05 * travel, o + 0.05 * travel, 5e-4 * travel, false});
  }
  out.base_layer = effects::erase(effects::MindlinBase{fitted_origin});
  for (std::size_t k = 0; k < data->rows.size(); ++k) {
    fit::Sample s;
    s.x = data->rows[k].x;
    s.y = data->rows[k].y;
    s.t = data->rows[k].t;
    s.sigma = sT;
    s.group = int(k);
    out.samples.push_back(s);
  }
  out.data = data;
  return out;
}

}  // namespace

PreparedLog prepare_log(const ApparatusLog& log, const std::string& base_law_in) {
  std::string base = base_law_in;
  if (base.empty()) base = log.test == TestKind::tangential ? "mindlin_deresiewicz" : "hertz_plastic_offset";
  if (base == "hertz" || base == "hertz_plastic_offset") return prepare_normal(log, base);
  if (base == "mindlin_deresiewicz") return prepare_tangential(log, base);
  throw std::invalid_argument("diagnosis: unknown base law '" + base +
                              "'; known: hertz, hertz_plastic_offset, mindlin_deresiewicz");
}

}  // namespace graincal::diagnosis
