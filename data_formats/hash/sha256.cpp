#include "data_formats/hash/sha256.hpp"

#include <openssl/evp.h>

#include <stdexcept>

namespace graincal {

std::string sha256_hex(std::string_view bytes) {
  // One-shot digest of the buffer as it is (no copy, no context to allocate); OpenSSL
  // picks its SHA-NI / AVX2 code at run time.
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), digest, &length, EVP_sha256(), nullptr) != 1)
    throw std::runtime_error("sha256: OpenSSL EVP digest failed");
  static constexpr char hex[] = "0123456789abcdef";
  std::string out(2 * length, '0');
  for (unsigned int i = 0; i < length; ++i) {
    out[2 * i] = hex[digest[i] >> 4];
    out[2 * i + 1] = hex[digest[i] & 0xf];
  }
  return out;
}

}  // namespace graincal
