#pragma once
// Mindlin–Deresiewicz tangential contact under Masing's rules, as a memory of branches.
//
// The state is kept as the ratio τ = T/(μN), so that N (servo wobble) and μ (slip
// hardening) may change between samples: T = μ(t) N(t) τ(s; δ_slip(t)).
//   virgin curve   τ = f(s),  f(s) = sign(s)[1 − (1 − |s|/δ_slip)^{3/2}], |τ| = 1 beyond
//   reversal at (s_r, τ_r): τ = τ_r − 2 f((s_r − s)/2)  (the virgin curve doubled)
//   memory rule:   a branch that reaches the point where the branch it left began
//                  (for the virgin curve, the mirror −s_r) closes its loop, and the
//                  curve carries on along that older branch
//   Coulomb limit  |τ| ≤ 1
// Kernels: lib/laws/mindlin.hpp (mindlin_virgin_force, mindlin_masing_force with μN = 1).
// References: Mindlin & Deresiewicz (1953); Masing (1926); Johnson (1985) §7.3.
#include <vector>

namespace graincal::apparatus {

class MasingMemory {
 public:
  MasingMemory();
  // τ at contact displacement s (no change of state; loops that s closes are followed).
  double ratio(double s_m, double delta_slip_m) const;
  // Moves the state to s: pops the loops s has closed.
  void commit(double s_m);
  // The shearing direction reverses at s: a Masing branch starts there.
  void reverse(double s_m, double delta_slip_m);
  int reversals() const { return reversals_; }

 private:
  struct Branch {
    double s0 = 0.0, tau0 = 0.0;  // where the branch begins
    int direction = 0;            // +1 or −1 (0 for the virgin curve)
    double closure_s = 0.0;       // where its loop closes
    bool virgin = true;
  };
  std::size_t active_index(double s_m) const;
  static double branch_ratio(const Branch& b, double s_m, double delta_slip_m);
  std::vector<Branch> stack_;
  int reversals_ = 0;
};

}  // namespace graincal::apparatus
