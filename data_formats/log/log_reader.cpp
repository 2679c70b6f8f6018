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

bool blank_byte(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '"'; }

// A non-empty field beyond the header's columns: its text (trimmed) and 0-based index past
// `p`. Empty trailing fields (a trailing delimiter) are not fields; a value there is, since
// it would otherwise be dropped or shift the row (`3,5` for 3.5 under a comma delimiter).
struct ExtraField {
  const char* text = nullptr;  // nullptr: none
  std::size_t length = 0;
  std::size_t index = 0;  // fields after `p`, counting the one at `p` as 0
};

// `p` is the start of a field; the first `allowed` fields from there are header columns.
ExtraField first_extra_field(const char* p, const char* line_end, char delimiter, std::size_t allowed) {
  for (std::size_t index = 0;; ++index) {
    const char* end = static_cast<const char*>(std::memchr(p, delimiter, static_cast<std::size_t>(line_end - p)));
    if (!end) end = line_end;
    if (index >= allowed) {
      const char* first = p;
      const char* last = end;
      while (first < last && blank_byte(*first)) ++first;
      while (last > first && blank_byte(last[-1])) --last;
      if (first < last) return {first, static_cast<std::size_t>(last - first), index};
    }
    if (end == line_end) return {};
    p = end + 1;
  }
}

