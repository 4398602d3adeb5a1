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
