#pragma once
// PNG pictures drawn with OpenCV for GUI-less runs.

#include "ess/world/projection.hpp"
#include "ess/world/scene.hpp"

#include <string>

namespace ess::pipeline {

/// Top view of the 2D projection: free white, occupied dark blue, object footprints outlined by
/// category, pillars, the start, a scale bar and a legend. North (+y) up.
void drawProjectionPicture(const std::string& path, const world::Grid2D& grid, const world::Scene& scene,
                           const std::string& title);

}  // namespace ess::pipeline

#include "ess/pk/pk_phase.hpp"

namespace ess::pipeline {

/// The PK output as in Fig. 3.5: scanned free white, unseen free red, scanned occupied blue,
/// unseen occupied green, numbered SPs, the path in magenta. `scanned` is over the grid's cells.
void drawPkOutput(const std::string& path, const pk::PkResult& r, const pk::BitSet& scanned, const std::string& title);

/// SPC sampling and inflation as in Fig. 3.2 / 4.15: the projection (left) and the inflated grid
/// (right), obstacles blue, candidates red, the start marked.
void drawCandidates(const std::string& path, const pk::PkResult& r, const std::string& title);

/// 3D visibility as in Fig. 3.4: the voxels seen from each SP in the SP's colour (first SP in
/// path order that sees them), unseen counted voxels light grey, in an oblique view.
void drawVisibility3D(const std::string& path, const world::GridGeometry& geometry, const pk::OccupiedIndex& index,
                      const pk::PkResult& r, const std::string& title);

}  // namespace ess::pipeline

namespace ess::pipeline {

/// A mission's path and scanning positions (numbered) over the 2D projection; `skipped` (SPs never
/// scanned: unreachable, ...) are crossed out in red.
void drawMissionPath(const std::string& path, const world::Grid2D& projection, const std::vector<Eigen::Vector2d>& sps,
                     const std::vector<std::vector<Eigen::Vector2i>>& legs, const Eigen::Vector2d& start,
                     const std::string& title, const std::vector<Eigen::Vector2d>& skipped = {});

/// Line plot of several series against their index (1-based on the x axis), e.g. S and S_M
/// against the scan number (Fig. 4.13).
/// `x_ticks` (optional) labels the points 1..n instead of numbers (categories such as variants).
void drawSeriesPlot(const std::string& path, const std::vector<std::vector<double>>& series,
                    const std::vector<std::string>& names, const std::string& x_label, const std::string& y_label,
                    const std::string& title, const std::vector<std::string>& x_ticks = {});

}  // namespace ess::pipeline
