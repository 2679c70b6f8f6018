// One pass over the bytes: preamble (`#` metadata, blank lines), one header row that
// fixes the delimiter and the column -> quantity map, then rows parsed in place with
// fast_float (no per-field allocation). Every rejection is a LogReadError at the
// offending line and column.
#include "data_formats/log/log_reader.hpp"

#include <fast_float/fast_float.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <limits>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include "data_formats/hash/sha256.hpp"
#include "data_formats/log/column_aliases.hpp"
#include "data_formats/log/log_metadata.hpp"
#include "data_formats/log/phase_segmentation.hpp"

namespace graincal {

using namespace log_detail;

LogReadError::LogReadError(std::string file_, std::size_t line_, std::size_t column_, const std::string& message_)
    : std::runtime_error(file_ + ":" + std::to_string(line_) + ":" + std::to_string(column_) + ": " + message_),
      file(std::move(file_)),
      line(line_),
      column(column_),
      message(message_) {}

const char* to_string(LogQuantity quantity) {
  switch (quantity) {
    case LogQuantity::time: return "time";
    case LogQuantity::normal_disp: return "normal_disp";
    case LogQuantity::normal_force: return "normal_force";
    case LogQuantity::tangential_disp: return "tangential_disp";
    case LogQuantity::tangential_force: return "tangential_force";
    case LogQuantity::phase: return "phase";
  }
  return "?";
}

std::optional<LogQuantity> log_quantity_from_string(std::string_view name) {
  for (auto q : {LogQuantity::time, LogQuantity::normal_disp, LogQuantity::normal_force,
                 LogQuantity::tangential_disp, LogQuantity::tangential_force, LogQuantity::phase})
    if (name == to_string(q)) return q;
  return std::nullopt;
}

void ColumnMapping::add(std::string_view spec) {
  const std::size_t eq = spec.find('=');
  if (eq == std::string_view::npos)
    throw std::invalid_argument("column mapping '" + std::string(spec) +
                                "' has no '='; expected QUANTITY=NAME[:UNIT] or QUANTITY=#INDEX[:UNIT]");
  const std::string_view quantity_text = trim(spec.substr(0, eq));
  const auto quantity = log_quantity_from_string(quantity_text);
  if (!quantity)
    throw std::invalid_argument("column mapping '" + std::string(spec) + "' names quantity '" +
                                std::string(quantity_text) +
                                "'; expected time, normal_disp, normal_force, tangential_disp, "
                                "tangential_force or phase");
  std::string_view rest = trim(spec.substr(eq + 1));
  ColumnSpec column;
  const std::size_t colon = rest.rfind(':');
  if (colon != std::string_view::npos) {
    column.unit = std::string(trim(rest.substr(colon + 1)));
    rest = trim(rest.substr(0, colon));
    if (*quantity != LogQuantity::phase && !unit_to_si(dimension_of(*quantity), column.unit))
      throw std::invalid_argument("column mapping '" + std::string(spec) + "' has unit '" + column.unit +
                                  "'; expected one of " + known_units(dimension_of(*quantity)));
  }
  if (rest.empty())
    throw std::invalid_argument("column mapping '" + std::string(spec) + "' has no column; expected a name or #INDEX");
  if (rest.front() == '#') {
    std::size_t index = 0;
    const auto r = std::from_chars(rest.data() + 1, rest.data() + rest.size(), index);
    if (r.ec != std::errc() || r.ptr != rest.data() + rest.size() || index == 0)
      throw std::invalid_argument("column mapping '" + std::string(spec) + "' has index '" + std::string(rest) +
                                  "'; expected #N with N >= 1");
    column.index = index;
  } else {
    column.name = std::string(rest);
  }
  columns[*quantity] = column;
}

namespace {

constexpr std::size_t kQuantities = 6;
constexpr std::size_t kNoColumn = static_cast<std::size_t>(-1);

std::size_t slot(LogQuantity q) { return static_cast<std::size_t>(q); }

// Walks the buffer line by line, keeping the 1-based line number.
class LineCursor {
 public:
  explicit LineCursor(std::string_view bytes) : bytes_(bytes) {}
  bool next(std::string_view& line) {
    if (pos_ >= bytes_.size()) return false;
    const char* begin = bytes_.data() + pos_;
    const void* nl = std::memchr(begin, '\n', bytes_.size() - pos_);
    const std::size_t length = nl ? static_cast<const char*>(nl) - begin : bytes_.size() - pos_;
    pos_ += length + 1;
    line = std::string_view(begin, length);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    ++number_;
    return true;
  }
  std::size_t number() const { return number_; }
  // Consumes the current line when the caller has parsed it in place; `next` is the first
  // byte of the following line (or the end of the buffer).
  void consume_line(const char* next) {
    pos_ = static_cast<std::size_t>(next - bytes_.data());
    ++number_;
  }
  bool at_end() const { return pos_ >= bytes_.size(); }
  const char* end() const { return bytes_.data() + bytes_.size(); }
  std::size_t remaining_bytes() const { return pos_ < bytes_.size() ? bytes_.size() - pos_ : 0; }
  const char* position() const { return bytes_.data() + std::min(pos_, bytes_.size()); }

