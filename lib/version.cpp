#include "lib/version.hpp"
namespace graincal {
const char* version() { return GRAINCAL_VERSION; }
}
