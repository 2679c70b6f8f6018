#pragma once
// The readings of a load cell and a displacement sensor: Gaussian noise, then the
// sensor's resolution (a reading is a whole multiple of it; 0 = not quantised).
#include <cmath>

#include "data_formats/apparatus_config/virtual_apparatus_config.hpp"

namespace graincal::apparatus {

inline double quantise(double value, double resolution) {
  if (!(resolution > 0)) return value;
  const double q = std::round(value / resolution) * resolution;
  return q == 0.0 ? 0.0 : q;  // no "-0" in a log
}

class SensorModel {
 public:
  explicit SensorModel(const Noise& noise) : noise_(noise) {}
  // unit_gaussian: one standard normal draw, taken by the caller in a fixed order
  double force(double true_force_N, double unit_gaussian) const {
    return quantise(true_force_N + noise_.force_sigma_N * unit_gaussian, noise_.force_resolution_N);
  }
  double displacement(double true_disp_m, double unit_gaussian) const {
    return quantise(true_disp_m + noise_.disp_sigma_m * unit_gaussian, noise_.disp_resolution_m);
  }

 private:
  Noise noise_;
};

}  // namespace graincal::apparatus
