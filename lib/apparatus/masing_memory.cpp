#include "lib/apparatus/masing_memory.hpp"

#include <algorithm>

#include "lib/laws/mindlin.hpp"

namespace graincal::apparatus {

MasingMemory::MasingMemory() { stack_.push_back(Branch{}); }

double MasingMemory::branch_ratio(const Branch& b, double s_m, double delta_slip_m) {
  const double tau = b.virgin ? laws::mindlin_virgin_force(s_m, 1.0, 1.0, delta_slip_m)
                              : laws::mindlin_masing_force(s_m, b.s0, b.tau0, 1.0, 1.0, delta_slip_m);
  return std::clamp(tau, -1.0, 1.0);
}

// Walks down from the newest branch past every loop that s has closed.
std::size_t MasingMemory::active_index(double s_m) const {
  std::size_t i = stack_.size() - 1;
  while (!stack_[i].virgin && stack_[i].direction * (s_m - stack_[i].closure_s) >= 0.0) {
    // The branch left at this reversal is stack_[i-1]; closing the loop returns to
    // the branch before it (or to the virgin curve, which has no "before").
    i = stack_[i - 1].virgin ? i - 1 : i - 2;
  }
  return i;
}

double MasingMemory::ratio(double s_m, double delta_slip_m) const {
  return branch_ratio(stack_[active_index(s_m)], s_m, delta_slip_m);
}

void MasingMemory::commit(double s_m) { stack_.resize(active_index(s_m) + 1); }

void MasingMemory::reverse(double s_m, double delta_slip_m) {
  commit(s_m);
  const Branch& from = stack_.back();
  Branch b;
  b.s0 = s_m;
  b.tau0 = branch_ratio(from, s_m, delta_slip_m);
  // The new branch runs against the one it leaves; off the virgin curve, that is
  // against the sign of s (the virgin curve is odd, its sense is the sign of s).
  const int from_direction = from.virgin ? (s_m >= 0.0 ? 1 : -1) : from.direction;
  b.direction = -from_direction;
  b.closure_s = from.virgin ? -s_m : from.s0;
  b.virgin = false;
  stack_.push_back(b);
  ++reversals_;
}

}  // namespace graincal::apparatus
