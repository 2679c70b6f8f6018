#pragma once
// The fit's plots (gnuplot via tools/plot/gnuplot.hpp): per log the data, the fitted curve,
// the window and the residuals below; the normal tangent-stiffness curve; per grain pair
// δ_slip and k_t0 against N. Each returns "" or what failed (render_png: a file that cannot be
// written throws formats::WriteError).
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "lib/fit/normal_fit.hpp"
#include "lib/fit/slip_scaling.hpp"
#include "lib/fit/tangential_fit.hpp"

namespace graincal::plot {

std::string plot_normal_fit(const fit::NormalFitResult& r, const std::filesystem::path& png, const std::string& title);
std::string plot_tangent_stiffness(const fit::NormalFitResult& r, const std::filesystem::path& png,
                                   const std::string& title);
std::string plot_tangential_fit(const fit::TangentialFitResult& r, const std::filesystem::path& png,
                                const std::string& title);
std::string plot_slip_scaling(const fit::SlipScalingResult& s,
                              const std::vector<std::pair<std::string, fit::ShearLegFit>>& legs,
                              const std::filesystem::path& png, const std::string& title);

}  // namespace graincal::plot
