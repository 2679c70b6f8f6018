#include "tools/report/html_report.hpp"

#include <fstream>
#include <regex>
#include <sstream>
#include <stdexcept>

namespace graincal::report {

std::string escape_html(const std::string& t) {
  std::string o;
  o.reserve(t.size());
  for (char c : t) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

std::string render_html(const std::string& title, const std::vector<Section>& sections) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>" << escape_html(title)
    << "</title>\n<style>\nbody{font-family:sans-serif;max-width:1100px;margin:1em auto;padding:0 1em;color:#222}\n"
       "h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}\n"
       "table{border-collapse:collapse;margin:.6em 0}td,th{border:1px solid #bbb;padding:.2em .5em;"
       "text-align:right;font-size:.9em}th{background:#eee}td:first-child{text-align:left}\n"
       "figure{margin:.8em 0}img{max-width:100%;border:1px solid #ddd}figcaption{font-size:.9em;color:#444}\n"
       "nav a{margin-right:1em}.data{font-size:.85em}\n</style></head>\n<body>\n<h1>"
    << escape_html(title) << "</h1>\n<nav>";
  for (std::size_t s = 0; s < sections.size(); ++s)
    h << "<a href=\"#s" << s << "\">" << escape_html(sections[s].title) << "</a>";
  h << "</nav>\n";
  for (std::size_t s = 0; s < sections.size(); ++s) {
    const auto& sec = sections[s];
    h << "<h2 id=\"s" << s << "\">" << escape_html(sec.title) << "</h2>\n";
    for (const auto& p : sec.paragraphs) h << "<p>" << escape_html(p) << "</p>\n";
    for (const auto& t : sec.tables) {
      if (!t.title.empty()) h << "<h3>" << escape_html(t.title) << "</h3>\n";
      h << "<table><tr>";
      for (const auto& c : t.header) h << "<th>" << escape_html(c) << "</th>";
      h << "</tr>\n";
      for (const auto& r : t.rows) {
        h << "<tr>";
        for (const auto& c : r) h << "<td>" << escape_html(c) << "</td>";
        h << "</tr>\n";
      }
      h << "</table>\n";
      if (!t.json.empty())
        h << "<p class=\"data\">numbers: <a href=\"" << escape_html(t.json) << "\">" << escape_html(t.json) << "</a></p>\n";
    }
    for (const auto& f : sec.figures) {
      h << "<figure><img src=\"" << escape_html(f.png) << "\" alt=\"" << escape_html(f.caption) << "\"><figcaption>"
        << escape_html(f.caption);
      if (!f.json.empty()) h << " — numbers: <a href=\"" << escape_html(f.json) << "\">" << escape_html(f.json) << "</a>";
      h << "</figcaption></figure>\n";
    }
  }
  h << "</body></html>\n";
  return h.str();
}

std::vector<std::string> referenced_files(const std::string& html) {
  std::vector<std::string> out;
  const std::regex ref(R"((?:src|href)=\"([^\"]*)\")");
  for (auto it = std::sregex_iterator(html.begin(), html.end(), ref); it != std::sregex_iterator(); ++it) {
    std::string v = (*it)[1].str();
    if (!v.empty() && v[0] == '#') continue;  // in-page anchor
    // undo the escaping of & (built afresh: GCC 12 warns falsely on string::replace here)
    std::string plain;
    for (std::size_t k = 0; k < v.size(); ++k) {
      plain += v[k];
      if (v.compare(k, 5, "&amp;") == 0) k += 4;
    }
    out.push_back(plain);
  }
  return out;
}

void write_report(const std::filesystem::path& dir, const std::string& title, const std::vector<Section>& sections) {
  const std::string html = render_html(title, sections);
  for (const auto& f : referenced_files(html)) {
    const std::filesystem::path p(f);
    if (p.is_absolute() || f.find(':') != std::string::npos || f.find("..") != std::string::npos)
      throw std::runtime_error("report: " + f + " is not a file inside the report folder");
    if (!std::filesystem::is_regular_file(dir / p))
      throw std::runtime_error("report: " + (dir / p).string() + " is referenced but does not exist");
  }
  std::ofstream out(dir / "index.html", std::ios::binary);
  out << html;
  if (!out) throw std::runtime_error("report: cannot write " + (dir / "index.html").string());
}

}  // namespace graincal::report