// The common row, parsed in one pass straight from the buffer: every field the reader needs
// is a plain decimal (as parse_plain_decimal accepts it, same value to the bit) that ends
// right at the delimiter or the line end ('\n', "\r\n", end of file), the first byte of the
// line is a digit or '-' (so not blank, not a comment), and the line has all needed fields.
// Fields not needed are skipped as the general path skips them; a value beyond the header's
// columns returns false (the general path reports it). Anything else (spaces,
// quotes, '+', exponents, a short row, a lone '\r') returns false with nothing consumed, and
// the general path below parses the line and reports what is wrong. On success `values`
// holds the raw numbers per quantity slot and `next` the start of the following line.
bool parse_plain_row(const char* p, const char* end, char delimiter, bool comma, std::size_t needed_fields,
                     std::size_t header_fields, const int* slot_of_field, double* values, const char** next) {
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
      if (field + 1 == needed_fields) {  // later fields are not parsed, only checked to exist in the header
        const void* nl = std::memchr(p, '\n', static_cast<std::size_t>(end - p));
        const char* line_end = nl ? static_cast<const char*>(nl) : end;
        if (first_extra_field(p, line_end, delimiter, header_fields - needed_fields).text) return false;
        *next = nl ? line_end + 1 : end;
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

// How much of a file is looked at before the rest is read: enough to tell text from binary.
constexpr std::size_t kHeadBytes = 64 * 1024;
// The reader holds the whole file (and ~40 bytes per row): a bound on what a log may cost.
// The bench's longest runs are a few MB; a 1 GiB text log is already ~40 million rows.
constexpr std::uintmax_t kMaxLogBytes = std::uintmax_t(1) << 30;

struct WideText {
  const char* kind;   // for the message
  const char* iconv;  // the name iconv -f takes
};

// UTF-16/UTF-32 by byte-order mark, or UTF-16 without one: text whose every other byte is NUL.
std::optional<WideText> wide_text(std::string_view head) {
  const auto starts = [&](std::string_view mark) { return head.substr(0, mark.size()) == mark; };
  if (starts(std::string_view("\xFF\xFE\0\0", 4))) return WideText{"UTF-32 (little-endian)", "UTF-32"};
  if (starts(std::string_view("\0\0\xFE\xFF", 4))) return WideText{"UTF-32 (big-endian)", "UTF-32"};
  if (starts("\xFF\xFE")) return WideText{"UTF-16 (little-endian)", "UTF-16"};
  if (starts("\xFE\xFF")) return WideText{"UTF-16 (big-endian)", "UTF-16"};
  const std::size_t pairs = std::min<std::size_t>(head.size(), 4096) / 2;
  std::size_t even = 0, odd = 0;  // NULs at even and odd offsets
  for (std::size_t i = 0; i < 2 * pairs; ++i) (i % 2 ? odd : even) += head[i] == '\0';
  if (pairs >= 2 && 4 * odd >= 3 * pairs && 8 * even <= pairs) return WideText{"UTF-16 (little-endian)", "UTF-16LE"};
  if (pairs >= 2 && 4 * even >= 3 * pairs && 8 * odd <= pairs) return WideText{"UTF-16 (big-endian)", "UTF-16BE"};
  return std::nullopt;
}

// Refuses, from the first bytes alone, what is not a text log: UTF-16/32 text (which would
// otherwise be reported as a header of '\xff\xfe#...') and binary data (a NUL byte).
void check_text_head(std::string_view head, const std::string& file) {
  if (const auto wide = wide_text(head))
    throw LogReadError(file, 1, 1, std::string("the file is ") + wide->kind +
                                       " text; expected UTF-8: save it as UTF-8 (a spreadsheet's \"CSV UTF-8\") "
                                       "or convert it with iconv -f " + wide->iconv + " -t UTF-8");
  const std::size_t nul = head.find('\0');
  if (nul == std::string_view::npos) return;
  const std::size_t line_start = nul == 0 ? std::string_view::npos : head.rfind('\n', nul - 1);
  const std::size_t column = line_start == std::string_view::npos ? nul + 1 : nul - line_start;
  throw LogReadError(file, count_newlines(head.data(), nul) + 1, column,
                     "NUL byte at offset " + std::to_string(nul) +
                         ": the file is binary, not a text log; expected a UTF-8 or Latin-1 apparatus log");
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
    out += echo(trim(fields[i].text));
  }
  if (fields.size() > 8) out += " | ...";
  return out;
}

const char* kForeignHint =
    "for a foreign export map the columns: --column normal_force=NAME:UNIT --column normal_disp=NAME:UNIT "
    "--column time=NAME:UNIT (NAME or #INDEX; add --skip-lines N to reach the header, --encoding latin1 for "
    "Latin-1 text, --test normal)";

// Header names a quantity is usually written as, for the message that says it is missing.
const char* example_headers(LogQuantity q) {
  switch (q) {
    case LogQuantity::time: return "time_s, 'Time (s)' or 'Time [ms]'";
    case LogQuantity::normal_disp: return "normal_disp_um, 'Vertical Displacement [mm]' or 'dn [um]'";
    case LogQuantity::normal_force: return "normal_force_N, 'Vertical Load (mN)' or 'Fn [N]'";
    case LogQuantity::tangential_disp: return "tangential_disp_um, 'Horizontal Displacement [mm]' or 'dt [um]'";
    case LogQuantity::tangential_force: return "tangential_force_N, 'Horizontal Load (mN)' or 'Ft [N]'";
    case LogQuantity::phase: return "phase";
  }
  return "";
}

std::string located(const std::string& file, std::size_t line, std::size_t column, const std::string& text) {
  return file + ":" + std::to_string(line) + ":" + std::to_string(column) + ": " + text;
}

// Resolves a header into one Column per quantity (kNoColumn where absent): first the
// command line's mapping, then the alias table; then refuses what would leave a quantity
// the fits need unread (it would otherwise be zero-filled).
class HeaderMapper {
 public:
  HeaderMapper(const std::vector<FieldRef>& fields, const ReadOptions& options, const std::string& file,
               std::size_t line, std::string_view raw_header, std::vector<std::string>& warnings)
      : fields_(fields), options_(options), file_(file), line_(line), raw_header_(raw_header),
        warnings_(warnings), taken_(fields.size(), false) {}

  std::array<Column, kQuantities> map() {
    if (options_.columns)
      for (const auto& [q, spec] : options_.columns->columns) assign(q, find_mapped(q, spec), spec.unit, true);
    map_aliases();
    refuse_unknown_unit_suffixes();
    require_quantities();
    return columns_;
  }

 private:
  bool has(LogQuantity q) const { return columns_[slot(q)].index != kNoColumn; }
  [[noreturn]] void fail(std::size_t column, const std::string& message) const {
    throw LogReadError(file_, line_, column, message);
  }

  // `unit`: the mapping's, else empty to take the field's own (bracketed or suffix) unit.
  void assign(LogQuantity q, std::size_t index, std::string_view unit, bool from_mapping) {
    Column& c = columns_[slot(q)];
    const FieldRef& field = fields_[index];
    if (c.index != kNoColumn)
      fail(field.column, "column '" + echo(trim(field.text)) + "' is a second " + to_string(q) +
                             " column (the first is '" + c.header + "'); expected one column per quantity" +
                             (from_mapping ? "" : " (map the one to use with --column)"));
    c.index = index;
    c.header = echo(trim(field.text));
    c.header_column = field.column;
    taken_[index] = true;
    if (q != LogQuantity::phase) set_unit(q, c, unit.empty() ? field_unit(field.text) : unit);
  }

  // The unit a header field names: in brackets, or as the canonical names' suffix (`time_ms`).
  static std::string field_unit(std::string_view text) {
    const HeaderField h = split_header_field(text);
    if (h.bracketed) return std::string(h.unit);
    const auto m = match_alias_with_unit_suffix(normalise_name(h.name));
    return m ? m->unit : std::string();
  }

  void set_unit(LogQuantity q, Column& c, std::string_view unit) {
    const Dimension d = dimension_of(q);
    if (unit.empty()) {  // said, not silently assumed: a column in mm read as um is off 1000x
      warnings_.push_back(located(file_, line_, c.header_column,
                                  "column '" + c.header + "' names no unit; read as " + canonical_unit(q) +
                                      ", the canonical unit of " + to_string(q) + " (write it as '" + c.header +
                                      " [" + canonical_unit(q) + "]', or pass --column " + to_string(q) + "=" +
                                      c.header + ":UNIT if it is in another unit)"));
      unit = canonical_unit(q);
    }
    const auto factor = unit_to_si(d, unit);
    if (!factor)
      fail(c.header_column, "unit '" + echo(unit) + "' of column '" + c.header + "' is not known; expected one of " +
                                known_units(d));
    c.to_si = *factor;
  }

  std::size_t find_mapped(LogQuantity q, const ColumnSpec& spec) const {
    const std::size_t found = spec.index != 0 ? mapped_index(q, spec) : mapped_name(q, spec);
    if (taken_[found]) {
      std::string other;
      for (const auto& [q2, spec2] : options_.columns->columns)
        if (columns_[slot(q2)].index == found) other = to_string(q2);
      fail(fields_[found].column, "--column " + std::string(to_string(q)) + " and --column " + other +
                                      " both map column '" + echo(trim(fields_[found].text)) +
                                      "'; expected one column per quantity");
    }
    return found;
  }

  std::size_t mapped_index(LogQuantity q, const ColumnSpec& spec) const {
    if (spec.index > fields_.size())
      fail(raw_header_.size() + 1, "--column " + std::string(to_string(q)) + "=#" + std::to_string(spec.index) +
                                       " but the header has " + std::to_string(fields_.size()) +
                                       " columns; expected an index from 1 to " + std::to_string(fields_.size()));
    return spec.index - 1;
  }

  std::size_t mapped_name(LogQuantity q, const ColumnSpec& spec) const {
    const std::string wanted = normalise_name(spec.name);
    std::vector<std::size_t> candidates;
    for (std::size_t i = 0; i < fields_.size(); ++i) {
      const HeaderField h = split_header_field(fields_[i].text);
      if (normalise_name(h.name) == wanted || normalise_name(fields_[i].text) == wanted) candidates.push_back(i);
    }
    if (candidates.size() > 1 && !spec.unit.empty() && q != LogQuantity::phase) {
      std::vector<std::size_t> same_unit;
      for (std::size_t i : candidates)
        if (unit_equivalent(split_header_field(fields_[i].text).unit, spec.unit, dimension_of(q)))
          same_unit.push_back(i);
      if (!same_unit.empty()) candidates = same_unit;
    }
    if (candidates.empty())
      fail(1, "--column " + std::string(to_string(q)) + "=" + echo(spec.name) + " matches no column of the header '" +
                  header_summary(fields_) + "'; expected one of its column names or #INDEX");
    if (candidates.size() > 1)
      fail(fields_[candidates[1]].column,
           "--column " + std::string(to_string(q)) + "=" + echo(spec.name) + " matches columns " +
               std::to_string(candidates[0] + 1) + " and " + std::to_string(candidates[1] + 1) +
               "; expected one (use #INDEX or add the unit)");
    return candidates.front();
  }

  // Every column the mapping did not take, through the alias table.
  void map_aliases() {
    for (std::size_t i = 0; i < fields_.size(); ++i) {
      if (taken_[i]) continue;
      const HeaderField h = split_header_field(fields_[i].text);
      const std::string name = normalise_name(h.name);
      std::optional<LogQuantity> q;
      if (h.bracketed) q = quantity_for_alias(name);
      else if (auto m = match_alias_with_unit_suffix(name)) q = m->quantity;
      else q = quantity_for_alias(name);
      if (!q) {
        remember_unit_miss(i, h, name);
        continue;
      }
      if (options_.columns && options_.columns->columns.count(*q)) continue;  // the mapping chose another
      assign(*q, i, {}, false);
    }
  }

  // `normal_force_furlongs`: an alias with a word after it that is no unit. Refused below
  // only when no other column gives the quantity (else it is just another column).
  void remember_unit_miss(std::size_t index, const HeaderField& h, std::string_view name) {
    if (h.bracketed) return;
    if (const auto miss = match_alias_with_unknown_suffix(name))
      if (!unit_miss_[slot(miss->quantity)]) unit_miss_[slot(miss->quantity)] = UnitMiss{index, miss->unit};
  }

  void refuse_unknown_unit_suffixes() const {
    for (std::size_t q = 0; q < kQuantities; ++q) {
      if (!unit_miss_[q] || columns_[q].index != kNoColumn) continue;
      const auto quantity = static_cast<LogQuantity>(q);
      const FieldRef& field = fields_[unit_miss_[q]->index];
      fail(field.column, "unit '" + echo(unit_miss_[q]->unit) + "' of column '" + echo(trim(field.text)) +
                             "' is not known; expected one of " + known_units(dimension_of(quantity)) +
                             " (or map it with --column " + to_string(quantity) + "=NAME:UNIT)");
    }
  }

  // Time and the normal arm are in every test (a shear runs under a normal force); the
  // tangential arm is both columns or none.
  void require_quantities() const {
    const bool force = has(LogQuantity::normal_force) || has(LogQuantity::tangential_force);
    const bool disp = has(LogQuantity::normal_disp) || has(LogQuantity::tangential_disp);
    if (!force || !disp)
      fail(1, "header '" + header_summary(fields_) + "' has no recognisable " +
                  (!force && !disp ? "force or displacement" : !force ? "force" : "displacement") +
                  " column; expected names such as time_s,normal_disp_um,normal_force_N or "
                  "'Vertical Load (mN)', 'Fn [N]', 'dn [um]'; " + utf8_hint() + kForeignHint);
    for (LogQuantity q : {LogQuantity::time, LogQuantity::normal_disp, LogQuantity::normal_force})
      if (!has(q)) refuse_missing(q, "");
    if (has(LogQuantity::tangential_disp) != has(LogQuantity::tangential_force))
      refuse_missing(has(LogQuantity::tangential_disp) ? LogQuantity::tangential_force : LogQuantity::tangential_disp,
                     has(LogQuantity::tangential_disp) ? " (it has tangential_disp)" : " (it has tangential_force)");
  }

  [[noreturn]] void refuse_missing(LogQuantity q, const std::string& why) const {
    fail(1, "header '" + header_summary(fields_) + "' has no " + to_string(q) + " column" + why +
                "; expected one such as " + example_headers(q) + ", " + utf8_hint() +
                "or map the column that holds it with --column " + to_string(q) + "=NAME:UNIT");
  }

  std::string utf8_hint() const {
    return valid_utf8(raw_header_) ? "" : "the header is not UTF-8 (pass --encoding latin1?); ";
  }

  struct UnitMiss {
    std::size_t index;
    std::string unit;
  };
  const std::vector<FieldRef>& fields_;
  const ReadOptions& options_;
  const std::string& file_;
  std::size_t line_;
  std::string_view raw_header_;
  std::vector<std::string>& warnings_;
  std::vector<bool> taken_;
  std::array<Column, kQuantities> columns_;
  std::array<std::optional<UnitMiss>, kQuantities> unit_miss_;
};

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

// The bytes as UTF-8 (converted from Latin-1 when asked), without a UTF-8 byte-order mark;
// UTF-16 and binary files are refused here, from their first bytes.
std::string_view decode(std::string_view raw, const ReadOptions& options, const std::string& file,
                        std::string& converted) {
  const std::string encoding = normalise_name(options.encoding);
  const bool latin1 = encoding == "latin1" || encoding == "latin 1" || encoding == "iso 8859 1" || encoding == "iso8859 1";
  if (!latin1 && !(encoding.empty() || encoding == "utf8" || encoding == "utf 8"))
    throw LogReadError(file, 0, 0, "encoding '" + echo(options.encoding) + "' is not known; expected utf-8 or latin1");
  check_text_head(raw.substr(0, kHeadBytes), file);
  std::string_view bytes = raw;
  if (latin1) {
    converted = latin1_to_utf8(raw);
    bytes = converted;
  }
  if (bytes.size() >= 3 && std::memcmp(bytes.data(), "\xEF\xBB\xBF", 3) == 0) bytes.remove_prefix(3);
  return bytes;
}

void skip_raw_lines(LineCursor& cursor, std::size_t count, const std::string& file) {
  std::string_view line;
  for (std::size_t i = 0; i < count; ++i)
    if (!cursor.next(line))
      throw LogReadError(file, cursor.number(), 1,
                         "file ends within the " + std::to_string(count) +
                             " lines --skip-lines skips; expected a header after them");
}

// One `# key: value` line into `out`. A key given twice is refused, naming both lines:
// which of two radii is the right one cannot be guessed (the later used to win unsaid).
void add_metadata_line(std::string_view line, std::size_t number, const std::string& file, MetadataSource& out) {
  const std::size_t hash = line.find('#');
  const std::string_view body = line.substr(hash + 1);
  const std::size_t colon = body.find(':');
  if (colon == std::string_view::npos) return;  // a plain comment
  const std::string_view key = trim(body.substr(0, colon));
  if (key.empty() || key.find(' ') != std::string_view::npos) return;
  const std::string_view value = trim(body.substr(colon + 1));
  const std::size_t value_column =
      value.empty() ? hash + colon + 3 : static_cast<std::size_t>(value.data() - line.data()) + 1;
  const auto [it, added] =
      out.try_emplace(std::string(key), MetadataValue{std::string(value), MetadataOrigin{file, number, value_column}});
  if (!added)
    throw LogReadError(file, number, static_cast<std::size_t>(key.data() - line.data()) + 1,
                       echo(key) + " is given on line " + std::to_string(it->second.origin.line) + " and again on line " +
                           std::to_string(number) + "; expected each key once (delete the line that is wrong)");
}

// Preamble: `# key: value` metadata and blank lines, up to the header. True with `line` at
// the header; false when the file ends first.
bool read_preamble(LineCursor& cursor, std::string_view& line, const std::string& file, MetadataSource& metadata) {
  while (cursor.next(line)) {
    if (blank(line)) continue;
    if (!comment(line)) return true;
    add_metadata_line(line, cursor.number(), file, metadata);
  }
  return false;
}

// Reads the data rows into the log's columns: the plain-row fast path where it applies, the
// general path (which also reports every defect) for the rest.
class RowReader {
 public:
  RowReader(ApparatusLog& log, const std::array<Column, kQuantities>& columns, std::size_t header_fields,
            std::size_t header_line, char delimiter, const std::string& file)
      : columns_(columns), header_fields_(header_fields), header_line_(header_line), delimiter_(delimiter),
        comma_(delimiter == ';'), file_(file),
        destination_{&log.time_s, &log.normal_disp_m, &log.normal_force_N, &log.tangential_disp_m,
                     &log.tangential_force_N, nullptr} {
    for (std::size_t q = 0; q < kQuantities; ++q)
      if (columns_[q].index != kNoColumn) needed_fields_ = std::max(needed_fields_, columns_[q].index + 1);
    slot_of_field_.assign(needed_fields_, -1);
    for (std::size_t q = 0; q < kQuantities; ++q)
      if (columns_[q].index != kNoColumn) slot_of_field_[columns_[q].index] = static_cast<int>(q);
    // Two quantities mapped onto one field fill only the one slot_of_field names.
    for (int s : slot_of_field_)
      if (s >= 0) filled_[static_cast<std::size_t>(s)] = true;
    has_phase_ = columns_[slot(LogQuantity::phase)].index != kNoColumn;
  }

  std::vector<PhaseKind>& phases() { return row_phases_; }

  void read(LineCursor& cursor) {
    reserve(cursor);
    // Rows with a phase column always take the general path (the phase is text).
    const bool plain_rows_possible = !has_phase_ && needed_fields_ > 0;
    std::string_view line;
    while (true) {
      if (plain_rows_possible && !cursor.at_end() && plain_row(cursor)) continue;
      if (!cursor.next(line)) break;
      if (line.empty() || blank(line) || comment(line)) continue;
      general_row(line, cursor.number());
    }
  }

 private:
  // Room for the rows; bounded by what the bytes can hold (a row is at least one byte and a
  // line end per needed field), so a file of blank lines does not reserve 40 bytes per byte.
  void reserve(const LineCursor& cursor) {
    const std::size_t lines = count_newlines(cursor.position(), cursor.remaining_bytes()) + 1;
    const std::size_t rows = std::min(lines, cursor.remaining_bytes() / (2 * std::max<std::size_t>(needed_fields_, 1)) + 1);
    for (std::size_t q = 0; q < 5; ++q)
      if (filled_[q]) destination_[q]->reserve(rows);
    if (has_phase_) row_phases_.reserve(rows);
  }

  bool plain_row(LineCursor& cursor) {
    double values[kQuantities];
    const char* next = nullptr;
    if (!parse_plain_row(cursor.position(), cursor.end(), delimiter_, comma_, needed_fields_, header_fields_,
                         slot_of_field_.data(), values, &next))
      return false;
    for (std::size_t q = 0; q < 5; ++q) {
      if (!filled_[q]) continue;
      values[q] *= columns_[q].to_si;
      if (q == slot(LogQuantity::time) && values[q] < previous_time_) return false;  // the general path reports it
    }
    for (std::size_t q = 0; q < 5; ++q)
      if (filled_[q]) destination_[q]->push_back(values[q]);
    if (filled_[slot(LogQuantity::time)]) {
      previous_time_ = values[slot(LogQuantity::time)];
      previous_time_line_ = cursor.number() + 1;
    }
    cursor.consume_line(next);
    return true;
  }

  void general_row(std::string_view line, std::size_t number) {
    const char* const line_end = line.data() + line.size();
    const char* p = line.data();
    bool used_up = false;  // the last field read ended at the line end
    for (std::size_t field = 0; field < needed_fields_; ++field) {
      if (used_up) {
        const std::size_t q = static_cast<std::size_t>(slot_of_field_[needed_fields_ - 1]);
        throw LogReadError(file_, number, line.size() + 1,
                           "row has " + std::to_string(field) + " fields; expected at least " +
                               std::to_string(needed_fields_) + " (up to column '" + columns_[q].header + "')");
      }
      const char* end = static_cast<const char*>(std::memchr(p, delimiter_, static_cast<std::size_t>(line_end - p)));
      used_up = end == nullptr;
      if (used_up) end = line_end;
      if (slot_of_field_[field] >= 0) field_value(slot_of_field_[field], p, end, line.data(), number);
      if (!used_up) p = end + 1;
    }
    if (!used_up) refuse_extra_field(line, p, number);
  }

  void refuse_extra_field(std::string_view line, const char* p, std::size_t number) const {
    const ExtraField extra = first_extra_field(p, line.data() + line.size(), delimiter_, header_fields_ - needed_fields_);
    if (!extra.text) return;
    const std::size_t ordinal = needed_fields_ + extra.index + 1;
    throw LogReadError(file_, number, static_cast<std::size_t>(extra.text - line.data()) + 1,
                       "field " + std::to_string(ordinal) + " '" + echo(std::string_view(extra.text, extra.length)) +
                           "' is beyond the " + std::to_string(header_fields_) + " columns of the header on line " +
                           std::to_string(header_line_) + "; expected at most " + std::to_string(header_fields_) +
                           " fields per row" +
                           (delimiter_ == ',' ? " (a decimal comma in a comma-separated row splits a number in two)"
                                              : ""));
  }

  void field_value(int target, const char* first, const char* last, const char* line_begin, std::size_t number) {
    while (first < last && (*first == ' ' || *first == '\t' || *first == '"')) ++first;
    while (last > first && (last[-1] == ' ' || last[-1] == '\t' || last[-1] == '"')) --last;
    const std::size_t column = static_cast<std::size_t>(first - line_begin) + 1;
    const std::string_view text(first, static_cast<std::size_t>(last - first));
    if (target == static_cast<int>(slot(LogQuantity::phase))) {
      const auto kind = phase_from_text(text);
      if (!kind)
        throw LogReadError(file_, number, column,
                           "phase '" + echo(text) + "' is not known; expected approach, load, hold, unload or shear");
      row_phases_.push_back(*kind);
      return;
    }
    const Column& c = columns_[static_cast<std::size_t>(target)];
    const double value = number_value(text, c, number, column) * c.to_si;
    if (target == static_cast<int>(slot(LogQuantity::time))) {
      if (value < previous_time_)
        throw LogReadError(file_, number, column,
                           "time " + echo(text) + " is earlier than the time on line " +
                               std::to_string(previous_time_line_) + "; expected time that never runs backwards");
      previous_time_ = value;
      previous_time_line_ = number;
    }
    destination_[static_cast<std::size_t>(target)]->push_back(value);
  }

  double number_value(std::string_view text, const Column& c, std::size_t number, std::size_t column) const {
    if (text.empty())
      throw LogReadError(file_, number, column, "field of column '" + c.header + "' is empty; expected a number");
    const char* first = text.data();
    const char* last = first + text.size();
    const char* number_begin = (*first == '+' && last - first > 1) ? first + 1 : first;
    double value = 0.0;
    if (parse_plain_decimal(number_begin, last, comma_, value)) return value;
    const fast_float::parse_options dot_options(fast_float::chars_format::general, '.');
    const fast_float::parse_options comma_options(fast_float::chars_format::general, ',');
    auto result = fast_float::from_chars_advanced(number_begin, last, value, dot_options);
    if (comma_ && result.ec == std::errc() && result.ptr != last && *result.ptr == ',')
      result = fast_float::from_chars_advanced(number_begin, last, value, comma_options);
    const std::string quoted = "field '" + echo(text) + "' of column '" + c.header + "'";
    if (result.ec != std::errc() || result.ptr != last) {
      // fast_float reports overflow as an error with the whole field consumed.
      if (result.ptr == last && result.ec == std::errc::result_out_of_range)
        throw LogReadError(file_, number, column, quoted + " is out of range; expected a finite number");
      throw LogReadError(file_, number, column,
                         quoted + " is not a number; expected a number such as 0.052" + (comma_ ? " or 0,052" : ""));
    }
    if (!std::isfinite(value))
      throw LogReadError(file_, number, column,
                         quoted + " is " + (std::isnan(value) ? "NaN" : "infinite") + "; expected a finite number");
    return value;
  }

  const std::array<Column, kQuantities>& columns_;
  std::size_t header_fields_;
  std::size_t header_line_;
  char delimiter_;
  bool comma_;  // a decimal comma is allowed (semicolon delimiter only)
  const std::string& file_;
  std::array<std::vector<double>*, kQuantities> destination_;
  std::size_t needed_fields_ = 0;
  std::vector<int> slot_of_field_;
  std::array<bool, kQuantities> filled_{};
  bool has_phase_ = false;
  std::vector<PhaseKind> row_phases_;
  double previous_time_ = -std::numeric_limits<double>::infinity();
  std::size_t previous_time_line_ = 0;
};

bool has_tangential_arm(const std::array<Column, kQuantities>& columns) {
  return columns[slot(LogQuantity::tangential_disp)].index != kNoColumn;  // the header has both or neither
}

// A declared tangential or combined test needs the tangential columns: zeros would be fitted.
void require_tangential_arm(const ApparatusLog& log, const std::array<Column, kQuantities>& columns,
                            bool test_given, const std::vector<FieldRef>& header_fields) {
  if (!test_given || log.test == TestKind::normal || has_tangential_arm(columns)) return;
  const MetadataOrigin& origin = log.metadata_origin.at("test");
  const std::string where = origin.line ? "line " + std::to_string(origin.line) + " of " + origin.file
                            : origin.file == log.source_path ? std::string("the command line") : origin.file;
  throw LogReadError(log.source_path, log.header_line, 1,
                     "header '" + header_summary(header_fields) +
                         "' has no tangential_disp or tangential_force column but the test is " + to_string(log.test) +
                         " (" + where + "); expected both, e.g. tangential_disp_um,tangential_force_N, or map them " +
                         "with --column tangential_disp=NAME:UNIT --column tangential_force=NAME:UNIT");
}

// In a normal test the tangential arm may have no columns: it did not move. Its columns are
// then zeros (the log's five columns have one length), and a warning says so: the reader
// never fills a column unsaid.
void fill_absent_tangential_arm(ApparatusLog& log, const std::array<Column, kQuantities>& columns) {
  if (has_tangential_arm(columns)) return;
  const std::string& file = log.source_path;
  log.tangential_disp_m.assign(log.rows(), 0.0);
  log.tangential_force_N.assign(log.rows(), 0.0);
  log.warnings.push_back(located(file, log.header_line, 1,
                                 "no tangential columns: the tangential arm is taken as still (zero displacement "
                                 "and force), as in a normal test"));
}

// Phases from the column or from arm motion, and the test kind when no source gave one.
void finish_phases(ApparatusLog& log, const std::vector<PhaseKind>& row_phases, bool has_phase_column,
                   const ReadOptions& options, bool test_given) {
  if (has_phase_column) {
    log.phases = phases_from_rows(log, row_phases);
    log.phases_from_column = true;
  } else if (options.infer_phases) {
    // What the segmentation assumed (a reversed sign, a restarting clock, no approach) is
    // said like the reader's own assumptions, at the header line.
    SegmentationReport report = segment_phases_with_report(log);
    log.phases = std::move(report.phases);
    for (const std::string& w : report.warnings)
      log.warnings.push_back(located(log.source_path, log.header_line, 1, "phases: " + w));
  }
  if (test_given) return;
  // No `test` anywhere: judge it from what the arms did.
  bool shear = false, load = false;
  for (const Phase& p : log.phases) {
    shear |= p.kind == PhaseKind::shear;
    load |= p.kind == PhaseKind::load;
  }
  log.test = shear && load ? TestKind::combined : shear ? TestKind::tangential : TestKind::normal;
}

ApparatusLog parse_log(std::string_view raw, const std::string& file, const ReadOptions& options,
                       const MetadataSource& sidecar) {
  std::string converted;
  LineCursor cursor(decode(raw, options, file, converted));
  skip_raw_lines(cursor, options.skip_lines, file);
  MetadataSource file_metadata;
  std::string_view line;
  if (!read_preamble(cursor, line, file, file_metadata))
    throw LogReadError(file, cursor.number() + 1, 1, "file ends before a column header; expected a header row such as "
                                                     "time_s,normal_disp_um,normal_force_N,tangential_disp_um,tangential_force_N");
  ApparatusLog log;
  log.source_path = file;
  log.header_line = cursor.number();
  const char delimiter = detect_delimiter(line);
  const std::vector<FieldRef> header_fields = split_fields(line, delimiter);
  const auto columns = HeaderMapper(header_fields, options, file, log.header_line, line, log.warnings).map();

  bool test_given = false;
  apply_metadata(merge_metadata(file_metadata, sidecar, command_line_source(options.metadata, file)), log, test_given);
  require_tangential_arm(log, columns, test_given, header_fields);

  RowReader rows(log, columns, header_fields.size(), log.header_line, delimiter, file);
  rows.read(cursor);
  if (log.rows() == 0)
    throw LogReadError(file, cursor.number() + 1, 1, "no data rows after the header on line " +
                                                         std::to_string(log.header_line) + "; expected at least one row");
  fill_absent_tangential_arm(log, columns);
  finish_phases(log, rows.phases(), columns[slot(LogQuantity::phase)].index != kNoColumn, options, test_given);
  return log;
}

// The file's bytes, refused early: a directory or device, binary or UTF-16 content (seen in
// the first kHeadBytes, before the rest is read), or more than kMaxLogBytes.
std::string read_log_bytes(const std::filesystem::path& path) {
  const std::string name = path.string();
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (status.type() == std::filesystem::file_type::not_found)
    throw LogReadError(name, 0, 0, "does not exist; expected the path of an apparatus log file");
  if (std::filesystem::is_directory(status))
    throw LogReadError(name, 0, 0, "is a directory, not a log file; expected the path of an apparatus log file");
  if (!std::filesystem::is_regular_file(status))
    throw LogReadError(name, 0, 0, "is not a regular file (a device, pipe or socket); expected an apparatus log file");
  std::ifstream in(path, std::ios::binary);
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (!in || ec) throw LogReadError(name, 0, 0, "cannot open the file; expected a readable apparatus log");
  std::string bytes(static_cast<std::size_t>(std::min<std::uintmax_t>(size, kHeadBytes)), '\0');
  if (!in.read(bytes.data(), static_cast<std::streamsize>(bytes.size())))
    throw LogReadError(name, 0, 0, "reading the file failed; expected a readable apparatus log");
  check_text_head(bytes, name);
  if (size > kMaxLogBytes)
    throw LogReadError(name, 0, 0, "is " + std::to_string(size >> 20) + " MiB; expected a log of at most " +
                                       std::to_string(kMaxLogBytes >> 20) +
                                       " MiB (the reader holds the whole file in memory)");
  const std::size_t head = bytes.size();
  bytes.resize(static_cast<std::size_t>(size));
  if (!in.read(bytes.data() + head, static_cast<std::streamsize>(size - head)))
    throw LogReadError(name, 0, 0, "reading the file failed; expected a readable apparatus log");
  return bytes;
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
  const std::string bytes = read_log_bytes(path);
  MetadataSource sidecar;
  if (options.read_sidecar)
    if (const auto sidecar_path = find_sidecar(path)) sidecar = read_sidecar_entries(*sidecar_path);
  ApparatusLog log = parse_log(bytes, path.string(), options, sidecar);
  log.source_sha256 = sha256_hex(bytes);
  return log;
}

}  // namespace graincal