 private:
  std::string_view bytes_;
  std::size_t pos_ = 0;
  std::size_t number_ = 0;
};

bool blank(std::string_view line) {
  for (char c : line)
    if (c != ' ' && c != '\t') return false;
  return true;
}

bool comment(std::string_view line) {
  for (char c : line) {
    if (c == '#') return true;
    if (c != ' ' && c != '\t') return false;
  }
  return false;
}

std::string latin1_to_utf8(std::string_view bytes) {
  std::string out;
  out.reserve(bytes.size() + bytes.size() / 16);
  for (char ch : bytes) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x80) {
      out.push_back(ch);
    } else {
      out.push_back(static_cast<char>(0xC0 | (c >> 6)));
      out.push_back(static_cast<char>(0x80 | (c & 0x3F)));
    }
  }
  return out;
}

bool valid_utf8(std::string_view text) {
  for (std::size_t i = 0; i < text.size(); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    const std::size_t extra = c < 0x80 ? 0 : (c >> 5) == 0x6 ? 1 : (c >> 4) == 0xE ? 2 : (c >> 3) == 0x1E ? 3 : 4;
    if (extra == 4) return false;
    for (std::size_t k = 0; k < extra; ++k)
      if (++i >= text.size() || (static_cast<unsigned char>(text[i]) >> 6) != 0x2) return false;
  }
  return true;
}

char detect_delimiter(std::string_view header) {
  if (header.find('\t') != std::string_view::npos) return '\t';
  if (header.find(';') != std::string_view::npos) return ';';
  return ',';
}

// Plain decimals such as "-12.345" or "7" (the bulk of every log): at most 19 digits, no
// exponent. Their value is digits / 10^k, and when digits < 2^53 and k <= 22 both are exact
// doubles, so the one IEEE division rounds correctly (Clinger's fast path) — the same double
// fast_float returns, at a fraction of the work. Returns false for anything else (fast_float
// then parses it, or reports what is wrong). `comma` also accepts ',' as the decimal mark.
bool parse_plain_decimal(const char* first, const char* last, bool comma, double& out) {
  static constexpr double kPow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                                      1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
  const bool negative = first < last && *first == '-';
  const char* p = first + (negative ? 1 : 0);
  std::uint64_t digits = 0;
  int count = 0, fraction = -1;  // fraction: digits after the mark (-1: no mark yet)
  for (; p < last; ++p) {
    const char c = *p;
    if (c >= '0' && c <= '9') {
      digits = digits * 10 + static_cast<std::uint64_t>(c - '0');
      if (++count > 19) return false;
      if (fraction >= 0) ++fraction;
    } else if ((c == '.' || (comma && c == ',')) && fraction < 0 && count > 0) {
      fraction = 0;
    } else {
      return false;
    }
  }
  if (count == 0 || fraction == 0 || digits > (std::uint64_t(1) << 53)) return false;
  const double value = static_cast<double>(digits) / kPow10[fraction < 0 ? 0 : fraction];
  out = negative ? -value : value;
  return true;
}

