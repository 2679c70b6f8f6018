#pragma once
// Mindlin–Deresiewicz tangential law for a whole shear history at constant normal force N:
// virgin curve, Masing reversal and the Coulomb limit, as one object with validated
// parameters (mu, delta_slip_m) and a leg kernel the fits evaluate with Ceres Jets.
//   virgin leg from its origin (δo, To):     T = To + f(δ − δo)
//   leg after a reversal at (δr, Tr):        T = Tr − 2 f((δr − δ)/2)        (Masing 1926)
//   f(u) = sign(u) μN [1 − (1 − |u|/δ_slip)^{3/2}] for |u| < δ_slip, sign(u) μN beyond
//   Coulomb: |T| ≤ μN always;  k_t0 = dT/dδ at a leg start = 3μN / (2 δ_slip)
// The kernels are lib/laws/mindlin.hpp; references there (Mindlin & Deresiewicz 1953;
// Johnson 1985 §7.3).
#include <cmath>
#include <vector>

#include "lib/laws/mindlin.hpp"
#include "lib/laws/parameter.hpp"

namespace graincal::laws {

inline const std::vector<ParameterDescriptor>& mindlin_deresiewicz_parameters() {
  static const std::vector<ParameterDescriptor> d = {
      {"mu", "1", 1e-3, 3.0, 0.1, "Coulomb friction coefficient (Mindlin & Deresiewicz 1953)"},
      {"delta_slip_m", "m", 1e-9, 1e-3, 1e-6,
       "tangential displacement to full sliding, δ_slip = 3μN/(16 G* a) (Johnson 1985 eq. 7.48)"},
  };
  return d;
}

// Force on one shear leg. `virgin` legs start from rest at (origin_disp, origin_force);
// the others start at a reversal point (origin_disp, origin_force) = (δr, Tr).
template <class T>
T mindlin_leg_force(const T& delta, const T& origin_disp, const T& origin_force, bool virgin, const T& mu,
                    const T& N, const T& delta_slip) {
  T force = virgin ? origin_force + mindlin_virgin_force(T(delta - origin_disp), mu, N, delta_slip)
                   : mindlin_masing_force(delta, origin_disp, origin_force, mu, N, delta_slip);
  const T limit = mu * N;  // Coulomb
  if (force > limit) force = limit;
  if (force < -limit) force = -limit;
  return force;
}

// The whole-history law: feed displacements in time order, get forces. A reversal is a
// change in the sign of motion larger than `reversal_tolerance_m` (so sensor noise does not
// count as reversals); the branch then follows Masing's rule from the reversal point.
class MindlinDeresiewiczHistory {
 public:
  MindlinDeresiewiczHistory(double mu, double normal_force_N, double delta_slip_m,
                            double reversal_tolerance_m = 0.0)
      : mu_(mu), N_(normal_force_N), delta_slip_(delta_slip_m), tolerance_(reversal_tolerance_m) {
    validate_parameters("mindlin_deresiewicz", mindlin_deresiewicz_parameters(),
                        {{"mu", mu}, {"delta_slip_m", delta_slip_m}});
    if (!(normal_force_N > 0))
      throw std::invalid_argument("mindlin_deresiewicz: normal force must be positive (compression), got " +
                                  std::to_string(normal_force_N) + " N");
  }

  double initial_stiffness_N_per_m() const { return mindlin_initial_stiffness(mu_, N_, delta_slip_); }

  double force(double delta) {
    if (!started_) {
      started_ = true;
      origin_ = extreme_ = delta;
      origin_force_ = 0.0;
      virgin_ = true;
      direction_ = 0;
      return last_force_ = 0.0;
    }
    const double move = delta - extreme_;
    if (direction_ == 0) {
      if (std::abs(move) > tolerance_) direction_ = move > 0 ? 1 : -1;
    } else if (move * direction_ > 0) {
      // still moving the same way: nothing to record
    } else if (std::abs(move) > tolerance_) {
      // reversal at the extreme point of the branch so far
      origin_force_ = branch_force(extreme_);
      origin_ = extreme_;
      virgin_ = false;
      direction_ = -direction_;
    }
    if ((delta - extreme_) * direction_ > 0 || direction_ == 0) extreme_ = delta;
    return last_force_ = branch_force(delta);
  }

  std::vector<double> forces(const std::vector<double>& displacements) {
    std::vector<double> out;
    out.reserve(displacements.size());
    for (double d : displacements) out.push_back(force(d));
    return out;
  }

 private:
  double branch_force(double delta) const {
    return mindlin_leg_force(delta, origin_, origin_force_, virgin_, mu_, N_, delta_slip_);
  }
  double mu_, N_, delta_slip_, tolerance_;
  bool started_ = false, virgin_ = true;
  int direction_ = 0;
  double origin_ = 0, origin_force_ = 0, extreme_ = 0, last_force_ = 0;
};

}  // namespace graincal::laws

#include "lib/laws/contact_law.hpp"

namespace graincal::laws {

// Registry object: the virgin curve at the context's normal force.
class MindlinDeresiewiczLaw final : public ContactLaw {
 public:
  MindlinDeresiewiczLaw(const ParameterValues& values, const LawContext& context) : N_(context.normal_force_N) {
    validate_parameters(name(), parameters(), values);
    if (!(N_ > 0))
      throw std::invalid_argument("mindlin_deresiewicz: needs the normal force held while shearing "
                                  "(LawContext::normal_force_N > 0), got " + std::to_string(N_) + " N");
    mu_ = values.at("mu");
    delta_slip_ = values.at("delta_slip_m");
  }
  const char* name() const override { return "mindlin_deresiewicz"; }
  LawKind kind() const override { return LawKind::tangential; }
  const std::vector<ParameterDescriptor>& parameters() const override { return mindlin_deresiewicz_parameters(); }
  ParameterValues values() const override { return {{"mu", mu_}, {"delta_slip_m", delta_slip_}}; }
  double force(double x) const override { return mindlin_virgin_force(x, mu_, N_, delta_slip_); }
  double tangent_stiffness(double x) const override {
    const double u = std::abs(x) / delta_slip_;
    if (u >= 1) return 0.0;
    return mindlin_initial_stiffness(mu_, N_, delta_slip_) * std::sqrt(1 - u);
  }

 private:
  double N_, mu_ = 0, delta_slip_ = 0;
};

}  // namespace graincal::laws
