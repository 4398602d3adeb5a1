// ess-trial: marker-assisted localization trials: record a simulated drive, then localize it with
// each of several marker layouts and report the errors (ess::nodes::runTrial).
#include "ess/common/cli.hpp"
#include "ess/common/error.hpp"
#include "ess/common/log.hpp"
#include "ess/io/params_file.hpp"
#include "ess/nodes/app.hpp"
#include "ess/nodes/trial.hpp"
#include "ess/render/camera.hpp"
#include "ess/render/markers.hpp"

#include <filesystem>
#include <iostream>
#include <sstream>

namespace {
const char* kUsage = R"(usage: ess-trial record WORLD_DIR --out DRIVE_DIR [--drive "v,w,s;v,w,s;..."] [--params FILE]
       ess-trial run DRIVE_DIR --world WORLD_DIR [--layouts A.ini,B.ini,...] --out RUN_DIR [--params FILE]

Marker-assisted localization trials (thesis Sec. 3.6.2, 5.3.2).
  record  simulates the Husky (odometry with drift and slip) along the scripted drive (legs of
          v m/s, w rad/s for s seconds; default "0.5,0,8;0,0.6,5.24;0.5,0,7": in the cell world 4 m east
          along the south aisle, a U-turn, 3.5 m back) with the OS0 LiDAR of
          [scanner.lidar] on WORLD_DIR, and writes DRIVE_DIR/drive.lcm (ODOMETRY, LIDAR_SCAN, GROUND_TRUTH_POSE)
  run     localizes the same drive with no markers and with each layout (marker files): the camera
          of [camera] is rendered at the true poses with that layout's markers every
          [renderer] camera_period_ms (EGL); writes RUN_DIR/report.md, report.html, summary.json,
          error_over_path.png, error_map.png (where the error grows or ICP is degenerate, suggested
          markers) and layouts/<name>/ (ess-slam's outputs). The truth is read by the evaluation only.
Options:
  --params FILE  parameters (default params/deploy/nodes.ini: [localization], [slam], [camera], [husky], ...)
Exit status: 0 done, 1 error, 2 usage error.
)";

std::vector<ess::localization::MapMarker> toMap(const std::vector<ess::render::Marker>& ms) {
  std::vector<ess::localization::MapMarker> out;
  for (const auto& m : ms) out.push_back({m.id, m.size_m, m.pose});
  return out;
}
}  // namespace

int main(int argc, char** argv) {
  try {
    ess::Args a(argc, argv, 1, {"help", "print-params"}, {"params", "out", "drive", "world", "layouts"});
    if (a.flag("help")) { std::cout << kUsage; return 0; }
    const std::string params_file = a.get("params", ess::defaultParamsPath("deploy/nodes.ini"));
    if (a.flag("print-params")) { std::cout << ess::io::printParams<ess::nodes::NodesParams>(params_file); return 0; }
    const auto& pos = a.positional();
    if (pos.size() != 2 || (pos[0] != "record" && pos[0] != "run")) throw ess::UsageError("expected record WORLD_DIR or run DRIVE_DIR");
    if (!a.has("out")) throw ess::UsageError("--out is required");
    const auto P = ess::nodes::readNodesParams(params_file);
    if (pos[0] == "record") {
      const auto scene = ess::nodes::loadScene(pos[1]);
      const auto legs = ess::nodes::parseDrive(a.get("drive", "0.5,0,8;0,0.6,5.24;0.5,0,7"));
      std::filesystem::create_directories(a.get("out", ""));
      const long n = ess::nodes::recordDrive(scene, P, legs, a.get("out", "") + "/drive.lcm");
      ess::log::info("ess-trial: ", n, " LiDAR scans -> ", a.get("out", ""), "/drive.lcm");
      return 0;
    }
    if (!a.has("world")) throw ess::UsageError("run needs --world WORLD_DIR (the simulated camera renders it)");
    const auto scene = ess::nodes::loadScene(a.get("world", ""));
    std::vector<ess::nodes::TrialLayout> layouts{{"none", {}}};
    std::string list = a.get("layouts", "");
    for (auto& c : list) c = c == ',' ? ' ' : c;
    std::istringstream in(list);
    for (std::string f; in >> f;) layouts.push_back({std::filesystem::path(f).stem().string(), toMap(ess::render::readMarkers(f))});
    ess::render::CameraConfig cc;
    cc.width = P.camera.width;
    cc.height = P.camera.height;
    cc.hfov_deg = P.camera.hfov_deg;
    cc.camera_in_base = P.camera.inBase();
    cc.gray = true;
    cc.supersample = P.camera.supersample;
    auto camera = [&](const std::vector<ess::localization::MapMarker>& ms) -> std::unique_ptr<ess::sensors::CameraSource> {
      std::vector<ess::render::Marker> rm;
      for (const auto& m : ms) rm.push_back({"m" + std::to_string(m.id), m.id, m.size_m, m.pose_world});
      try {
        return std::make_unique<ess::render::FboCamera>(scene, rm, cc);
      } catch (const std::exception& e) {
        ess::log::error("ess-trial: no camera (EGL rendering failed: ", e.what(), "): markers are not seen");
        return nullptr;
      }
    };
    auto detect = [](const std::vector<std::uint8_t>& g, int w, int h, double fx, double fy, double cx, double cy) {
      std::vector<ess::nodes::RawTag> out;
      for (const auto& d : ess::render::detectTag36h11(g, w, h, fx, fy, cx, cy, 1.0))
        out.push_back({d.id, d.hamming, d.decision_margin, d.center_px, d.tag_in_camera});
      return out;
    };
    const auto s = ess::nodes::runTrial(pos[1] + "/drive.lcm", scene, P, layouts, camera, detect, a.get("out", ""));
    for (const auto& [name, l] : s["layouts"].items())
      ess::log::info("ess-trial: ", name, ": ATE x-y ", l["ate_xy_rmse_m"].get<double>(), " m, yaw ", l["ate_yaw_rmse_deg"].get<double>(), " deg");
    return 0;
  } catch (const ess::UsageError& e) {
    std::cerr << "ess-trial: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    ess::log::error("ess-trial: ", e.what());
    return 1;
  }
}
