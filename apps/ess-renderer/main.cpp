// ess-renderer: the off-screen renderer over LCM: the OS0-like LiDAR (Embree ray tracing of the
// world mesh), optionally the camera (MRPT CFBORender over EGL, AprilTag markers), and the map
// picture of the run.
#include "ess/common/cli.hpp"
#include "ess/common/error.hpp"
#include "ess/common/log.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/io/params_file.hpp"
#include "ess/nodes/app.hpp"
#include "ess/sensors/embree_lidar.hpp"
#include "ess/nodes/map_picture.hpp"
#include "ess/nodes/world_faults.hpp"

#include <filesystem>
#include <iostream>
#include <memory>

#ifdef ESS_RENDERER_CAMERA
#include "ess/render/camera.hpp"
#endif

namespace {
const char* kUsage = R"(usage: ess-renderer WORLD_DIR [--run-dir DIR] [--params FILE] [--markers FILE|DIR] [--sps FILE] [--url URL]

The off-screen renderer of the simulation. Follows SIM_CLOCK and GROUND_TRUTH_POSE and publishes
  LIDAR_SCAN    the OS0-128-like LiDAR (2048 x 128, 0.3-50 m, millimetre ranges) every
                [renderer] lidar_period_ms of simulated time (default 100 = 10 Hz), ray traced on
                WORLD_DIR's mesh with Embree, from the base pose + lidar_height_m
                ([renderer] lidar_backend = egl: by EGL depth rendering, for a GPU)
  CAMERA_IMAGE  when [renderer] camera_period_ms > 0: the front camera rendered with MRPT's
                CFBORender (EGL; Mesa's software device without a GPU), showing the AprilTag
                tag36h11 markers that --markers FILE|DIR places (default
                params/markers/<world directory name>.ini when it exists)
and writes DIR/map.png (hall, SPs, robot trail and pose) every [renderer] map_period_s.
Options:
  --run-dir DIR  the run directory for map.png (default: no picture)
  --params FILE  process parameters, section [renderer], [camera] (default params/deploy/nodes.ini)
  --markers P    a marker file, or a directory of them (*.ini)
  --sps FILE     scanning positions to draw (an sps.csv of ess-plan or ess-offline)
  --url URL      LCM URL (default LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)
Exit status: 0 stopped by SIGINT/SIGTERM, 1 error, 2 usage error.
)";
}  // namespace