// The common row, parsed in one pass straight from the buffer: every field the reader needs
// is a plain decimal (as parse_plain_decimal accepts it, same value to the bit) that ends
// right at the delimiter or the line end ('\n', "\r\n", end of file), the first byte of the
// line is a digit or '-' (so not blank, not a comment), and the line has all needed fields.
// Fields not needed are skipped as the general path skips them. Anything else (spaces,
// quotes, '+', exponents, a short row, a lone '\r') returns false with nothing consumed, and
// the general path below parses the line and reports what is wrong. On success `values`
// holds the raw numbers per quantity slot and `next` the start of the following line.
bool parse_plain_row(const char* p, const char* end, char delimiter, bool comma, std::size_t needed_fields,
                     const int* slot_of_field, double* values, const char** next) {
  static constexpr double kPow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                                      1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
  if (p >= end || !((*p >= '0' && *p <= '9') || *p == '-')) return false;
  for (std::size_t field = 0; field < needed_fields; ++field) {
    if (slot_of_field[field] < 0) {
      while (p < end && *p != delimiter && *p != '\n' && *p != '\r') ++p;
    } else {
      const bool negative = p < end && *p == '-';
      p += negative ? 1 : 0;
      std::uint64_t digits = 0;
      int count = 0, fraction = -1;
      for (; p < end; ++p) {
        const char c = *p;
        if (c >= '0' && c <= '9') {
          digits = digits * 10 + static_cast<std::uint64_t>(c - '0');
          ++count;
          if (fraction >= 0) ++fraction;
        } else if ((c == '.' || (comma && c == ',')) && fraction < 0 && count > 0) {
          fraction = 0;
        } else {
          break;
        }
      }
      if (count == 0 || count > 19 || fraction == 0 || digits > (std::uint64_t(1) << 53)) return false;
      const double value = static_cast<double>(digits) / kPow10[fraction < 0 ? 0 : fraction];
      values[slot_of_field[field]] = negative ? -value : value;
    }
    // What ends the field: the delimiter, or the end of the line.
    if (p < end && *p == delimiter) {
      ++p;
      if (field + 1 == needed_fields) {  // later fields are not read
        const void* nl = std::memchr(p, '\n', static_cast<std::size_t>(end - p));
        *next = nl ? static_cast<const char*>(nl) + 1 : end;
        return true;
      }
      continue;
    }
    if (field + 1 != needed_fields) return false;  // a short row (or a stray byte): the general path says which
    if (p == end) {
      *next = end;
      return true;
    }
    if (*p == '\r') ++p;
    if (p == end) {
      *next = end;
      return true;
    }
    if (*p != '\n') return false;
    *next = p + 1;
    return true;
  }
  return false;  // needed_fields == 0: the general path
}

// The number of '\n' in [p, p + n), as std::count gives it, 30x faster on a bench log: a
// byte counter per block of at most 255 bytes cannot wrap, and GCC vectorises the block.
std::size_t count_newlines(const char* p, std::size_t n) {
  std::size_t total = 0;
  while (n > 0) {
    const std::size_t block = std::min<std::size_t>(n, 255);
    unsigned char in_block = 0;
    for (std::size_t i = 0; i < block; ++i) in_block += static_cast<unsigned char>(p[i] == '\n');
    total += in_block;
    p += block;
    n -= block;
  }
  return total;
}

struct FieldRef {
  std::string_view text;
  std::size_t column;  // 1-based byte column in the line
};

std::vector<FieldRef> split_fields(std::string_view line, char delimiter) {
  std::vector<FieldRef> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t at = line.find(delimiter, start);
    const std::size_t end = at == std::string_view::npos ? line.size() : at;
    fields.push_back({line.substr(start, end - start), start + 1});
    if (at == std::string_view::npos) break;
    start = at + 1;
  }
  // Trailing empty columns ("a,b,c,,") are not columns.
  while (fields.size() > 1 && trim(fields.back().text).empty()) fields.pop_back();
  return fields;
}

struct Column {
  std::size_t index = kNoColumn;  // 0-based field index
  double to_si = 1.0;
  std::string header;             // as written, for messages
  std::size_t header_column = 0;  // byte column of the header field
};

bool unit_equivalent(std::string_view a, std::string_view b, Dimension dimension) {
  const auto fa = unit_to_si(dimension, a), fb = unit_to_si(dimension, b);
  return fa && fb && *fa == *fb;
}

