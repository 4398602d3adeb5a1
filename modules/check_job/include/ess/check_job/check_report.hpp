#pragma once
// The check report's files, one writer each: report.md, report.html (one document, two
// renderers), objects.csv, summary.json (check.* keys), the pictures (check_pictures.hpp).

#include "ess/check_job/check_job.hpp"
#include "ess/check_job/document.hpp"
#include "ess/common/json.hpp"

#include <string>

namespace ess::checkjob {

/// The check.* keys of summary.json (ess-check --summary merges them into another file).
Json summaryJson(const CheckJobResult& r);

/// objects.csv: one row per object (status, offsets, fitness, inliers, seen fraction, density,
/// truth, errors).
std::string objectsCsv(const CheckJobResult& r);

/// The report's content: what to act on first (shifted, missing, configuration differs, unexpected,
/// not enough data with where to scan again), then the classification
/// against the truth (Tab. 4.1, 4.7) and the thesis's figures where they apply, density, pictures,
/// the series, timings. Pictures are named by file (those writeCheckReport draws).
doc::Document reportDocument(const CheckJobResult& r);

/// The thesis's figures of ThesisReference r.thesis next to this run's (Sec. 4.3); nothing for None.
void addThesisComparison(doc::Document& d, const CheckJobResult& r);

/// The density of the objects shifted in truth (evaluation only): the median of their per-object
/// median distances and how many look undercovered (median distance at least half the cap
/// density_max_m: most of the object's reference points have no measured point that near).
struct ShiftedDensity {
  int objects = 0, undercovered = 0;
  double median_m = NAN;
};
ShiftedDensity shiftedDensity(const CheckJobResult& r);

/// Where to scan an object again: of 16 spots around it (its box's half diagonal + 1.2 m away,
/// inside the hall), the one farthest from every other object and pillar.
Eigen::Vector2d rescanPosition(const world::Scene& prior, std::size_t object);

/// The unexpected clusters as layout rows (name unexpected_<id>, the footprint rectangle's centre
/// and yaw, Filename unexpected_<id>.obj): what a planner pastes into the twin.
world::Layout candidateLayout(const CheckJobResult& r);
/// dir/layout.tsv (the candidate rows) and dir/templates/unexpected_<id>.obj (boxes of the
/// measured footprint and height).
void writeCandidates(const CheckJobResult& r, const std::string& dir);

/// Every file into `dir` (an existing directory): pictures, objects.csv, report.md, report.html
/// (pictures inline), summary.json, candidates/ (the unexpected equipment's layout rows).
void writeCheckReport(const CheckJobResult& r, const std::string& dir);

}  // namespace ess::checkjob
