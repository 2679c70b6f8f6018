#pragma once
// Diameters drawn from a grain-size distribution given as a sieve curve (percent by MASS
// passing each size). Between two sieves the mass is spread uniformly in d, so the NUMBER
// density is n(d) ∝ w_k / (Δd_k d³) there; a sample of N grains takes the N stratified
// quantiles F⁻¹((i + ½)/N) of that number distribution (no sampling noise in the curve)
// and is then shuffled with the seed, so that small samples reproduce the curve closely.
// Default: "uniformly graded 1.18–2.36 mm" (percent passing linear in d), as the seed
// paper's Figure 5.
#include <cstdint>
#include <vector>

#include "data_formats/state/grading_table.hpp"

namespace graincal::dem {

formats::GradingTable uniform_grading(double d_min_m, double d_max_m);
formats::GradingTable default_grading();  // 1.18–2.36 mm, uniform by mass

std::vector<double> sample_diameters(const formats::GradingTable& table, std::size_t n,
                                     std::uint64_t seed);

// Percent by mass passing size d for a set of diameters (to compare with the table).
double percent_passing(const std::vector<double>& diameters_m, double d_m);

}  // namespace graincal::dem
