// The check job's writers on a result made by hand: report.html is real HTML (no Markdown marks,
// balanced tags), report.md is Markdown; the true layout; when the thesis's figures apply.
#include "ess/check_job/check_report.hpp"
#include "ess/check_job/document.hpp"
#include "ess/world/factory_layout.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <regex>
#include <sstream>

namespace ck = ess::checkjob;

namespace {

ess::check::ObjectResult object(const std::string& name, double dx, double dy) {
  ess::check::ObjectResult o;
  o.name = name;
  o.template_name = "tpl_" + name;
  o.status = ess::check::ObjectStatus::Ok;
  o.dx_m = dx;
  o.dy_m = dy;
  o.fitness = 0.9;
  o.seen_fraction = 0.5;
  return o;
}

// Two objects (one shifted), one with not enough data (named with characters HTML must escape), with
// truth, a series and the 'nine' thesis figures.
ck::CheckJobResult handMadeResult() {
  ck::CheckJobResult r;
  r.prior_dir = "datasets/worlds/factory";
  r.run_dir = "/tmp/run <1>";
  r.scans = 25;
  r.objects = {object("lifter_1", 0.12, -0.01), object("kuka_1", 0.001, 0.0), object("a<b>&c", 0, 0)};
  r.objects[2].status = ess::check::ObjectStatus::NotEnoughData;
  r.objects[2].reason = "seen 1 % < 4 %";
  r.not_enough_data = 1;
  r.shifted_at_report_threshold = 1;
  r.have_truth = true;
  r.truth.csv_path = "/tmp/truth/ground_truth.csv";
  r.truth.offsets = {{"lifter_1", {0.12, -0.01, 0, 0, true}}, {"kuka_1", {0, 0, 0, 0, false}}, {"a<b>&c", {0, 0, 0, 0, false}}};
  r.density.per_object.resize(3);
  r.density.per_object[0].median_m = 0.004;
  r.density_model = ck::DensityModel::Truth;
  for (double b : r.params.check.borders_m) {
    r.classification.emplace_back();
    for (double t : r.params.check.thresholds_m) r.classification.back().push_back(ess::check::classify(r.objects, r.truth.offsets, t, b));
  }
  r.report_border_index = 1;
  r.xy_errors = ess::check::xyErrors(r.objects, r.truth.offsets);
  r.series = {{10, 0.002, 0.003, 0.01, 1, {}}, {25, 0.001, 0.002, 0.004, 1, {}}};
  r.thesis = ck::ThesisReference::Nine;
  return r;
}

int count(const std::string& s, const std::string& what) {
  int n = 0;
  for (auto p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

std::string html() {
  return ck::doc::toHtml(ck::reportDocument(handMadeResult()), [](const std::string&) { return std::string("\x89PNG"); });
}

}  // namespace

TEST(CheckReport, HtmlHasNoMarkdownMarks) {
  const std::string h = html();
  EXPECT_EQ(h.find("**"), std::string::npos);
  EXPECT_EQ(h.find('`'), std::string::npos);
  EXPECT_EQ(h.find("|---"), std::string::npos);
  EXPECT_EQ(h.find("---:"), std::string::npos);
  EXPECT_EQ(h.find("!["), std::string::npos);
  EXPECT_EQ(h.find("\n#"), std::string::npos);
}

TEST(CheckReport, HtmlIsWellFormedWithCodeStrongTablesAndPictures) {
  const std::string h = html();
  EXPECT_EQ(h.rfind("<!DOCTYPE html>", 0), 0u);
  for (const char* tag : {"html", "head", "body", "table", "thead", "tbody", "tr", "th", "td", "code", "strong", "p", "h2",
                          "h3", "figure", "figcaption"}) {
    const int open = count(h, "<" + std::string(tag) + ">") + count(h, "<" + std::string(tag) + " ");
    EXPECT_EQ(open, count(h, "</" + std::string(tag) + ">")) << tag;
  }
  EXPECT_GE(count(h, "<table>"), 4);                          // shifted, not enough data, 2 matrices (+ thesis, series)
  EXPECT_NE(h.find("<code>datasets/worlds/factory</code>"), std::string::npos);
  EXPECT_NE(h.find("<strong>this run, 25 SPs</strong>"), std::string::npos);
  EXPECT_NE(h.find("<td>a&lt;b&gt;&amp;c</td>"), std::string::npos) << "object names are escaped";
  EXPECT_NE(h.find("/tmp/run &lt;1&gt;"), std::string::npos);
  EXPECT_EQ(count(h, "<img "), 4);                            // 3 pictures + percentiles
  EXPECT_NE(h.find("src=\"data:image/png;base64,iVBORw==\""), std::string::npos);
  // Every <tr> sits in a table, every cell in a row: rows and cells are not interleaved.
  EXPECT_FALSE(std::regex_search(h, std::regex("</table>\\s*<t[rdh]")));
}

TEST(CheckReport, MarkdownKeepsItsMarksAndTheShiftedObjectFirst) {
  const std::string md = ck::doc::toMarkdown(ck::reportDocument(handMadeResult()));
  EXPECT_EQ(md.rfind("# Installation check\n", 0), 0u);
  EXPECT_NE(md.find("| lifter_1 | tpl_lifter_1 | +0.120 | -0.010 |"), std::string::npos) << md;
  EXPECT_NE(md.find("|---|---|---:|"), std::string::npos);
  EXPECT_NE(md.find("`datasets/worlds/factory`"), std::string::npos);
  EXPECT_NE(md.find("| **this run, 25 SPs** |"), std::string::npos);
  EXPECT_NE(md.find("![Density heat map"), std::string::npos);
  EXPECT_LT(md.find("## Shifted objects"), md.find("## Not enough data"));
  EXPECT_NE(md.find("Density model: **truth**"), std::string::npos);
}

TEST(CheckReport, SummaryNamesTheDensityModelAndTheShiftedObjectsDensity) {
  const auto s = ck::summaryJson(handMadeResult());
  EXPECT_EQ(s.at("check.density_model").get<std::string>(), "truth");
  EXPECT_EQ(s.at("check.density_shifted_objects").get<double>(), 1);
  EXPECT_DOUBLE_EQ(s.at("check.density_shifted_median_m").get<double>(), 0.004);
  EXPECT_EQ(s.at("check.density_shifted_undercovered").get<double>(), 0);
  auto field = handMadeResult();
  field.have_truth = false;
  field.density_model = ck::DensityModel::Prior;
  const auto f = ck::summaryJson(field);
  EXPECT_EQ(f.at("check.density_model").get<std::string>(), "prior");
  EXPECT_EQ(ess::jsonFind(f, "check.accuracy@0.02"), nullptr);
}

TEST(CheckReport, Base64) {
  EXPECT_EQ(ck::doc::base64(""), "");
  EXPECT_EQ(ck::doc::base64("f"), "Zg==");
  EXPECT_EQ(ck::doc::base64("fo"), "Zm8=");
  EXPECT_EQ(ck::doc::base64("foo"), "Zm9v");
  EXPECT_EQ(ck::doc::base64("foobar"), "Zm9vYmFy");
}

TEST(CheckInputs, TrueLayoutMovesObjectsByTheGroundTruth) {
  ess::world::Layout prior;
  prior.objects.resize(2);
  prior.objects[0].name = "a";
  prior.objects[0].xyz = {1, 2, 0};
  prior.objects[1].name = "b";
  ck::TruthInput t;
  t.offsets = {{"a", {0.3, -0.2, 0.0, 0.1, true}}};
  const auto moved = ck::trueLayout(prior, t);
  ASSERT_EQ(moved.objects.size(), 2u);
  EXPECT_TRUE(moved.objects[0].xyz.isApprox(Eigen::Vector3d(1.3, 1.8, 0)));
  EXPECT_DOUBLE_EQ(moved.objects[0].rpy.z(), 0.1);
  EXPECT_TRUE(moved.objects[1].xyz.isZero());  // no truth row: the prior pose
}

// Issue #11 item 7: a ground truth with missing rows (or only its header) gave accuracy 1.0 over
// 0 objects; now it is an error that says how many and which.
TEST(CheckInputs, GroundTruthMustNameEveryObjectOfThePriorAndNothingElse) {
  ess::world::Layout prior;
  prior.objects.resize(2);
  prior.objects[0].name = "a";
  prior.objects[1].name = "b";
  ck::TruthInput t;
  t.csv_path = "gt.csv";
  t.offsets = {{"a", {}}, {"b", {}}};
  EXPECT_NO_THROW(ck::requireTruthCoversPrior(prior, t));
  auto message = [&](const ck::TruthInput& x) {
    try {
      ck::requireTruthCoversPrior(prior, x);
    } catch (const ess::ParseError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  ck::TruthInput header_only;
  header_only.csv_path = "gt.csv";
  EXPECT_EQ(message(header_only), "gt.csv: 2 of the prior's 2 objects have no row ('a', 'b'): the accuracy would not be over the hall's objects");
  ck::TruthInput extra = t;
  extra.offsets["zz"] = {};
  EXPECT_NE(message(extra).find("1 rows name no object of the prior ('zz')"), std::string::npos);
}

TEST(CheckInputs, ThesisFiguresOnlyForTheBuiltInFactory) {
  const auto factory = ess::world::generateFactoryWorld().layout;
  ck::TruthInput nine;
  nine.preset = "nine";
  EXPECT_EQ(ck::thesisReference(factory, &nine), ck::ThesisReference::Nine);
  EXPECT_EQ(ck::thesisReference(factory, nullptr), ck::ThesisReference::None);
  ck::TruthInput medium;
  medium.preset = "medium";
  EXPECT_EQ(ck::thesisReference(factory, &medium), ck::ThesisReference::None);
  // Without disturb.json: 9 shifted rows are the 'nine' world.
  ck::TruthInput rows;
  for (std::size_t i = 0; i < factory.objects.size(); ++i) rows.offsets[factory.objects[i].name].shifted = i < 9;
  EXPECT_EQ(ck::thesisReference(factory, &rows), ck::ThesisReference::Nine);
  // Another layout (one object moved) is not the thesis's factory, whatever its directory is called.
  auto other = factory;
  other.objects[5].xyz.x() += 0.5;
  EXPECT_EQ(ck::thesisReference(other, &nine), ck::ThesisReference::None);
}

// Issue #11 item 13: names with a comma or a quote break no column of objects.csv (RFC 4180),
// and a '|' in a name splits no cell of the Markdown report.
TEST(CheckReport, CsvAndTableCellsQuoteNames) {
  auto r = handMadeResult();
  r.objects[0].name = "kuka, \"the big\" |one|";  // shifted: it heads the report's first table
  r.truth.offsets["kuka, \"the big\" |one|"] = r.truth.offsets["lifter_1"];
  const std::string csv = ck::objectsCsv(r);
  EXPECT_NE(csv.find("\n\"kuka, \"\"the big\"\" |one|\","), std::string::npos) << csv;
  std::istringstream in(csv);
  std::string header, line;
  std::getline(in, header);
  const auto columns = std::count(header.begin(), header.end(), ',');
  while (std::getline(in, line)) {
    // Commas outside quotes = the header's.
    long n = 0;
    bool q = false;
    for (char c : line) {
      if (c == '"') q = !q;
      else if (c == ',' && !q) ++n;
    }
    EXPECT_EQ(n, columns) << line;
  }
  const std::string md = ck::doc::toMarkdown(ck::reportDocument(r));
  EXPECT_NE(md.find("\\|one\\|"), std::string::npos);
}

// Issue #17: the report opens with what an integrator acts on, in this order; the unexpected
// equipment's candidate rows are a layout the twin's reader takes.
TEST(CheckReport, ActionSectionsComeFirstAndCandidatesAreLayoutRows) {
  ck::CheckJobResult r = handMadeResult();
  r.objects.push_back(object("gone", 0, 0));
  r.objects.back().status = ess::check::ObjectStatus::Missing;
  r.objects.back().rays_through = 321;
  r.objects.back().reason = "321 scan rays passed through";
  r.missing = 1;
  r.objects[1].articulated = r.objects[1].by_base = r.objects[1].configuration_differs = true;
  r.objects[1].deviating_fraction = 0.7;
  r.configuration_differs = 1;
  ess::check::UnexpectedCluster u;
  u.id = 1;
  u.centre = {2.5, -1.0};
  u.size_x_m = 0.5;
  u.size_y_m = 0.4;
  u.yaw_rad = 0.2;
  u.z_min_m = 0.05;
  u.z_max_m = 0.5;
  u.points = 900;
  r.unexpected = {u};
  const std::string md = ck::doc::toMarkdown(ck::reportDocument(r));
  const auto at = [&](const char* h) { return md.find(h); };
  ASSERT_NE(at("## What to act on"), std::string::npos) << md;
  EXPECT_LT(at("## What to act on"), at("## Shifted objects"));
  EXPECT_LT(at("## Shifted objects"), at("## Missing objects"));
  EXPECT_LT(at("## Missing objects"), at("## Configuration differs"));
  EXPECT_LT(at("## Configuration differs"), at("## Unexpected equipment"));
  EXPECT_LT(at("## Unexpected equipment"), at("## Not enough data"));
  EXPECT_LT(at("## Not enough data"), at("## Classification against the ground truth"));
  EXPECT_NE(md.find("| gone | tpl_gone |"), std::string::npos) << md;
  EXPECT_NE(md.find("| kuka_1 | tpl_kuka_1 | in place |"), std::string::npos) << md;
  EXPECT_NE(md.find("| unexpected_1 | 2.50 | -1.00 | 0.50 x 0.40 |"), std::string::npos) << md;
  const auto s = ck::summaryJson(r);
  EXPECT_EQ(s.at("check.missing").get<int>(), 1);
  EXPECT_EQ(s.at("check.unexpected").get<int>(), 1);
  EXPECT_EQ(s.at("check.configuration_differs").get<int>(), 1);
  // The candidate rows: a layout (Fig. A.3 format) that parses back.
  std::stringstream tsv;
  ess::world::writeLayout(tsv, ck::candidateLayout(r));
  const auto l = ess::world::parseLayout(tsv, "candidates");
  ASSERT_EQ(l.objects.size(), 1u);
  EXPECT_EQ(l.objects[0].name, "unexpected_1");
  EXPECT_NEAR(l.objects[0].xyz.x(), 2.5, 1e-6);
  EXPECT_NEAR(l.objects[0].xyz.z(), 0.0, 1e-9);  // stands on the floor
  EXPECT_NEAR(l.objects[0].rpy.z(), 0.2, 1e-6);
}
