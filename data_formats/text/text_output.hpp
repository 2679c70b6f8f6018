#pragma once
// Small helpers shared by the text writers (engine decks, data files).
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>

namespace graincal::formats {

// %.17g keeps every double exactly (round trip), which a comparison of engines needs.
inline std::string exact_decimal(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

inline std::ofstream open_for_writing(const std::string& path) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  return out;
}

}  // namespace graincal::formats
