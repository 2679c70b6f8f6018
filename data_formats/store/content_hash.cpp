#include "data_formats/store/content_hash.hpp"

#include <bit>
#include <cstdint>

#include "data_formats/hash/sha256.hpp"

namespace graincal::store {

namespace {

// Little-endian, fixed width: the serialisation (and so the hash) is the same on any host.
void put_u64(std::string& out, std::uint64_t value) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((value >> (8 * i)) & 0xff));
}

// Length-prefixed, so no two sequences of strings serialise alike.
void put_text(std::string& out, const std::string& text) {
  put_u64(out, text.size());
  out += text;
}

void put_number(std::string& out, const std::optional<double>& value) {
  out.push_back(value ? 1 : 0);
  if (value) put_u64(out, std::bit_cast<std::uint64_t>(*value));
}

void put_channel(std::string& out, const std::vector<double>& values) {
  put_u64(out, values.size());
  for (double value : values) put_u64(out, std::bit_cast<std::uint64_t>(value));
}

}  // namespace

std::string log_content_sha256(const ApparatusLog& log) {
  std::string out = "graincal-log-content/1";
  put_text(out, to_string(log.test));
  put_text(out, log.specimen);
  put_text(out, log.material);
  for (const auto* number : {&log.radius1_m, &log.radius2_m, &log.poisson, &log.normal_force_setpoint_N})
    put_number(out, *number);
  out.push_back(log.phases_from_column ? 1 : 0);
  put_u64(out, log.metadata.size());
  for (const auto& [key, value] : log.metadata) {  // std::map: in key order
    put_text(out, key);
    put_text(out, value);
  }
  for (const auto* channel : {&log.time_s, &log.normal_disp_m, &log.normal_force_N, &log.tangential_disp_m,
                              &log.tangential_force_N})
    put_channel(out, *channel);
  put_u64(out, log.phases.size());
  for (const auto& phase : log.phases) {
    put_text(out, to_string(phase.kind));
    put_u64(out, phase.begin);
    put_u64(out, phase.end);
    put_u64(out, static_cast<std::uint64_t>(static_cast<std::int64_t>(phase.direction)));
  }
  return sha256_hex(out);
}

}  // namespace graincal::store
