#pragma once
// Noise and baseline of an apparatus log, estimated from rows where the grains are not
// in contact (approach) or where a quantity is held constant by the servo.
//   baseline force F_b = mean force over the approach, with its standard error
//   σ_F = standard deviation of force over the approach, floored at resolution/√12 (the
//         quantisation noise of a load cell that reads in steps of `resolution`)
//   σ_δ = scatter of displacement about a straight line in time over the approach
//         (the arm moves at constant speed), floored at resolution/√12
#include <cstddef>
#include <string>
#include <vector>

namespace graincal::fit {

struct NoiseFloor {
  double baseline_force_N = 0;
  double baseline_force_stderr_N = 0;
  double force_sigma_N = 0;
  double disp_sigma_m = 0;
  std::size_t rows = 0;  // rows the estimate used
  std::string source;    // which rows, how (stated in the fit's output)
};

// rows [begin, end) of the arrays; resolutions floor the sigmas.
NoiseFloor estimate_noise_floor(const std::vector<double>& time_s, const std::vector<double>& disp_m,
                                const std::vector<double>& force_N, std::size_t begin, std::size_t end,
                                double force_resolution_N, double disp_resolution_m);

// For a log with no rows out of contact (an instrument that starts at its surface
// detection, zeroed there): baseline force 0 (the instrument's own zero), σ's from the
// scatter of second differences over rows [begin, end) of a smooth branch:
// σ² = mean((x_{i+1} − 2x_i + x_{i−1})²)/6 (white noise adds 6σ² to each; a curve sampled
// densely adds almost nothing), floored at resolution/√12 like the estimate above.
NoiseFloor estimate_noise_from_scatter(const std::vector<double>& disp_m, const std::vector<double>& force_N,
                                       std::size_t begin, std::size_t end, double force_resolution_N,
                                       double disp_resolution_m);

}  // namespace graincal::fit
