#include "data_formats/state/grading_table.hpp"

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace graincal::formats {

void validate_grading_table(const GradingTable& t) {
  const std::string src = t.source.empty() ? "grading table" : t.source;
  if (t.size_m.size() != t.percent_passing.size())
    throw std::invalid_argument(src + ": sizes and percent-passing columns differ in length");
  if (t.size_m.size() < 2)
    throw std::invalid_argument(src + ": at least two rows (smallest and largest size) expected");
  for (std::size_t k = 0; k < t.size_m.size(); ++k) {
    if (!(t.size_m[k] > 0))
      throw std::invalid_argument(src + ": row " + std::to_string(k + 1) + ": size must be > 0");
    if (k > 0 && !(t.size_m[k] > t.size_m[k - 1]))
      throw std::invalid_argument(src + ": row " + std::to_string(k + 1) +
                                  ": sizes must increase strictly");
    if (k > 0 && t.percent_passing[k] < t.percent_passing[k - 1])
      throw std::invalid_argument(src + ": row " + std::to_string(k + 1) +
                                  ": percent passing must not decrease");
  }
  if (t.percent_passing.front() != 0.0 || t.percent_passing.back() != 100.0)
    throw std::invalid_argument(src + ": percent passing must run from 0 (smallest size) to 100 "
                                "(largest size)");
}

GradingTable parse_grading_table(const std::string& text, const std::string& src) {
  GradingTable t;
  t.source = src;
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  bool header_allowed = true;
  while (std::getline(in, line)) {
    ++line_no;
    if (auto hash = line.find('#'); hash != std::string::npos) line.erase(hash);
    for (char& c : line)
      if (c == ',' || c == ';' || c == '\t' || c == '\r') c = ' ';
    std::istringstream fields(line);
    std::string a, b, extra;
    if (!(fields >> a)) continue;
    const auto column_of = [&](const std::string& f) {
      return std::to_string(line.find(f) + 1);
    };
    if (!(fields >> b))
      throw std::runtime_error(src + ":" + std::to_string(line_no) + ":" + column_of(a) +
                               ": expected two columns 'size_mm percent_passing'");
    char* end = nullptr;
    const double size_mm = std::strtod(a.c_str(), &end);
    const bool a_ok = end && *end == '\0';
    const double pct = std::strtod(b.c_str(), &end);
    const bool b_ok = end && *end == '\0';
    if (!a_ok || !b_ok) {
      if (header_allowed && !a_ok && !b_ok) { header_allowed = false; continue; }
      const std::string& bad = a_ok ? b : a;
      throw std::runtime_error(src + ":" + std::to_string(line_no) + ":" + column_of(bad) +
                               ": '" + bad + "' is not a number (expected " +
                               (a_ok ? "percent passing" : "size in mm") + ")");
    }
    if (fields >> extra)
      throw std::runtime_error(src + ":" + std::to_string(line_no) + ":" + column_of(extra) +
                               ": unexpected third column '" + extra + "'");
    header_allowed = false;
    t.size_m.push_back(size_mm * 1e-3);
    t.percent_passing.push_back(pct);
  }
  try {
    validate_grading_table(t);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(e.what());
  }
  return t;
}

GradingTable read_grading_table(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the grading table");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_grading_table(ss.str(), path);
}

}  // namespace graincal::formats
