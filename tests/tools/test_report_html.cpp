// The static report: escaping, only relative links to files that exist inside DIR.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "tools/report/html_report.cpp"  // tools/ is not a library: compiled in here

using namespace graincal::report;
namespace fs = std::filesystem;

namespace {
fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("graincal_report_test_" + name);
  fs::remove_all(d);
  fs::create_directories(d / "plots");
  return d;
}
}  // namespace

TEST(ReportHtml, EscapesTextAndListsEveryLink) {
  Section s;
  s.title = "G_max < target & more";
  s.paragraphs = {"a \"quoted\" <b>word</b>"};
  s.figures = {{"plots/a.png", "plots/a.json", "cap"}};
  s.tables = {{"t", {"h"}, {{"1 < 2"}}, "pipeline.json"}};
  const std::string html = render_html("T", {s});
  EXPECT_NE(html.find("G_max &lt; target &amp; more"), std::string::npos);
  EXPECT_EQ(html.find("<b>word</b>"), std::string::npos);
  const auto refs = referenced_files(html);
  EXPECT_EQ(refs, (std::vector<std::string>{"pipeline.json", "plots/a.png", "plots/a.json"}));
  EXPECT_EQ(html.find("http"), std::string::npos);  // no network use
  EXPECT_EQ(html.find("<script"), std::string::npos);
}

TEST(ReportHtml, WritesOnlyWhenEveryReferencedFileExists) {
  const fs::path d = fresh_dir("exists");
  Section s;
  s.title = "x";
  s.figures = {{"plots/a.png", "plots/a.json", "cap"}};
  EXPECT_THROW(write_report(d, "T", {s}), std::runtime_error);
  EXPECT_FALSE(fs::exists(d / "index.html"));
  std::ofstream(d / "plots/a.png") << "png";
  std::ofstream(d / "plots/a.json") << "{}";
  write_report(d, "T", {s});
  EXPECT_TRUE(fs::exists(d / "index.html"));
}

TEST(ReportHtml, RefusesLinksOutsideTheFolder) {
  const fs::path d = fresh_dir("outside");
  std::ofstream(d / "x.json") << "{}";
  for (const std::string bad : {"/etc/hostname", "../x.json", "http://example.org/a.png", "file:///tmp/a.png"}) {
    Section s;
    s.title = "x";
    s.figures = {{"x.json", bad, "cap"}};
    EXPECT_THROW(write_report(d, "T", {s}), std::runtime_error) << bad;
  }
}