int main(int argc, char** argv) {
  try {
    ess::Args a(argc, argv, 1, {"help", "print-params"}, {"params", "url", "run-dir", "markers", "sps"});
    if (a.flag("help")) { std::cout << kUsage; return 0; }
    const std::string params_file = a.get("params", ess::defaultParamsPath("deploy/nodes.ini"));
    if (a.flag("print-params")) { std::cout << ess::io::printParams<ess::nodes::NodesParams>(params_file); return 0; }
    if (a.positional().size() != 1) throw ess::UsageError("expected one WORLD_DIR");
    const auto P = ess::nodes::readNodesParams(params_file);
    const ess::sim::ScanSpec spec = ess::sim::lidarSpec(P.sensors);
    auto cfg = P.renderer;
    const auto scene = ess::nodes::loadScene(a.positional()[0]);
    const auto mesh = ess::sim::MeshScene::fromScene(scene);
    cfg.workspace = ess::nodes::hallWorkspace(scene.hall);  // a forged pose outside the hall is not used
    const std::string url = a.get("url", ess::msgs::lcmUrl());
    lcm::LCM lcm(url);
    if (!lcm.good()) throw ess::IoError("LCM " + url + ": cannot start");
    const std::string name = ess::nodes::processName("ess-renderer");
    ess::nodes::Bus bus(lcm, name);
    // [renderer] lidar_backend: embree (ray tracing, the default) or egl (depth rendering, for a
    // machine with a GPU; no range noise).
    const bool egl = P.lidar_backend == ess::nodes::LidarBackend::Egl;
    std::unique_ptr<ess::sensors::LidarSource> lidar_ptr;
#ifdef ESS_RENDERER_CAMERA
    if (egl) lidar_ptr = std::make_unique<ess::render::EglDepthLidar>(scene, spec);
#else
    if (egl) throw ess::IoError("this build has no EGL rendering (MRPT opengl missing)");
#endif
    // [faults] block: obstacles of the simulated hall from their simulated time on (Embree only).
    const bool blocks = bus.faults() && !bus.faults()->config().obstacles().empty();
    if (blocks && egl) ess::log::error(name, ": [faults] block needs the embree LiDAR; the EGL LiDAR does not see the obstacles");
    ess::nodes::BlockedHallLidar* blocked = nullptr;
    if (!lidar_ptr && blocks) {
      auto b = std::make_unique<ess::nodes::BlockedHallLidar>(scene, spec, P.sensors.lidar_noise, P.renderer_seed, bus);
      blocked = b.get();
      lidar_ptr = std::move(b);
    }
    if (!lidar_ptr) lidar_ptr = std::make_unique<ess::sensors::EmbreeLidar>(mesh, spec, P.sensors.lidar_noise, P.renderer_seed);
    ess::sensors::LidarSource& lidar = *lidar_ptr;
    std::unique_ptr<ess::nodes::MapPicture> map;
    std::string map_path;
    if (a.has("run-dir") && cfg.map_period_us > 0) {
      std::filesystem::create_directories(a.get("run-dir", ""));
      map_path = a.get("run-dir", "") + "/map.png";
      map = std::make_unique<ess::nodes::MapPicture>(scene, a.has("sps") ? ess::nodes::readSpsCsv(a.get("sps", ""))
                                                                            : std::vector<Eigen::Vector2d>{});
    }
    ess::sensors::CameraSource* camera = nullptr;
#ifdef ESS_RENDERER_CAMERA
    std::unique_ptr<ess::render::FboCamera> cam;
    if (cfg.camera_period_us > 0) {
      // Default: params/markers/<world directory name>.ini when there is one.
      std::string mpath = a.get("markers", "");
      if (mpath.empty()) {
        const std::string w = std::filesystem::path(a.positional()[0]).lexically_normal().filename().string();
        const std::string guess = ess::defaultParamsPath("markers/" + (w.empty() ? std::string("factory") : w) + ".ini");
        if (std::filesystem::exists(guess)) mpath = guess;
      }
      auto markers = mpath.empty() ? std::vector<ess::render::Marker>{} : ess::render::readMarkers(mpath);
      ess::nodes::moveMarkers(markers, bus, mpath);  // [faults] move_marker: the localization's map stays the file
      ess::log::info(name, ": camera with ", markers.size(), " markers", mpath.empty() ? "" : " from " + mpath);
      const auto& pc = P.camera;
      ess::render::CameraConfig cc;
      cc.width = pc.width;
      cc.height = pc.height;
      cc.hfov_deg = pc.hfov_deg;
      cc.camera_in_base = ess::render::forwardCamera(pc.x_m, pc.y_m, pc.z_m, pc.pitch_deg);
      cc.gray = pc.gray;
      cc.supersample = pc.supersample;
      cfg.camera_in_base = cc.camera_in_base;
      try {
        cam = std::make_unique<ess::render::FboCamera>(scene, markers, cc);
        camera = cam.get();
      } catch (const std::exception& e) {
        // The LiDAR does not need EGL: go on without the camera, loudly.
        ess::log::error(name, ": no camera (EGL rendering failed: ", e.what(), "); LiDAR only");
      }
    }
#else
    if (cfg.camera_period_us > 0) throw ess::IoError("this build has no camera (MRPT opengl missing)");
#endif
    ess::nodes::RendererNode node(bus, cfg, lidar, camera, [&](std::int64_t utime, const Eigen::Isometry3d& pose) {
      if (map) map->update(map_path, static_cast<double>(utime) * 1e-6, pose);
    });
    if (blocked) node.onEveryTick([blocked](std::int64_t utime) { blocked->advance(utime); });
    ess::nodes::Heartbeat hb(bus, name);
    ess::nodes::installStopSignals();
    ess::log::info(name, ": ", mesh.numTriangles(), " triangles, LiDAR ", lidar.rows(), " x ", lidar.cols(), ", LCM ", url);
    std::int64_t now = 0;
    bus.subscribe<ess_msgs::sim_clock_t>(ess::msgs::kSimClock, [&](const ess_msgs::sim_clock_t& m) { now = m.utime; });
    ess::nodes::runLoop(bus, hb, [&] { return now; },
                        [&] { return ess::log::cat(node.scans(), " scans, ", node.images(), " images"); });
    ess::log::info(name, ": stopped after ", node.scans(), " scans");
    return 0;
  } catch (const ess::UsageError& e) {
    std::cerr << "ess-renderer: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    ess::log::error("ess-renderer: ", e.what());
    return 1;
  }
}
