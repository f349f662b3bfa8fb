// sylva report: the HTML is well-formed (every element closed in order, checked by a small tag
// checker), self-contained (no script, no external resource), and shows every tree: one map
// circle and one table row per tree id, coloured by state; with truth, the DBH scatter.
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <vector>

#include "drivers/export/exporters.hpp"
#include "rt/pipeline/report.hpp"
#include "tests/export/export_fixture.hpp"

namespace sylva {
namespace {

using exports::test::sample_marteloscope;
using exports::test::ScratchDir;

/// Checks that tags nest: returns "" when well-formed, else what broke.
std::string check_tags(const std::string& html) {
  static const std::set<std::string> kVoid = {"meta", "br", "img", "input", "link", "hr"};
  std::vector<std::string> stack;
  std::size_t i = 0;
  while ((i = html.find('<', i)) != std::string::npos) {
    const std::size_t end = html.find('>', i);
    if (end == std::string::npos) return "unterminated tag at " + std::to_string(i);
    std::string tag = html.substr(i + 1, end - i - 1);
    i = end + 1;
    if (tag.empty() || tag[0] == '!') continue;  // doctype
    const bool closing = tag[0] == '/';
    const bool self_closing = tag.back() == '/';
    std::string name = tag.substr(closing ? 1 : 0);
    name = name.substr(0, name.find_first_of(" \t\n/"));
    if (self_closing || kVoid.count(name) > 0) continue;
    if (!closing) {
      stack.push_back(name);
    } else {
      if (stack.empty() || stack.back() != name)
        return "</" + name + "> closes <" + (stack.empty() ? "nothing" : stack.back()) + ">";
      stack.pop_back();
    }
  }
  if (!stack.empty()) return "<" + stack.back() + "> never closed";
  return "";
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t i = text.find(what); i != std::string::npos; i = text.find(what, i + 1)) ++n;
  return n;
}

void write_result_folder(const std::string& dir) {
  const exports::Marteloscope m = sample_marteloscope();
  EXPECT_TRUE(exports::write_trees_csv(dir + "/trees.csv", m));
  EXPECT_TRUE(exports::write_stem_curve_csv(dir + "/stem_curve.csv", m));
  EXPECT_TRUE(exports::write_terrain_csv(dir + "/terrain.csv", m));
  EXPECT_TRUE(exports::write_trajectory_csv(dir + "/trajectory.csv", m));
}

TEST(Report, WellFormedSelfContainedAndShowsEveryTree) {
  const ScratchDir scratch("report");
  const std::string& dir = scratch.path();
  write_result_folder(dir);
  ASSERT_TRUE(write_html_report(dir, {}));
  std::ifstream in(dir + "/report.html");
  std::stringstream s;
  s << in.rdbuf();
  const std::string html = s.str();
  EXPECT_EQ(check_tags(html), "");
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("http://", html.find("<body")), html.find("http://www.w3.org/2000/svg"));
  for (int id : {3, 7, 11}) {
    EXPECT_EQ(count(html, "id=\"tree-" + std::to_string(id) + "\""), 1u) << id;
    EXPECT_EQ(count(html, "id=\"row-" + std::to_string(id) + "\""), 1u) << id;
  }
  EXPECT_EQ(count(html, "class=\"tree reconstructed\""), 2u);
  EXPECT_EQ(count(html, "class=\"tree waiting\""), 1u);
  EXPECT_EQ(count(html, "<svg id=\"map\""), 1u);
  EXPECT_EQ(count(html, "<svg id=\"dbh-histogram\""), 1u);
  EXPECT_EQ(count(html, "<svg id=\"height-histogram\""), 1u);
  EXPECT_EQ(count(html, "<polyline id=\"trajectory\""), 1u);
  EXPECT_GT(count(html, "<rect x="), 10u);                 // terrain shading
  EXPECT_EQ(html.find("dbh-scatter"), std::string::npos);  // no truth given
  // Tree 3: DBH 23 cm, height 23 m, in its table row.
  const std::size_t row = html.find("id=\"row-3\"");
  ASSERT_NE(row, std::string::npos);
  const std::string row_text = html.substr(row, html.find("</tr>", row) - row);
  EXPECT_NE(row_text.find("<td>23.0</td><td>23.0</td>"), std::string::npos) << row_text;
}

TEST(Report, WithTruthDrawsTheScatter) {
  const ScratchDir scratch("report_truth");
  const std::string& dir = scratch.path();
  write_result_folder(dir);
  const std::string truth = dir + "/truth";
  std::filesystem::create_directories(truth);
  {
    std::ofstream t(truth + "/trees.csv");
    t << "tree_id,species,x_m,y_m,dbh_m,height_m\n"
      << "1,pine,6.1,4.0,0.25,22\n2,pine,14.0,8.1,0.26,24\n3,spruce,22.0,12.0,0.3,20\n"
      << "4,spruce,40.0,40.0,0.3,20\n";
  }
  ReportOptions options;
  options.truth_dir = truth;
  auto html = render_html_report(dir, options);
  ASSERT_TRUE(html) << html.error().describe();
  EXPECT_EQ(check_tags(*html), "");
  EXPECT_EQ(count(*html, "<svg id=\"dbh-scatter\""), 1u);
  EXPECT_EQ(count(*html, "class=\"pair\""), 2u);  // trees 3 and 7 have a DBH and a match
}

TEST(Report, MissingTreesCsvIsAClearError) {
  const ScratchDir scratch("report_empty");
  const std::string& dir = scratch.path();
  const Status s = write_html_report(dir, {});
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("trees.csv"), std::string::npos) << s.error().message;
}

TEST(TagChecker, CatchesMisnesting) {
  EXPECT_EQ(check_tags("<p><b>x</b></p>"), "");
  EXPECT_NE(check_tags("<p><b>x</p></b>"), "");
  EXPECT_NE(check_tags("<table><tr><td>x</td></table>"), "");
}

}  // namespace
}  // namespace sylva
