#include "tools/plot/gnuplot.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "data_formats/text/atomic_write.hpp"

namespace graincal::plot {

namespace fs = std::filesystem;

namespace {

std::string quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) out += (c == '"' || c == '\\') ? std::string("\\") + c : std::string(1, c);
  return out + "\"";
}

std::string data_text(const Series& series) {
  std::ostringstream d;
  d.precision(10);
  for (std::size_t i = 0; i < std::min(series.x.size(), series.y.size()); ++i)
    if (std::isfinite(series.x[i]) && std::isfinite(series.y[i])) d << series.x[i] << ' ' << series.y[i] << '\n';
  return d.str();
}

fs::path data_path(const fs::path& png_path, std::size_t panel, std::size_t series) {
  return png_path.string() + "." + std::to_string(panel) + "." + std::to_string(series) + ".dat";
}

// One panel of the multiplot; its series' data files are written here, before the script
// that reads them.
void write_panel(std::ostream& gp, const Panel& panel, std::size_t k, double top, double h, const fs::path& png_path) {
  gp << "set tmargin at screen " << top << "\nset bmargin at screen " << top - h + 0.06 << "\n";
  gp << "set lmargin at screen 0.12\nset rmargin at screen 0.95\n";
  gp << "set xlabel " << quote(panel.xlabel) << "\nset ylabel " << quote(panel.ylabel) << "\n";
  gp << (panel.logscale_y ? "set logscale y\n" : "unset logscale y\n");
  gp << "unset arrow\n";
  for (double x : panel.vertical_lines_x)
    gp << "set arrow from " << x << ", graph 0 to " << x << ", graph 1 nohead dt 2 lc rgb 'gray40'\n";
  gp << "plot ";
  for (std::size_t s = 0; s < panel.series.size(); ++s) {
    const fs::path data = data_path(png_path, k, s);
    formats::write_file_atomically(data, data_text(panel.series[s]));
    gp << (s ? ", " : "") << quote(data.string()) << " using 1:2 with " << panel.series[s].style << " title "
       << quote(panel.series[s].title);
  }
  gp << "\n";
}

// The script renders to its first argument when given one (`gnuplot -c SCRIPT OUT`, how it is
// run here: into a temporary that is renamed into place), else to png_path, so that a user
// can rerun it as it stands.
std::string script_text(const Figure& figure, const fs::path& png_path) {
  std::ostringstream gp;
  gp << "set terminal pngcairo size " << figure.width_px << "," << figure.height_px << " font 'sans,9' noenhanced\n";
  gp << "set output (ARGC > 0 ? ARG1 : " << quote(png_path.string()) << ")\n";
  gp << "set grid\nset key top left\n";
  double total = 0;
  for (const auto& p : figure.panels) total += p.weight;
  gp << "set multiplot layout " << figure.panels.size() << ",1 title " << quote(figure.title) << "\n";
  double top = 0.95;
  for (std::size_t k = 0; k < figure.panels.size(); ++k) {
    const double h = 0.9 * figure.panels[k].weight / total;
    write_panel(gp, figure.panels[k], k, top, h, png_path);
    top -= h;
  }
  gp << "unset multiplot\n";
  return gp.str();
}

// "" or gnuplot's complaint.
std::string run_gnuplot(const fs::path& script_path, const fs::path& output) {
  const std::string command = "gnuplot -c " + quote(script_path.string()) + " " + quote(output.string()) + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return "cannot run gnuplot";
  std::string text;
  char buffer[256];
  while (fgets(buffer, sizeof buffer, pipe)) text += buffer;
  if (pclose(pipe) != 0) return "gnuplot failed on " + script_path.string() + ": " + text;
  return "";
}

}  // namespace

std::string render_png(const Figure& figure, const fs::path& png_path) {
  const fs::path script_path = png_path.string() + ".gp";
  formats::write_file_atomically(script_path, script_text(figure, png_path));
  formats::PendingFile png(png_path);
  const std::string complaint = run_gnuplot(script_path, png.temporary());
  if (!complaint.empty()) return complaint;
  // gnuplot exits 0 when it cannot write the image (a full disk): an empty file is that.
  if (fs::file_size(png.temporary()) == 0)
    throw formats::WriteError(png_path.string() + ": cannot write: gnuplot wrote no bytes (is the disk full?)");
  png.commit();
  return "";
}

}  // namespace graincal::plot
