// libFuzzer target for the apparatus-log reader: any bytes must either parse into a
// consistent ApparatusLog or be rejected with a LogReadError — never crash, hang or
// trip a sanitizer. The first byte picks reader options so the fuzzer also reaches
// the latin1, skip-lines and column-mapping paths.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "data_formats/log/log_reader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  graincal::ReadOptions options;
  const std::uint8_t mode = data[0];
  if (mode & 1) options.encoding = "latin1";
  if (mode & 2) options.skip_lines = (mode >> 4) & 3;
  if (mode & 4) {
    options.columns = graincal::ColumnMapping{};
    options.columns->add("normal_disp=#1:nm");
    options.columns->add("normal_force=#2:uN");
    options.columns->add("time=Time:s");
  }
  if (mode & 8) options.metadata["radius1_mm"] = "0.5";
  const std::string_view bytes(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    const graincal::ApparatusLog log = graincal::parse_apparatus_log(bytes, "fuzz.csv", options);
    const std::size_t n = log.rows();
    if (log.normal_disp_m.size() != n || log.normal_force_N.size() != n || log.tangential_disp_m.size() != n ||
        log.tangential_force_N.size() != n)
      std::abort();
    std::size_t covered = 0;
    for (const graincal::Phase& p : log.phases) {
      if (p.begin != covered || p.end <= p.begin || p.end > n) std::abort();
      covered = p.end;
    }
    if (!log.phases.empty() && covered != n) std::abort();
    try {
      graincal::require_radii(log);
    } catch (const graincal::LogReadError&) {
    }
  } catch (const graincal::LogReadError&) {
  }
  return 0;
}