std::string header_summary(const std::vector<FieldRef>& fields) {
  std::string out;
  for (std::size_t i = 0; i < fields.size() && i < 8; ++i) {
    if (i) out += " | ";
    std::string_view t = trim(fields[i].text);
    out += std::string(t.substr(0, 40));
  }
  if (fields.size() > 8) out += " | ...";
  return out;
}

const char* kForeignHint =
    "for a foreign export map the columns: --column normal_force=NAME:UNIT --column normal_disp=NAME:UNIT "
    "--column time=NAME:UNIT (NAME or #INDEX; add --skip-lines N to reach the header, --encoding latin1 for "
    "Latin-1 text, --test normal)";

// Resolves the header into one Column per quantity (kNoColumn where absent).
std::array<Column, kQuantities> map_header(const std::vector<FieldRef>& fields, const ReadOptions& options,
                                           const std::string& file, std::size_t line,
                                           std::string_view raw_header) {
  std::array<Column, kQuantities> columns;
  std::vector<bool> taken(fields.size(), false);

  auto assign = [&](LogQuantity q, std::size_t index, std::string_view unit, bool from_mapping) {
    Column& c = columns[slot(q)];
    const FieldRef& field = fields[index];
    if (c.index != kNoColumn)
      throw LogReadError(file, line, field.column,
                         "column '" + std::string(trim(field.text)) + "' is a second " + to_string(q) +
                             " column (the first is '" + c.header + "'); expected one column per quantity" +
                             (from_mapping ? "" : " (map the one to use with --column)"));
    c.index = index;
    c.header = std::string(trim(field.text));
    c.header_column = field.column;
    taken[index] = true;
    if (q == LogQuantity::phase) return;
    const Dimension d = dimension_of(q);
    const std::string_view use = unit.empty() ? std::string_view(canonical_unit(q)) : unit;
    const auto factor = unit_to_si(d, use);
    if (!factor)
      throw LogReadError(file, line, field.column,
                         "unit '" + std::string(use) + "' of column '" + c.header + "' is not known; expected one of " +
                             known_units(d));
    c.to_si = *factor;
  };

  // 1. Columns the command line maps.
  if (options.columns) {
    for (const auto& [q, spec] : options.columns->columns) {
      std::size_t found = kNoColumn;
      if (spec.index != 0) {
        if (spec.index > fields.size())
          throw LogReadError(file, line, raw_header.size() + 1,
                             "--column " + std::string(to_string(q)) + "=#" + std::to_string(spec.index) +
                                 " but the header has " + std::to_string(fields.size()) +
                                 " columns; expected an index from 1 to " + std::to_string(fields.size()));
        found = spec.index - 1;
      } else {
        const std::string wanted = normalise_name(spec.name);
        std::vector<std::size_t> candidates;
        for (std::size_t i = 0; i < fields.size(); ++i) {
          const HeaderField h = split_header_field(fields[i].text);
          if (normalise_name(h.name) == wanted || normalise_name(fields[i].text) == wanted) candidates.push_back(i);
        }
        if (candidates.size() > 1 && !spec.unit.empty() && q != LogQuantity::phase) {
          std::vector<std::size_t> same_unit;
          for (std::size_t i : candidates)
            if (unit_equivalent(split_header_field(fields[i].text).unit, spec.unit, dimension_of(q)))
              same_unit.push_back(i);
          if (!same_unit.empty()) candidates = same_unit;
        }
        if (candidates.empty())
          throw LogReadError(file, line, 1,
                             "--column " + std::string(to_string(q)) + "=" + spec.name +
                                 " matches no column of the header '" + header_summary(fields) +
                                 "'; expected one of its column names or #INDEX");
        if (candidates.size() > 1)
          throw LogReadError(file, line, fields[candidates[1]].column,
                             "--column " + std::string(to_string(q)) + "=" + spec.name + " matches columns " +
                                 std::to_string(candidates[0] + 1) + " and " + std::to_string(candidates[1] + 1) +
                                 "; expected one (use #INDEX or add the unit)");
        found = candidates.front();
      }
      if (taken[found]) {
        std::string other;
        for (const auto& [q2, spec2] : options.columns->columns)
          if (columns[slot(q2)].index == found) other = to_string(q2);
        throw LogReadError(file, line, fields[found].column,
                           "--column " + std::string(to_string(q)) + " and --column " + other +
                               " both map column '" + std::string(trim(fields[found].text)) +
                               "'; expected one column per quantity");
      }
      const HeaderField h = split_header_field(fields[found].text);
      assign(q, found, spec.unit.empty() ? h.unit : std::string_view(spec.unit), true);
    }
  }

  // 2. Every other column through the alias table.
  for (std::size_t i = 0; i < fields.size(); ++i) {
    if (taken[i]) continue;
    const HeaderField h = split_header_field(fields[i].text);
    const std::string name = normalise_name(h.name);
    std::optional<LogQuantity> q;
    std::string suffix_unit;
    if (h.bracketed) {
      q = quantity_for_alias(name);
    } else if (auto m = match_alias_with_unit_suffix(name)) {
      q = m->quantity;
      suffix_unit = m->unit;
    } else {
      q = quantity_for_alias(name);
    }
    if (!q) continue;
    if (options.columns && options.columns->columns.count(*q)) continue;  // the mapping chose another
    assign(*q, i, h.bracketed ? h.unit : std::string_view(suffix_unit), false);
  }

  const bool has_force = columns[slot(LogQuantity::normal_force)].index != kNoColumn ||
                         columns[slot(LogQuantity::tangential_force)].index != kNoColumn;
  const bool has_disp = columns[slot(LogQuantity::normal_disp)].index != kNoColumn ||
                        columns[slot(LogQuantity::tangential_disp)].index != kNoColumn;
  if (!has_force || !has_disp) {
    std::string message = "header '" + header_summary(fields) + "' has no recognisable " +
                          (!has_force && !has_disp ? "force or displacement" : !has_force ? "force" : "displacement") +
                          " column; expected names such as time_s,normal_disp_um,normal_force_N or "
                          "'Vertical Load (mN)', 'Fn [N]', 'dn [um]'; ";
    if (!valid_utf8(raw_header)) message += "the header is not UTF-8 (pass --encoding latin1?); ";
    throw LogReadError(file, line, 1, message + kForeignHint);
  }
  const bool normal_pair = columns[slot(LogQuantity::normal_force)].index != kNoColumn &&
                           columns[slot(LogQuantity::normal_disp)].index != kNoColumn;
  const bool tangential_pair = columns[slot(LogQuantity::tangential_force)].index != kNoColumn &&
                               columns[slot(LogQuantity::tangential_disp)].index != kNoColumn;
  if (!normal_pair && !tangential_pair)
    throw LogReadError(file, line, 1,
                       "header '" + header_summary(fields) +
                           "' has no force and displacement of the same arm; expected normal_force with "
                           "normal_disp, or tangential_force with tangential_disp; " + kForeignHint);
  if (columns[slot(LogQuantity::time)].index == kNoColumn)
    throw LogReadError(file, line, 1,
                       "header '" + header_summary(fields) +
                           "' has no time column; expected time_s, 'Time (s)', 'Time [ms]' or --column time=NAME:UNIT");
  return columns;
}

