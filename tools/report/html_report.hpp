#pragma once
// A static HTML report (no script, no network: every image and data file is a relative
// link to a file in the report's own folder). Sections hold prose, figures (PNG with the
// JSON of their numbers beside them) and tables (each also as JSON).
#include <filesystem>
#include <string>
#include <vector>

namespace graincal::report {

struct Figure {
  std::string png;   // file name relative to the report folder
  std::string json;  // the numbers behind it, relative to the report folder
  std::string caption;
};

struct Table {
  std::string title;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::string json;  // relative; "" when the numbers are in another file already linked
};

struct Section {
  std::string title;
  std::vector<std::string> paragraphs;  // plain text, escaped when written
  std::vector<Figure> figures;
  std::vector<Table> tables;
};

std::string escape_html(const std::string& text);
std::string render_html(const std::string& title, const std::vector<Section>& sections);
// Every src= / href= target in the HTML, in order (for the checks).
std::vector<std::string> referenced_files(const std::string& html);
// Writes dir/index.html. Throws std::runtime_error naming the first referenced file that is
// absolute, leaves the folder, has a scheme (http:, file:, ...) or does not exist.
void write_report(const std::filesystem::path& dir, const std::string& title, const std::vector<Section>& sections);

}  // namespace graincal::report
