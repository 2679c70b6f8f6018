#pragma once
// A small gnuplot helper: panels of x–y series written as data files beside a script,
// rendered by `gnuplot` to PNG (pngcairo). Several panels stack as a multiplot (e.g. the
// fit on top, its residuals below). Others reuse it for their own plots.
//   Figure f{"title", {panel_fit, panel_residuals}};
//   render_png(f, "out/LBS-N01.png");  // writes out/LBS-N01.png.gp and .dat files too
// Every file is written atomically (data_formats/text/atomic_write.hpp): gnuplot renders into
// a temporary that is renamed over the PNG only when it is whole.
#include <filesystem>
#include <string>
#include <vector>

namespace graincal::plot {

struct Series {
  std::string title;
  std::vector<double> x, y;
  std::string style = "points pt 7 ps 0.3";  // gnuplot "with" clause
};

struct Panel {
  std::string xlabel, ylabel;
  std::vector<Series> series;
  double weight = 1.0;  // relative height in the multiplot
  bool logscale_y = false;
  std::vector<double> vertical_lines_x;  // e.g. the fit window's bounds
};

struct Figure {
  std::string title;
  std::vector<Panel> panels;
  int width_px = 900, height_px = 700;
};

// Writes the data and the script next to png_path and runs gnuplot. Returns "" on success,
// else a message saying what failed (gnuplot missing, script error with its output), and
// then no PNG is written. A file that cannot be written (full disk, read-only folder) is not
// a plotting problem but a failed output: it throws formats::WriteError naming the file.
std::string render_png(const Figure& figure, const std::filesystem::path& png_path);

}  // namespace graincal::plot
