#pragma once
// Parameter descriptors: every law states, beside its formula, what each of its
// parameters is called (unit in the name, e.g. E_Pa), its unit, the physically admissible
// bounds and the reference that defines it. Fits use the bounds; constructors use
// validate_parameters() so a bad value is rejected with a message that says what is wrong.
#include <cmath>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace graincal::laws {

struct ParameterDescriptor {
  std::string name;       // with its unit: "E_Pa", "plastic_offset_m"
  std::string unit;       // "Pa", "m", "1", "N"
  double lower = 0.0;     // admissible range, inclusive
  double upper = 0.0;
  double scale = 1.0;     // typical magnitude: fits work in value/scale
  std::string meaning;    // one line, with the reference
};

using ParameterValues = std::map<std::string, double>;

// Throws std::invalid_argument naming the law, the parameter, the value and the range.
inline void validate_parameters(const std::string& law, const std::vector<ParameterDescriptor>& descriptors,
                                const ParameterValues& values) {
  for (const auto& [name, value] : values) {
    bool known = false;
    for (const auto& d : descriptors) known = known || d.name == name;
    if (!known) {
      std::ostringstream msg;
      msg << law << ": unknown parameter '" << name << "'; expected one of:";
      for (const auto& d : descriptors) msg << ' ' << d.name;
      throw std::invalid_argument(msg.str());
    }
  }
  for (const auto& d : descriptors) {
    const auto it = values.find(d.name);
    if (it == values.end())
      throw std::invalid_argument(law + ": parameter '" + d.name + "' (" + d.meaning + ") is missing");
    const double v = it->second;
    if (!std::isfinite(v) || v < d.lower || v > d.upper) {
      std::ostringstream msg;
      msg << law << ": parameter " << d.name << " = " << v << " " << d.unit << " is outside its admissible range ["
          << d.lower << ", " << d.upper << "] " << d.unit << " (" << d.meaning << ")";
      throw std::invalid_argument(msg.str());
    }
  }
}

inline const ParameterDescriptor& find_descriptor(const std::vector<ParameterDescriptor>& descriptors,
                                                  const std::string& name) {
  for (const auto& d : descriptors)
    if (d.name == name) return d;
  throw std::invalid_argument("no parameter descriptor named '" + name + "'");
}

}  // namespace graincal::laws
