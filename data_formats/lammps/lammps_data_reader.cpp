#include "data_formats/lammps/lammps_data_reader.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <stdexcept>

namespace graincal::formats {
namespace {

struct Token {
  std::string text;
  std::size_t column;  // 1-based
};

// Whitespace-separated words of a line, a '#' comment removed.
std::vector<Token> words(const std::string& line) {
  std::vector<Token> t;
  const std::size_t end = std::min(line.find('#'), line.size());
  std::size_t i = 0;
  while (i < end) {
    while (i < end && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    const std::size_t b = i;
    while (i < end && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    if (i > b) t.push_back({line.substr(b, i - b), b + 1});
  }
  return t;
}

class Reader {
 public:
  explicit Reader(std::string path) : path_(std::move(path)), in_(path_) {
    if (!in_) throw std::runtime_error(path_ + ": cannot open the LAMMPS data file");
  }

  [[noreturn]] void fail(std::size_t column, const std::string& what) const {
    throw std::runtime_error(path_ + ":" + std::to_string(line_no_) + ":" + std::to_string(column) + ": " + what);
  }

  bool next(std::string& line) {
    if (!std::getline(in_, line)) return false;
    ++line_no_;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return true;
  }

  double number(const Token& t, const char* what) const {
    errno = 0;
    char* end = nullptr;
    const double v = std::strtod(t.text.c_str(), &end);
    if (end != t.text.c_str() + t.text.size() || errno == ERANGE)
      fail(t.column, std::string("expected a number (") + what + "), got '" + t.text + "'");
    return v;
  }

  std::int64_t integer(const Token& t, const char* what) const {
    errno = 0;
    char* end = nullptr;
    const long long v = std::strtoll(t.text.c_str(), &end, 10);
    if (end != t.text.c_str() + t.text.size() || errno == ERANGE)
      fail(t.column, std::string("expected an integer (") + what + "), got '" + t.text + "'");
    return v;
  }

  std::size_t line_no() const { return line_no_; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::ifstream in_;
  std::size_t line_no_ = 0;
};

bool is_section_name(const std::vector<Token>& w) {
  if (w.empty()) return false;
  const char c = w[0].text[0];
  return !(std::isdigit(static_cast<unsigned char>(c)) || c == '-' || c == '+' || c == '.');
}

}  // namespace

LammpsData read_lammps_data(const std::string& path) {
  Reader r(path);
  std::string line;
  r.next(line);  // the first line is a title, always
  std::optional<std::int64_t> atoms;
  int types = 1;
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0}, tilt[3] = {0, 0, 0};
  bool have_bounds[3] = {false, false, false};
  std::vector<Token> w;
  // --- header ---
  bool in_header = true;
  while (in_header && r.next(line)) {
    w = words(line);
    if (w.empty()) continue;
    if (is_section_name(w)) {
      in_header = false;
      break;
    }
    const std::string& key = w.back().text;
    if (w.size() == 2 && key == "atoms") {
      atoms = r.integer(w[0], "atom count");
      if (*atoms <= 0) r.fail(w[0].column, "expected a positive atom count");
    } else if (w.size() == 3 && w[1].text == "atom" && key == "types") {
      types = static_cast<int>(r.integer(w[0], "atom type count"));
      if (types <= 0) r.fail(w[0].column, "expected a positive number of atom types");
    } else if (w.size() == 4 && (key == "xhi" || key == "yhi" || key == "zhi")) {
      const int k = key[0] - 'x';
      lo[k] = r.number(w[0], "box lower bound");
      hi[k] = r.number(w[1], "box upper bound");
      if (!(hi[k] > lo[k])) r.fail(w[1].column, "expected the upper box bound above the lower one");
      have_bounds[k] = true;
    } else if (w.size() == 6 && w[3].text == "xy" && w[4].text == "xz" && key == "yz") {
      for (int k = 0; k < 3; ++k) tilt[k] = r.number(w[static_cast<std::size_t>(k)], "tilt factor");
    }
    // other header keywords (bonds, extra/…, ellipsoids) do not concern spheres
  }
  if (!atoms) throw std::runtime_error(path + ": the header has no 'N atoms' line");
  for (int k = 0; k < 3; ++k)
    if (!have_bounds[k])
      throw std::runtime_error(path + ": the header has no '" + std::string(1, char('x' + k)) + "lo " +
                               std::string(1, char('x' + k)) + "hi' line");

  const std::size_t n = static_cast<std::size_t>(*atoms);
  LammpsData d;
  d.atom_types = types;
  struct Row {
    std::int64_t id;
    int type;
    double diameter, density, x[3], v[3], w[3];
    bool has_v;
  };
  std::vector<Row> rows;
  rows.reserve(n);
  std::vector<std::pair<std::int64_t, std::array<double, 6>>> vel;
  // --- sections: w holds the current section's name line ---
  while (!w.empty()) {
    const std::string section = w[0].text;
    if (section == "Atoms") {  // the style is in the comment: "Atoms # sphere"
      const auto hash = line.find('#');
      if (hash != std::string::npos) {
        const auto style = words(line.substr(hash + 1));
        if (!style.empty() && style[0].text != "sphere" && style[0].text != "granular")
          r.fail(hash + 1 + style[0].column, "expected atom style sphere or granular, got '" + style[0].text + "'");
      }
    }
    std::vector<Token> next_section;
    while (r.next(line)) {
      const auto t = words(line);
      if (t.empty()) continue;
      if (is_section_name(t)) {
        next_section = t;
        break;
      }
      if (section == "Atoms") {
        if (t.size() != 7 && t.size() != 10)
          r.fail(t.front().column, "expected 'id type diameter density x y z [ix iy iz]' (7 or 10 values), got " +
                                       std::to_string(t.size()));
        Row row{};
        row.id = r.integer(t[0], "atom id");
        row.type = static_cast<int>(r.integer(t[1], "atom type"));
        if (row.type < 1 || row.type > types)
          r.fail(t[1].column, "expected an atom type in 1.." + std::to_string(types));
        row.diameter = r.number(t[2], "diameter");
        if (!(row.diameter > 0)) r.fail(t[2].column, "expected a diameter > 0 (a sphere, not a point particle)");
        row.density = r.number(t[3], "density");
        if (!(row.density > 0)) r.fail(t[3].column, "expected a density > 0");
        for (int k = 0; k < 3; ++k) row.x[k] = r.number(t[4 + static_cast<std::size_t>(k)], "position");
        rows.push_back(row);
      } else if (section == "Velocities") {
        if (t.size() != 7) r.fail(t.front().column, "expected 'id vx vy vz wx wy wz' (7 values), got " + std::to_string(t.size()));
        std::array<double, 6> v{};
        for (int k = 0; k < 6; ++k) v[static_cast<std::size_t>(k)] = r.number(t[1 + static_cast<std::size_t>(k)], "velocity");
        vel.emplace_back(r.integer(t[0], "atom id"), v);
      }
      // other sections are skipped
    }
    w = next_section;
  }
  if (rows.size() != n)
    throw std::runtime_error(path + ": the header says " + std::to_string(n) + " atoms, the Atoms section holds " +
                             std::to_string(rows.size()));
  std::sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return a.id < b.id; });
  for (std::size_t i = 1; i < n; ++i)
    if (rows[i].id == rows[i - 1].id) throw std::runtime_error(path + ": atom id " + std::to_string(rows[i].id) + " appears twice");
  for (const auto& [id, v] : vel) {
    const auto it = std::lower_bound(rows.begin(), rows.end(), id, [](const Row& a, std::int64_t x) { return a.id < x; });
    if (it == rows.end() || it->id != id)
      throw std::runtime_error(path + ": the Velocities section names atom " + std::to_string(id) + ", which has no Atoms line");
    for (int k = 0; k < 3; ++k) {
      it->v[k] = v[static_cast<std::size_t>(k)];
      it->w[k] = v[3 + static_cast<std::size_t>(k)];
    }
  }

  DemState& s = d.state;
  s.position_m.resize(3 * n);
  s.velocity_m_s.resize(3 * n);
  s.spin_rad_s.resize(3 * n);
  s.radius_m.resize(n);
  s.density_kg_m3.resize(n);
  d.type.resize(n);
  d.id.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Row& row = rows[i];
    d.id[i] = row.id;
    d.type[i] = row.type;
    s.radius_m[i] = 0.5 * row.diameter;
    s.density_kg_m3[i] = row.density;
    for (int k = 0; k < 3; ++k) {
      s.position_m[3 * i + static_cast<std::size_t>(k)] = row.x[k];
      s.velocity_m_s[3 * i + static_cast<std::size_t>(k)] = row.v[k];
      s.spin_rad_s[3 * i + static_cast<std::size_t>(k)] = row.w[k];
    }
  }
  const double lx = hi[0] - lo[0], ly = hi[1] - lo[1], lz = hi[2] - lo[2];
  s.cell_m = {lx, tilt[0], tilt[1], 0, ly, tilt[2], 0, 0, lz};
  s.cell_origin_m = {lo[0], lo[1], lo[2]};
  s.check_shapes();
  return d;
}

}  // namespace graincal::formats
