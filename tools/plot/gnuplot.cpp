#include "tools/plot/gnuplot.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace graincal::plot {

namespace {
std::string quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) out += (c == '"' || c == '\\') ? std::string("\\") + c : std::string(1, c);
  return out + "\"";
}
}  // namespace

std::string render_png(const Figure& figure, const std::filesystem::path& png_path) {
  const std::filesystem::path script_path = png_path.string() + ".gp";
  std::ofstream gp(script_path);
  if (!gp) return "cannot write " + script_path.string();
  gp << "set terminal pngcairo size " << figure.width_px << "," << figure.height_px << " font 'sans,9' noenhanced\n";
  gp << "set output " << quote(png_path.string()) << "\n";
  gp << "set grid\nset key top left\n";
  double total = 0;
  for (const auto& p : figure.panels) total += p.weight;
  gp << "set multiplot layout " << figure.panels.size() << ",1 title " << quote(figure.title) << "\n";
  double top = 0.95;
  for (std::size_t k = 0; k < figure.panels.size(); ++k) {
    const Panel& panel = figure.panels[k];
    const double h = 0.9 * panel.weight / total;
    gp << "set tmargin at screen " << top << "\nset bmargin at screen " << top - h + 0.06 << "\n";
    gp << "set lmargin at screen 0.12\nset rmargin at screen 0.95\n";
    top -= h;
    gp << "set xlabel " << quote(panel.xlabel) << "\nset ylabel " << quote(panel.ylabel) << "\n";
    gp << (panel.logscale_y ? "set logscale y\n" : "unset logscale y\n");
    gp << "unset arrow\n";
    for (double x : panel.vertical_lines_x)
      gp << "set arrow from " << x << ", graph 0 to " << x << ", graph 1 nohead dt 2 lc rgb 'gray40'\n";
    gp << "plot ";
    for (std::size_t s = 0; s < panel.series.size(); ++s) {
      const Series& series = panel.series[s];
      const std::filesystem::path data = png_path.string() + "." + std::to_string(k) + "." + std::to_string(s) + ".dat";
      std::ofstream d(data);
      d.precision(10);
      for (std::size_t i = 0; i < std::min(series.x.size(), series.y.size()); ++i)
        if (std::isfinite(series.x[i]) && std::isfinite(series.y[i])) d << series.x[i] << ' ' << series.y[i] << '\n';
      gp << (s ? ", " : "") << quote(data.string()) << " using 1:2 with " << series.style << " title "
         << quote(series.title);
    }
    gp << "\n";
  }
  gp << "unset multiplot\n";
  gp.close();
  const std::string command = "gnuplot " + quote(script_path.string()) + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return "cannot run gnuplot";
  std::string output;
  char buffer[256];
  while (fgets(buffer, sizeof buffer, pipe)) output += buffer;
  const int rc = pclose(pipe);
  if (rc != 0) return "gnuplot failed on " + script_path.string() + ": " + output;
  return "";
}

}  // namespace graincal::plot