std::optional<PhaseKind> phase_from_text(std::string_view text) {
  const std::string name = normalise_name(text);
  if (name == "approach") return PhaseKind::approach;
  if (name == "load" || name == "loading") return PhaseKind::load;
  if (name == "hold") return PhaseKind::hold;
  if (name == "unload" || name == "unloading") return PhaseKind::unload;
  if (name == "shear") return PhaseKind::shear;
  return std::nullopt;
}

// Runs of equal per-row kinds; shear runs are split into legs by the segmenter's
// reversal logic so they carry a direction.
std::vector<Phase> phases_from_rows(const ApparatusLog& log, const std::vector<PhaseKind>& kinds) {
  std::vector<Phase> phases;
  for (std::size_t i = 0; i < kinds.size();) {
    std::size_t j = i + 1;
    while (j < kinds.size() && kinds[j] == kinds[i]) ++j;
    if (kinds[i] == PhaseKind::shear) {
      for (const Phase& leg : split_shear_legs(log, i, j)) phases.push_back(leg);
    } else {
      phases.push_back(Phase{kinds[i], i, j, 0});
    }
    i = j;
  }
  orient_shear_legs(phases);
  return phases;
}

MetadataSource command_line_source(const std::map<std::string, std::string>& metadata, const std::string& file) {
  MetadataSource out;
  for (const auto& [key, value] : metadata) out[key] = MetadataValue{value, MetadataOrigin{file, 0, 0}, true};
  return out;
}

