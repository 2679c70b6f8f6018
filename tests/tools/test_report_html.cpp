// The static report: escaping, only relative links to files that exist inside DIR; and the
// page as a browser renders it (headless Chromium: its own HTML parser is the reference for
// the escaping, and the screenshot, decoded here, shows the image really drawn).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>

#include "tests/test_data.hpp"
#include "tests/tools/chromium.hpp"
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

namespace {
std::size_t occurrences(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + what.size())) ++n;
  return n;
}
}  // namespace

// The DOM Chromium builds from the page: the sections, the table and the figure are
// elements, the escaped markup is text (no <b> element), no script. The screenshot: the
// report's 320 x 200 image of one known colour is drawn at its size, once; a blank page
// rendered the same way has no such pixel and nothing but white (the check can fail).
TEST(ReportHtml, ChromiumRendersTheSectionsTheTableAndTheImage) {
  GRAINCAL_REQUIRE_PEER("chromium");
  const fs::path d = fresh_dir("chromium");
  const std::array<int, 3> colour = {192, 48, 48};
  ASSERT_TRUE(graincal::test::write_solid_png(d / "plots/a.png", 320, 200, colour));
  std::ofstream(d / "plots/a.json") << "{\"x\": [1, 2]}";
  std::ofstream(d / "t.json") << "{}";
  Section s1;
  s1.title = "G_max < target & more";
  s1.paragraphs = {"a <b>not bold</b> word"};
  s1.tables = {{"Per pressure", {"p' (kPa)", "G (MPa)"}, {{"100", "1 < 2"}, {"300", "3"}}, "t.json"}};
  Section s2;
  s2.title = "Plots";
  s2.figures = {{"plots/a.png", "plots/a.json", "the red block"}};
  write_report(d, "Report & title", {s1, s2});

  const std::string dom = graincal::test::chromium_dom(d / "index.html");
  ASSERT_NE(dom.find("</html>"), std::string::npos) << "no DOM from chromium:\n" << dom.substr(0, 2000);
  EXPECT_NE(dom.find("<title>Report &amp; title</title>"), std::string::npos) << dom;
  EXPECT_EQ(occurrences(dom, "<h2"), 2u) << dom;
  EXPECT_NE(dom.find(">G_max &lt; target &amp; more</h2>"), std::string::npos) << dom;
  EXPECT_NE(dom.find(">Plots</h2>"), std::string::npos) << dom;
  EXPECT_EQ(dom.find("<b>"), std::string::npos) << "escaped markup became an element";
  EXPECT_NE(dom.find("a &lt;b&gt;not bold&lt;/b&gt; word"), std::string::npos) << dom;
  EXPECT_EQ(occurrences(dom, "<table"), 1u);
  EXPECT_EQ(occurrences(dom, "<tr"), 3u);  // header and two rows
  EXPECT_NE(dom.find("<td>1 &lt; 2</td>"), std::string::npos) << dom;
  EXPECT_EQ(occurrences(dom, "<img"), 1u);
  EXPECT_NE(dom.find("src=\"plots/a.png\""), std::string::npos) << dom;
  EXPECT_EQ(dom.find("<script"), std::string::npos);

  const fs::path shot = d / "shot.png";
  ASSERT_TRUE(graincal::test::chromium_screenshot(d / "index.html", shot, 1200, 1600));
  std::string why;
  const auto img = graincal::test::read_png(shot, &why);
  ASSERT_TRUE(img) << why;
  EXPECT_EQ(img->width, 1200);
  EXPECT_EQ(img->height, 1600);
  const std::size_t red = graincal::test::count_colour(*img, colour);
  EXPECT_GE(red, std::size_t(0.95 * 320 * 200)) << "the image is not drawn (at its size)";
  EXPECT_LE(red, std::size_t(1.02 * 320 * 200)) << "the image is drawn larger or twice";
  EXPECT_GT(graincal::test::count_not_white(*img), red + 2000) << "no text drawn besides the image";

  std::ofstream(d / "blank.html") << "<!DOCTYPE html><html><head><meta charset=\"utf-8\"></head><body></body></html>\n";
  ASSERT_TRUE(graincal::test::chromium_screenshot(d / "blank.html", d / "blank.png", 1200, 1600));
  const auto blank = graincal::test::read_png(d / "blank.png", &why);
  ASSERT_TRUE(blank) << why;
  EXPECT_EQ(graincal::test::count_colour(*blank, colour), 0u);
  EXPECT_EQ(graincal::test::count_not_white(*blank), 0u);
}
