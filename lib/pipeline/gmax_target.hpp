#pragma once
// The G_max–p′ target a sample-scale run is compared with, and the error measures.
//  - Hardin form (Hardin & Richart 1963; Hardin & Black 1966):
//        G_max = A · F(e) · p′ⁿ,   F(e) = (B − e)² / (1 + e),   G_max and p′ in kPa
//    e.g. round-grained Ottawa sand: A = 6908, B = 2.17, n = 0.5 (Hardin & Richart 1963).
//  - or measured points (p′, G_max) (and optionally e) interpolated log–log in p′.
// Error measures (what calibration minimises and the report states):
//  - rms_log_error = √(mean_k (ln G_sim,k − ln G_target,k)²), dimensionless (≈ relative RMS);
//  - the exponent n of a least-squares line ln G = ln A + n ln p′ through the simulated
//    points, against the target's n (Hardin: n; points: the same line through the target).
// Units: everything here is SI (Pa); the Hardin constants are applied in kPa at the edge.
#include <optional>
#include <string>
#include <vector>

namespace graincal::pipeline {

struct TargetPoint {
  double p_Pa = 0, G_Pa = 0;
  std::optional<double> void_ratio;
};

struct GmaxTarget {
  enum class Kind { hardin, points };
  Kind kind = Kind::hardin;
  std::string name;          // e.g. "Hardin & Richart (1963), round-grained sand"
  double A = 6908.0;         // kPa^(1−n)
  double B = 2.17;           // F(e) = (B − e)²/(1 + e)
  double n = 0.5;
  std::vector<TargetPoint> points;  // kind = points, sorted by p′
  // Throws std::invalid_argument saying what is wrong (A ≤ 0, n ∉ (0, 1], e ≥ B, < 2 points).
  void validate() const;
  // G_max at p′ and void ratio e (Pa). For points: log–log interpolation (extrapolation
  // along the end segments); e is ignored there.
  double G_Pa(double p_Pa, double void_ratio) const;
  // Target exponent: Hardin's n, or the least-squares slope through the points.
  double exponent() const;
};

double hardin_void_ratio_function(double B, double void_ratio);  // (B − e)²/(1 + e)

struct PowerLaw {
  double A_Pa = 0;  // G = A (p′/p_ref)ⁿ with p_ref = 100 kPa
  double n = 0;
  double rms_log_residual = 0;
};
// Least-squares line through (ln p′, ln G); needs ≥ 2 distinct pressures.
PowerLaw fit_power_law(const std::vector<double>& p_Pa, const std::vector<double>& G_Pa);

double rms_log_error(const std::vector<double>& G_sim_Pa, const std::vector<double>& G_target_Pa);

// One comparison: per pressure the simulated and target G, the errors and the exponents.
struct GmaxComparison {
  std::vector<double> p_Pa, void_ratio, G_sim_Pa, G_target_Pa;
  double rms_log_error = 0;
  // n_target: slope of the target evaluated at the samples' void ratios (like for like);
  // n_target_nominal: the target's own exponent (Hardin n). n_error = n_sim − n_target.
  double n_sim = 0, n_target = 0, n_target_nominal = 0, n_error = 0;
  PowerLaw sim_fit;
};
GmaxComparison compare_with_target(const GmaxTarget& target, const std::vector<double>& p_Pa,
                                   const std::vector<double>& void_ratio, const std::vector<double>& G_sim_Pa);

}  // namespace graincal::pipeline