ApparatusLog parse_log(std::string_view raw, const std::string& file, const ReadOptions& options,
                       const MetadataSource& sidecar) {
  std::string converted;
  std::string_view bytes = raw;
  const std::string encoding = normalise_name(options.encoding);
  if (encoding == "latin1" || encoding == "latin 1" || encoding == "iso 8859 1" || encoding == "iso8859 1") {
    converted = latin1_to_utf8(raw);
    bytes = converted;
  } else if (!(encoding.empty() || encoding == "utf8" || encoding == "utf 8")) {
    throw LogReadError(file, 0, 0, "encoding '" + options.encoding + "' is not known; expected utf-8 or latin1");
  }
  if (bytes.size() >= 3 && std::memcmp(bytes.data(), "\xEF\xBB\xBF", 3) == 0) bytes.remove_prefix(3);

  LineCursor cursor(bytes);
  std::string_view line;
  for (std::size_t i = 0; i < options.skip_lines; ++i)
    if (!cursor.next(line))
      throw LogReadError(file, cursor.number(), 1,
                         "file ends within the " + std::to_string(options.skip_lines) +
                             " lines --skip-lines skips; expected a header after them");

  // Preamble: `# key: value` metadata and blank lines, up to the header.
  MetadataSource file_metadata;
  bool have_header = false;
  while (cursor.next(line)) {
    if (blank(line)) continue;
    if (comment(line)) {
      const std::size_t hash = line.find('#');
      const std::string_view body = line.substr(hash + 1);
      const std::size_t colon = body.find(':');
      if (colon == std::string_view::npos) continue;  // a plain comment
      const std::string_view key = trim(body.substr(0, colon));
      if (key.empty() || key.find(' ') != std::string_view::npos) continue;
      const std::string_view value_raw = body.substr(colon + 1);
      const std::string_view value = trim(value_raw);
      const std::size_t value_column =
          value.empty() ? hash + colon + 3 : static_cast<std::size_t>(value.data() - line.data()) + 1;
      file_metadata[std::string(key)] = MetadataValue{std::string(value), MetadataOrigin{file, cursor.number(), value_column}};
      continue;
    }
    have_header = true;
    break;
  }
  if (!have_header)
    throw LogReadError(file, cursor.number() + 1, 1, "file ends before a column header; expected a header row such as "
                                                     "time_s,normal_disp_um,normal_force_N,tangential_disp_um,tangential_force_N");

  ApparatusLog log;
  log.source_path = file;
  log.header_line = cursor.number();
  const std::size_t header_line = cursor.number();
  const char delimiter = detect_delimiter(line);
  const std::vector<FieldRef> header_fields = split_fields(line, delimiter);
  const auto columns = map_header(header_fields, options, file, header_line, line);

  bool test_given = false;
  apply_metadata(merge_metadata(file_metadata, sidecar, command_line_source(options.metadata, file)), log, test_given);

  // Field index -> destination slot; the row loop reads only the fields it needs.
  std::size_t needed_fields = 0;
  std::array<std::size_t, kQuantities> index_of{};
  for (std::size_t q = 0; q < kQuantities; ++q) {
    index_of[q] = columns[q].index;
    if (columns[q].index != kNoColumn) needed_fields = std::max(needed_fields, columns[q].index + 1);
  }
  std::vector<int> slot_of_field(needed_fields, -1);
  for (std::size_t q = 0; q < kQuantities; ++q)
    if (index_of[q] != kNoColumn) slot_of_field[index_of[q]] = static_cast<int>(q);

  std::array<std::vector<double>*, kQuantities> destination{&log.time_s, &log.normal_disp_m, &log.normal_force_N,
                                                            &log.tangential_disp_m, &log.tangential_force_N, nullptr};
  const std::size_t expected_rows =
      count_newlines(cursor.position(), cursor.remaining_bytes()) + 1;
  for (std::size_t q = 0; q < 5; ++q)
    if (index_of[q] != kNoColumn) destination[q]->reserve(expected_rows);
  std::vector<PhaseKind> row_phases;
  const bool has_phase_column = index_of[slot(LogQuantity::phase)] != kNoColumn;
  if (has_phase_column) row_phases.reserve(expected_rows);

  const fast_float::parse_options dot_options(fast_float::chars_format::general, '.');
  const fast_float::parse_options comma_options(fast_float::chars_format::general, ',');
  const bool decimal_comma_allowed = delimiter == ';';
  double previous_time = -std::numeric_limits<double>::infinity();
  std::size_t previous_time_line = 0;

  // Rows with a phase column always take the general path (the phase is text).
  const bool plain_rows_possible = !has_phase_column && needed_fields > 0;
  // The quantities a row fills: those some field is read into (two quantities mapped onto one
  // field fill only the one slot_of_field names, as on the general path).
  std::array<bool, kQuantities> filled{};
  for (std::size_t field = 0; field < needed_fields; ++field)
    if (slot_of_field[field] >= 0) filled[static_cast<std::size_t>(slot_of_field[field])] = true;
  while (true) {
    if (plain_rows_possible && !cursor.at_end()) {
      double values[kQuantities];
      const char* next = nullptr;
      if (parse_plain_row(cursor.position(), cursor.end(), delimiter, decimal_comma_allowed, needed_fields,
                          slot_of_field.data(), values, &next)) {
        std::size_t q = 0;
        for (; q < 5; ++q) {
          if (!filled[q]) continue;
          values[q] *= columns[q].to_si;
          if (q == slot(LogQuantity::time) && values[q] < previous_time) break;  // the general path reports it
        }
        if (q == 5) {
          for (std::size_t k = 0; k < 5; ++k)
            if (filled[k]) destination[k]->push_back(values[k]);
          if (filled[slot(LogQuantity::time)]) {
            previous_time = values[slot(LogQuantity::time)];
            previous_time_line = cursor.number() + 1;
          }
          cursor.consume_line(next);
          continue;
        }
      }
    }
    if (!cursor.next(line)) break;
    if (line.empty() || blank(line) || comment(line)) continue;
    const char* const line_begin = line.data();
    const char* const line_end = line_begin + line.size();
    const char* p = line_begin;
    bool line_used_up = false;
    for (std::size_t field = 0; field < needed_fields; ++field) {
      if (line_used_up) {
        const std::size_t q = static_cast<std::size_t>(slot_of_field[needed_fields - 1]);
        throw LogReadError(file, cursor.number(), line.size() + 1,
                           "row has " + std::to_string(field) + " fields; expected at least " +
                               std::to_string(needed_fields) + " (up to column '" + columns[q].header + "')");
      }
      const char* end = static_cast<const char*>(std::memchr(p, delimiter, static_cast<std::size_t>(line_end - p)));
      if (!end) {
        end = line_end;
        line_used_up = true;
      }
      const int target = slot_of_field[field];
      if (target >= 0) {
        const char* first = p;
        const char* last = end;
        while (first < last && (*first == ' ' || *first == '\t' || *first == '"')) ++first;
        while (last > first && (last[-1] == ' ' || last[-1] == '\t' || last[-1] == '"')) --last;
        const std::size_t column = static_cast<std::size_t>(first - line_begin) + 1;
        const Column& c = columns[static_cast<std::size_t>(target)];
        if (target == static_cast<int>(slot(LogQuantity::phase))) {
          const auto kind = phase_from_text(std::string_view(first, static_cast<std::size_t>(last - first)));
          if (!kind)
            throw LogReadError(file, cursor.number(), column,
                               "phase '" + std::string(first, last) +
                                   "' is not known; expected approach, load, hold, unload or shear");
          row_phases.push_back(*kind);
        } else {
          if (first == last)
            throw LogReadError(file, cursor.number(), column,
                               "field of column '" + c.header + "' is empty; expected a number");
          const char* number_begin = (*first == '+' && last - first > 1) ? first + 1 : first;
          double value = 0.0;
          if (!parse_plain_decimal(number_begin, last, decimal_comma_allowed, value)) {
            auto result = fast_float::from_chars_advanced(number_begin, last, value, dot_options);
            if (decimal_comma_allowed && result.ec == std::errc() && result.ptr != last && *result.ptr == ',')
              result = fast_float::from_chars_advanced(number_begin, last, value, comma_options);
            if (result.ec != std::errc() || result.ptr != last) {
              // fast_float reports overflow as an error with the whole field consumed.
              if (result.ptr == last && result.ec == std::errc::result_out_of_range)
                throw LogReadError(file, cursor.number(), column,
                                   "field '" + std::string(first, last) + "' of column '" + c.header +
                                       "' is out of range; expected a finite number");
              throw LogReadError(file, cursor.number(), column,
                                 "field '" + std::string(first, std::min(last, first + 40)) + "' of column '" +
                                     c.header + "' is not a number; expected a number such as 0.052" +
                                     (delimiter == ';' ? " or 0,052" : ""));
            }
            if (!std::isfinite(value))
              throw LogReadError(file, cursor.number(), column,
                                 "field '" + std::string(first, last) + "' of column '" + c.header +
                                     "' is " + (std::isnan(value) ? "NaN" : "infinite") + "; expected a finite number");
          }
          value *= c.to_si;
          if (target == static_cast<int>(slot(LogQuantity::time))) {
            if (value < previous_time)
              throw LogReadError(file, cursor.number(), column,
                                 "time " + std::string(first, last) + " is earlier than the time on line " +
                                     std::to_string(previous_time_line) + "; expected time that never runs backwards");
            previous_time = value;
            previous_time_line = cursor.number();
          }
          destination[static_cast<std::size_t>(target)]->push_back(value);
        }
      }
      if (!line_used_up) p = end + 1;
    }
  }

  const std::size_t rows = log.time_s.size();
  if (rows == 0)
    throw LogReadError(file, cursor.number() + 1, 1, "no data rows after the header on line " +
                                                         std::to_string(header_line) + "; expected at least one row");
  // An arm without columns did not move and carried no force: zeros, not absent data.
  for (std::size_t q = 1; q < 5; ++q)
    if (index_of[q] == kNoColumn) destination[q]->assign(rows, 0.0);

  if (has_phase_column) {
    log.phases = phases_from_rows(log, row_phases);
    log.phases_from_column = true;
  } else if (options.infer_phases) {
    log.phases = segment_phases(log);
  }
  if (!test_given) {
    // No `test` anywhere: judge it from what the arms did.
    bool shear = false, load = false;
    for (const Phase& p : log.phases) {
      shear |= p.kind == PhaseKind::shear;
      load |= p.kind == PhaseKind::load;
    }
    log.test = shear && load ? TestKind::combined : shear ? TestKind::tangential : TestKind::normal;
  }
  return log;
}

}  // namespace

