#pragma once
#include <vector>

#include "tools/commands/command.hpp"

namespace graincal::cli {
const std::vector<Command>& commands();
}
