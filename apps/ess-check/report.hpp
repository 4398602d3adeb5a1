#pragma once
// Report pieces of ess-check: OpenCV pictures, base64 for the inline HTML.

#include "ess/check/check.hpp"
#include "ess/check/classify.hpp"
#include "ess/world/scene.hpp"

#include <map>
#include <string>
#include <vector>

namespace ess::checkjob {

/// Objects at their prior x-y over the footprints, one panel per coordinate (x, y, yaw), coloured
/// by the error (estimate - truth, or the estimate without truth); squares for shifted objects
/// (true class with truth, else predicted), grey crosses for "not enough data" (Fig. 3.11, 4.19).
void drawErrorMap(const std::string& path, const world::Scene& scene, const std::vector<check::ObjectResult>& r,
                  const std::map<std::string, check::TruthOffset>* truth, double threshold_m);
/// Error of x and y per object against its index, lines at +-1 and +-2 cm (Fig. 4.4, 4.8).
void drawErrorScatter(const std::string& path, const std::vector<check::ObjectResult>& r,
                      const std::map<std::string, check::TruthOffset>* truth);
/// Top-view heat map of the density distances with a colour scale and the histogram (Fig. 4.17).
void drawDensity(const std::string& path, const world::Scene& scene, const check::DensityResult& d, double cap_m);
/// Percentiles (50, 75, 90) of the x-y error against the number of SPs (Fig. 4.18).
void drawPercentiles(const std::string& path, const std::vector<int>& sps, const std::vector<double>& p50,
                     const std::vector<double>& p75, const std::vector<double>& p90);

std::string base64(const std::string& bytes);

}  // namespace ess::checkjob
