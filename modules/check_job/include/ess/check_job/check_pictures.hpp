#pragma once
// The check report's pictures (OpenCV PNG), one function per picture.

#include "ess/check_job/check_job.hpp"

#include <string>
#include <vector>

namespace ess::checkjob {

/// Objects at their prior x-y over the footprints, one panel per coordinate (x, y, yaw), coloured
/// by the error (estimate - truth, or the estimate without truth); squares for shifted objects
/// (true class with truth, else predicted), grey crosses for "not enough data" (Fig. 3.11, 4.19).
void drawErrorMap(const std::string& path, const CheckJobResult& r);
/// Error of x and y per object against its index, lines at +-1 and +-2 cm (Fig. 4.4, 4.8).
void drawErrorScatter(const std::string& path, const CheckJobResult& r);
/// Top-view heat map of the density distances with a colour scale and the histogram (Fig. 4.17),
/// titled with the model the reference points were sampled on.
void drawDensity(const std::string& path, const CheckJobResult& r);
/// Percentiles (50, 75, 90) of the x-y error against the number of SPs (Fig. 4.18).
void drawPercentiles(const std::string& path, const std::vector<SeriesPoint>& series);

}  // namespace ess::checkjob
