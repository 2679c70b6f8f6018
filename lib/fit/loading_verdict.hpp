#pragma once
// What a normal test's own shape says about whether Hertz can describe it, before any
// number from the fit is trusted:
//  - recovery: the share of the travel from the contact to the peak that comes back on
//    unloading, against what an elastic contact gives back unloading to the same force.
//    An elastic Hertz contact returns all of it but its plastic offset (the
//    bench's asperity layer, a few per cent); an indentation that is mostly plastic (a
//    nanoindenter in steel, a film that yields) returns a small part: Hertz does not
//    describe its loading, whatever the fit's χ².
//  - pop-ins: displacement steps at nearly constant load on the loading branch (a film or
//    an oxide that gives way): rows whose displacement advance exceeds the running median
//    advance by more than 6 robust σ (1.4826 · MAD of the advances) while the force goes on
//    as before. Reported where they are (row, force, displacement, size).
// Both are judged on the log's own scales (advances against their own scatter, recovery
// as a fraction), so they read the same in any units.
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "data_formats/log/apparatus_log.hpp"

namespace graincal::fit {

struct PopIn {
  std::size_t row = 0;       // first row of the step
  double force_N = 0;        // force where it starts
  double disp_m = 0;         // displacement where it starts
  double size_m = 0;         // displacement gained beyond the running advance
};

// Rows [begin, end) of a loading branch, in time order.
std::vector<PopIn> find_pop_ins(const std::vector<double>& disp_m, const std::vector<double>& force_N,
                                std::size_t begin, std::size_t end);

// Displacement recovered by the first unload phase after `peak_row` (down to its row of
// least force F_u), as a share of what an elastic Hertz contact gives back unloading from
// the peak force F_p to F_u: the travel from the contact to the peak times
// 1 − (F_u/F_p)^{2/3} (forces above the baseline). nullopt when the log has no unloading
// after the peak, the travel is not positive, or the unloading gives back less than a fifth
// of the travel even elastically (too partial to judge).
std::optional<double> unloading_recovery(const ApparatusLog& log, const std::vector<Phase>& phases,
                                         std::size_t peak_row, double contact_disp_m, double baseline_force_N);

// A recovery below this share: the loading is mostly plastic.
constexpr double kMostlyPlasticRecovery = 0.5;

// "pop-ins at 6.97e-05 N (1.356e-08 m, +2.7e-09 m), ..." for the largest `shown` of them,
// largest first, with the count.
std::string describe_pop_ins(const std::vector<PopIn>& pop_ins, std::size_t shown = 3);

}  // namespace graincal::fit
