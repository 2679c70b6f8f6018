#pragma once
// The content hash of a stored log: SHA-256 over a canonical serialisation of everything
// the store keeps of the log's data (kind, specimen, material, the optional numbers,
// metadata, the five channels bit for bit, the phases). The store keeps the arrays a
// reader made of the file, not the file's bytes, so source_sha256 cannot be rechecked
// from the store; this hash can, on every read and by `graincal store verify`.
// Provenance (source path, header line, metadata origins) is left out: the same bytes
// read from another path are the same log.
#include <string>

#include "data_formats/log/apparatus_log.hpp"

namespace graincal::store {

std::string log_content_sha256(const ApparatusLog& log);

}  // namespace graincal::store
