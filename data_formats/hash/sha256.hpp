#pragma once
// SHA-256 of bytes through OpenSSL's EVP interface, as lowercase hex: the fingerprint a
// result carries of the exact log file it came from.
#include <string>
#include <string_view>

namespace graincal {

std::string sha256_hex(std::string_view bytes);

}  // namespace graincal
