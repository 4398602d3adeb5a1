// The thesis's figures of the simulated factory (Sec. 4.3), and when a run is comparable with them.
#include "ess/check_job/check_report.hpp"
#include "format.hpp"

#include "ess/world/factory_layout.hpp"

#include <cmath>
#include <cstdio>

namespace ess::checkjob {
namespace {

using namespace detail;

// The same objects, templates and poses (to 1 mm / 1 mrad: the layout file's precision) as the
// built-in factory of 'ess-world builtin', whatever directory it was written to.
bool isBuiltinFactory(const world::Layout& prior) {
  static const world::Layout factory = world::generateFactoryWorld().layout;
  if (prior.objects.size() != factory.objects.size()) return false;
  for (std::size_t i = 0; i < prior.objects.size(); ++i) {
    const auto &a = prior.objects[i], &b = factory.objects[i];
    if (a.name != b.name || world::templateStem(a.filename) != world::templateStem(b.filename)) return false;
    if ((a.xyz - b.xyz).cwiseAbs().maxCoeff() > 1e-3 || (a.rpy - b.rpy).cwiseAbs().maxCoeff() > 1e-3) return false;
  }
  return true;
}

ThesisReference fromTruthRows(const TruthMap& truth) {
  std::size_t shifted = 0;
  for (const auto& [_, t] : truth) shifted += t.shifted;
  if (shifted == 9) return ThesisReference::Nine;
  const double f = truth.empty() ? 0 : static_cast<double>(shifted) / static_cast<double>(truth.size());
  return f > 0.2 && f < 0.45 ? ThesisReference::Small : ThesisReference::None;
}


// Tab. 4.7 (and Naex 2 of Tab. 4.1) against this run's matrices at the report border.
void addNine(doc::Document& d, const CheckJobResult& r) {
  d.paragraph({text("The 'nine' world (9 objects shifted by 0.10-0.20 m), thesis Tab. 4.7 (TN FP / FN TP), against this run "
                    "(border " + fmt("%.3g m", r.params.report_border_m) + "):")});
  doc::Table t{{cell("experiment"), cell("0.005 m"), cell("0.01 m"), cell("0.02 m"), cell("0.05 m")}, {}, {}};
  const char* rows[5][5] = {
      {"thesis Exp 1 after 25 SPs", "165 76 / 0 9", "214 27 / 0 9", "227 14 / 0 9", "235 6 / 0 9"},
      {"thesis Exp 2 after 25 SPs", "174 67 / 0 9", "217 24 / 0 9", "236 5 / 0 9", "239 5 / 0 9"},
      {"thesis Exp 1 after 40 SPs", "201 40 / 0 9", "234 7 / 0 9", "239 2 / 0 9", "240 1 / 0 9"},
      {"thesis Exp 2 after 40 SPs", "206 35 / 0 9", "233 8 / 0 9", "241 0 / 0 9", "241 0 / 0 9"},
      {"thesis Naex 2 (Tab. 4.1)", "119 122 / 0 9", "222 19 / 0 9", "241 0 / 0 9", "241 0 / 0 9"}};
  for (const auto& row : rows) t.rows.push_back({cell(row[0]), cell(row[1]), cell(row[2]), cell(row[3]), cell(row[4])});
  std::vector<Inline> mine = {{doc::strong("this run, " + std::to_string(r.scans) + " SPs")}};
  for (const auto& c : r.classification[r.report_border_index]) mine.push_back(cell(matrixText(c.matrix)));
  t.rows.push_back(std::move(mine));
  d.table(std::move(t));
  d.paragraph({text("Thesis accuracy at 0.02 m after 25 SPs: 0.944 (Exp 1), 0.980 (Exp 2); 1.0 only after 40 SPs (Exp 2). "
                    "Thesis median x-y error about 0.002 m at every number of SPs; the 90th percentile above 0.01 m after "
                    "25 SPs (Fig. 4.18).")});
}

void addSmall(doc::Document& d) {
  d.paragraph({text("The 'small' world (1/3 of the objects shifted by N(0, 0.01 m^2)): the thesis's accuracy never reached 1, "
                    "its best was about 0.95 with the border equal to the threshold (Fig. 4.24); its median x-y error was "
                    "below 0.006 m and the 90th percentile about 0.07 m (Exp 3) and 0.01 m (Exp 4) (Fig. 4.23).")});
}

}  // namespace

ThesisReference thesisReference(const world::Layout& prior, const TruthInput* truth) {
  if (!truth || !isBuiltinFactory(prior)) return ThesisReference::None;
  if (truth->preset == "nine") return ThesisReference::Nine;
  if (truth->preset == "small") return ThesisReference::Small;
  if (!truth->preset.empty()) return ThesisReference::None;  // medium, big: no figure to compare with
  return fromTruthRows(truth->offsets);
}

void addThesisComparison(doc::Document& d, const CheckJobResult& r) {
  if (r.thesis == ThesisReference::None) return;
  d.heading(3, {text("The thesis's figures (simulated factory, Sec. 4.3)")});
  if (r.thesis == ThesisReference::Nine) addNine(d, r);
  else addSmall(d);
}

}  // namespace ess::checkjob
