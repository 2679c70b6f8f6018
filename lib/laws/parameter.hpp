#pragma once
// Parameter specs: every law states, beside its formula, what each of its parameters is
// called (unit in the name, e.g. E_Pa), its unit, the physically admissible range, a
// default, the typical magnitude and the reference that defines it. One struct for the
// laws, the parameter file reader and the DEM settings (they all check against it), written
// with designated initialisers:
//   constexpr ParameterSpec kYoungModulus{.name = "E_Pa", .unit = "Pa", .lower = 1e8, ...};
// Fits use the bounds and the scale; constructors use validate_parameters() so a bad value
// is rejected with a message that says what is wrong.
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace graincal::laws {

struct ParameterSpec {
  std::string_view name;           // with its unit: "E_Pa", "roughness_m"
  std::string_view unit;           // "Pa", "m", "1", "N"
  double lower = 0.0;              // admissible range
  double upper = 0.0;
  double scale = 1.0;              // typical magnitude: fits work in value/scale
  std::string_view meaning;        // one line, with the reference
  bool lower_open = false;         // (lower, ...: the bound itself is not admissible
  bool upper_open = false;
  double default_value = 0.0;      // what a reader or a setting takes when the value is not given
  std::string_view former_name{};  // the key older parameter files use (read with a warning)

  bool admits(double v) const {
    return std::isfinite(v) && (lower_open ? v > lower : v >= lower) && (upper_open ? v < upper : v <= upper);
  }
  // "[1e+08, 2e+12] Pa", with open ends as parentheses
  std::string range_text() const {
    char buf[96];
    std::snprintf(buf, sizeof buf, "%c%.6g, %.6g%c %.*s", lower_open ? '(' : '[', lower, upper, upper_open ? ')' : ']',
                  int(unit.size()), unit.data());
    return buf;
  }
  // "E_Pa = 0 Pa is outside its admissible range (1e+08, 2e+12] Pa (Young's modulus ...)"
  std::string out_of_range(double v) const {
    std::ostringstream msg;
    msg << name << " = " << v << " " << unit << " is outside its admissible range " << range_text() << " (" << meaning
        << ")";
    return msg.str();
  }
};

// The name the older code used for the same struct.
using ParameterDescriptor = ParameterSpec;

using ParameterValues = std::map<std::string, double, std::less<>>;

// Throws std::invalid_argument naming the law, the parameter, the value and the range.
template <class Specs>
void validate_parameters(std::string_view law, const Specs& specs, const ParameterValues& values) {
  for (const auto& [name, value] : values) {
    bool known = false;
    for (const auto& d : specs) known = known || d.name == name;
    if (!known) {
      std::ostringstream msg;
      msg << law << ": unknown parameter '" << name << "'; expected one of:";
      for (const auto& d : specs) msg << ' ' << d.name;
      throw std::invalid_argument(msg.str());
    }
  }
  for (const auto& d : specs) {
    const auto it = values.find(d.name);
    if (it == values.end())
      throw std::invalid_argument(std::string(law) + ": parameter '" + std::string(d.name) + "' (" +
                                  std::string(d.meaning) + ") is missing");
    if (!d.admits(it->second)) throw std::invalid_argument(std::string(law) + ": parameter " + d.out_of_range(it->second));
  }
}

template <class Specs>
const ParameterSpec& find_descriptor(const Specs& specs, std::string_view name) {
  for (const auto& d : specs)
    if (d.name == name) return d;
  throw std::invalid_argument("no parameter descriptor named '" + std::string(name) + "'");
}

}  // namespace graincal::laws