ApparatusLog parse_apparatus_log(std::string_view bytes, const std::string& source_name, const ReadOptions& options,
                                 const std::map<std::string, std::string>& sidecar) {
  MetadataSource side;
  for (const auto& [key, value] : sidecar) side[key] = MetadataValue{value, MetadataOrigin{"sidecar", 0, 0}};
  ApparatusLog log = parse_log(bytes, source_name, options, side);
  log.source_sha256 = sha256_hex(bytes);
  return log;
}

ApparatusLog read_apparatus_log(const std::filesystem::path& path, const ReadOptions& options) {
  const std::string name = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw LogReadError(name, 0, 0, "cannot open the file; expected a readable apparatus log");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) throw LogReadError(name, 0, 0, "cannot read the file; expected a regular file");
  std::string bytes(static_cast<std::size_t>(size), '\0');
  in.seekg(0, std::ios::beg);
  in.read(bytes.data(), size);
  if (!in) throw LogReadError(name, 0, 0, "reading the file failed; expected a readable apparatus log");

  MetadataSource sidecar;
  if (options.read_sidecar)
    if (const auto sidecar_path = find_sidecar(path)) sidecar = read_sidecar_entries(*sidecar_path);
  ApparatusLog log = parse_log(bytes, name, options, sidecar);
  log.source_sha256 = sha256_hex(bytes);
  return log;
}

}  // namespace graincal
