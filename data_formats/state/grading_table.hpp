#pragma once
// A grain-size distribution table as a sieve analysis gives it: sizes (mm) and the
// percent by mass passing each size. Plain text, one "size_mm percent_passing" pair per
// line (comma, semicolon, tab or spaces), '#' comments, an optional header line.
// Sizes strictly increasing; percent passing non-decreasing from 0 at the smallest
// size to 100 at the largest. No physics: dem_core/prepare samples diameters from it.
#include <string>
#include <vector>

namespace graincal::formats {

struct GradingTable {
  std::vector<double> size_m;           // sieve sizes in metres, increasing
  std::vector<double> percent_passing;  // 0 … 100, non-decreasing
  std::string source;                   // file it came from ("" when built in code)
};

GradingTable read_grading_table(const std::string& path);
GradingTable parse_grading_table(const std::string& text, const std::string& source_name);
// Throws std::invalid_argument saying which row breaks which rule.
void validate_grading_table(const GradingTable& table);

}  // namespace graincal::formats
