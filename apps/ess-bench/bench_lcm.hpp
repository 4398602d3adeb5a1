#pragma once
#include "ess/common/json.hpp"

#include <string>

namespace ess::bench {
/// LiDAR-scan messages (full OS0-128 lidar_scan_t, 2048 x 128 millimetre ranges, ~0.5 MB each)
/// through LCM udpm on the loopback, publisher and subscriber in two threads of this process,
/// inside a private network namespace (unshare; else on the host's loopback with ttl=0). Paced at
/// increasing rates; keys lcm_throughput.*: msgs_per_s (the highest rate received without loss),
/// bytes per message, the loss at each rate, and the as-fast-as-possible rate and its loss.
Json benchLcmThroughput(const std::string& source_dir);
/// The EGL depth-rendering LiDAR (CFBORender on Mesa's software device here): OS0-128 scans on
/// the factory mesh from depth sub-views sampled at the beam pattern, one core. Keys
/// lidar_render.egl_*: scans/s, the sub-view layout, and the agreement with the Embree scan of the
/// same poses (median and 95th-percentile range difference).
Json benchLidarRenderEgl(const std::string& source_dir);
}  // namespace ess::bench
