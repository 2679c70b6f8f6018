#pragma once
namespace graincal {
// The tool's version, written into every result's provenance.
const char* version();
}
