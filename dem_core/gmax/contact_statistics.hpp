#pragma once
// Contact statistics of the state a G_max is measured on: the distribution of the normal
// tangent stiffness k_n = 2E*a (a log-spaced histogram: k_n ∝ δ^½ spans a decade in a
// polydisperse packing) and the quartiles of the mobilised friction f_s/f_n (f_s = |f_t|;
// 1/μ × that is how close a contact is to sliding). Rattlers are included here (their
// contacts carry little force) — the linear response removes them.
#include <vector>

#include "dem_core/gmax/contact_network.hpp"

namespace graincal::dem {

struct ContactStatistics {
  std::size_t contacts = 0;
  double kn_mean_N_m = 0, kn_min_N_m = 0, kn_max_N_m = 0;
  std::vector<double> kn_bin_edges_N_m;   // bins + 1 edges, log-spaced
  std::vector<std::size_t> kn_counts;     // per bin
  double ft_fn_quartiles[5] = {0, 0, 0, 0, 0};  // min, Q1, median, Q3, max of f_s/f_n
  double near_limit_fraction = 0;         // f_s ≥ 0.99 μ f_n
};

ContactStatistics contact_statistics(const ContactNetwork& net, int bins = 20);

}  // namespace graincal::dem
