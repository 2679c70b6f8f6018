#include "data_formats/log/apparatus_log.hpp"

namespace graincal {

const char* to_string(TestKind kind) {
  switch (kind) {
    case TestKind::normal: return "normal";
    case TestKind::tangential: return "tangential";
    case TestKind::combined: return "combined";
  }
  return "?";
}

const char* to_string(PhaseKind kind) {
  switch (kind) {
    case PhaseKind::approach: return "approach";
    case PhaseKind::load: return "load";
    case PhaseKind::hold: return "hold";
    case PhaseKind::unload: return "unload";
    case PhaseKind::shear: return "shear";
    case PhaseKind::unclassified: return "unclassified";
  }
  return "?";
}

}  // namespace graincal
