// ess-fuzz-seeds OUT_DIR [LCM_LOG...]: writes the binary seed inputs of the fuzz targets into
// OUT_DIR/<target>/ (tests/fuzz/corpus: how they were made is in docs/fuzzing.md): a small scan
// in formats 3 and 2, its truth file and a poses CSV; a labelled cloud as PCD and PLY; a cube as
// OBJ and PLY; one message of every LCM type, each prefixed by its type's index: taken from the
// LCM logs given (the first event of each type that decodes and validates), else built here.
#include "ess/bridge/codec.hpp"
#include "ess/bridge/convert.hpp"
#include "ess/io/cloud_io.hpp"
#include "ess/io/lcm_log.hpp"
#include "ess/io/legacy_scan_io.hpp"
#include "ess/io/mesh_io.hpp"
#include "ess/io/scan_io.hpp"
#include "lcm_types.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

namespace fs = std::filesystem;
using namespace ess;

namespace {
void writeBytes(const fs::path& p, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(p, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  std::printf("%s (%zu bytes)\n", p.c_str(), bytes.size());
}

io::Scan smallScan() {
  io::Scan s;
  s.rows = 4;
  s.cols = 6;
  s.layout = {0.0, 60.0, 45.0, 30.0};
  s.pose = bridge::fromPlanar(1.5, -2.0, 0.3, 1.2);
  s.meta["sensor"] = "blk360";
  for (std::size_t r = 0; r < s.rows; ++r)
    for (std::size_t c = 0; c < s.cols; ++c) {
      const double phi = (45.0 + 30.0 * r) * M_PI / 180, th = 60.0 * c * M_PI / 180;
      const Eigen::Vector3f d(std::sin(phi) * std::cos(th), std::sin(phi) * std::sin(th), std::cos(phi));
      const bool ret = (r + c) % 5 != 0;
      s.points.push_back(ret ? Eigen::Vector3f(d * (2.0f + r + 0.5f * c)) : Eigen::Vector3f::Constant(NAN));
      s.intensity.push_back(ret ? static_cast<std::uint8_t>(40 * r + c) : 0);
    }
  io::snapToStored(s);
  return s;
}

// One message of type T: the first of the log events that decodes Ok as T, else `fallback`.
template <class T>
std::vector<std::uint8_t> lcmSeed(const std::vector<io::LcmLogEvent>& events, const T& fallback) {
  for (const auto& e : events) {
    T m;
    std::string error;
    if (bridge::decodeAs(e.data.data(), e.data.size(), m, error) == bridge::Decoded::Ok) return e.data;
  }
  std::vector<std::uint8_t> buf(static_cast<std::size_t>(fallback.getEncodedSize()));
  fallback.encode(buf.data(), 0, static_cast<int>(buf.size()));
  return buf;
}

template <class T>
T fallbackOf() {
  T m{};
  if constexpr (std::is_same_v<T, ess_msgs::lidar_scan_t>) {
    sensors::RangeImage r;
    r.rows = 2;
    r.cols = 4;
    r.elevation_rad = {-0.1f, 0.1f};
    r.range_m = {1, 2, 3, 4, 5, NAN, 7, 8};
    return bridge::toLcm(r);
  } else if constexpr (std::is_same_v<T, ess_msgs::image_t>) {
    sensors::CameraImage im;
    im.width = 4;
    im.height = 3;
    im.pixels.assign(12, 128);
    im.fx = im.fy = 2;
    im.cx = 2;
    im.cy = 1.5;
    return bridge::toLcm(im, true);
  } else if constexpr (std::is_same_v<T, ess_msgs::pose_cov_t>) {
    bridge::PoseWithCov p;
    p.pose = bridge::fromPlanar(1, 2, 0.5);
    p.covariance.diagonal().setConstant(1e-4);
    return bridge::toLcm(p);
  } else {
    m.version = T::kVersion;
    if constexpr (std::is_same_v<T, ess_msgs::scan_failed_t>) { m.code = T::BUSY; m.reason = "scanning"; }
    if constexpr (std::is_same_v<T, ess_msgs::nav_command_t>) { m.command = T::CANCEL; m.goal_id = -1; m.requester = "fuzz"; }
    if constexpr (std::is_same_v<T, ess_msgs::heartbeat_t>) { m.process = "ess-slam"; m.pid = 42; m.seq = 1; m.status = "ok"; }
    if constexpr (std::is_same_v<T, ess_msgs::sim_ack_t>) { m.process = "ess-slam"; m.tick = 1; }
    return m;
  }
}

template <std::size_t... I>
void writeLcmSeeds(const fs::path& dir, const std::vector<io::LcmLogEvent>& events, std::index_sequence<I...>) {
  (([&] {
     using T = std::tuple_element_t<I, fuzz::LcmTypes>;
     std::vector<std::uint8_t> bytes{static_cast<std::uint8_t>(I)};
     const auto msg = lcmSeed<T>(events, fallbackOf<T>());
     bytes.insert(bytes.end(), msg.begin(), msg.end());
     T check;
     std::string why;
     const bool ok = bridge::decodeAs(msg.data(), msg.size(), check, why) == bridge::Decoded::Ok;
     std::printf("%s: %s\n", T::getTypeName(), ok ? "decodes and validates" : ("does not validate: " + why).c_str());
     writeBytes(dir / (std::string(T::getTypeName()).substr(std::string(T::getTypeName()).rfind('.') + 1) + ".bin"), bytes);
   }()),
   ...);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help") {
    std::printf("usage: %s OUT_DIR [LCM_LOG...]\nWrites the fuzz targets' binary seeds into OUT_DIR/<target>/.\n", argv[0]);
    return argc < 2 ? 2 : 0;
  }
  const fs::path out = argv[1];
  for (const char* t : {"scan", "cloud", "mesh", "lcm"}) fs::create_directories(out / t);

  const io::Scan scan = smallScan();
  io::writeScan((out / "scan" / "format3.pcd").string(), scan);
  io::legacy::writeScanFormat2((out / "scan" / "format2.pcd").string(), scan);
  io::ScanTruth truth;
  truth.rows = scan.rows;
  truth.cols = scan.cols;
  truth.pose = scan.pose;
  for (std::size_t i = 0; i < scan.points.size(); ++i) truth.labels.push_back(scan.hasReturn(i) ? static_cast<int>(i % 3) - 1 : io::kNoReturnLabel);
  io::writeScanTruth((out / "scan" / "format3.truth").string(), truth);
  io::ScanPoseRow row;
  row.scan = "format3.pcd";
  row.registered = true;
  row.pose = scan.pose;
  io::ScanPoseRow failed;
  failed.scan = "scan_02.pcd";
  io::writeScanPoses((out / "scan" / "poses.csv").string(), {row, failed});

  world::LabeledCloud cloud;
  for (int i = 0; i < 6; ++i) {
    cloud.points.emplace_back(0.1f * i, 1.0f - 0.2f * i, 0.05f * i * i);
    cloud.labels.push_back(i % 2 == 0 ? 7 : -1);
  }
  io::writePcd((out / "cloud" / "cloud.pcd").string(), cloud);
  io::writeCloudPly((out / "cloud" / "cloud.ply").string(), cloud);

  world::Mesh cube;
  for (int i = 0; i < 8; ++i) cube.vertices.emplace_back(i & 1, (i >> 1) & 1, (i >> 2) & 1);
  cube.faces = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  io::writeObj((out / "mesh" / "cube.obj").string(), cube, "a unit cube");
  io::writePly((out / "mesh" / "cube.ply").string(), cube);

  std::vector<io::LcmLogEvent> events;
  for (int i = 2; i < argc; ++i) {
    auto e = io::readLcmLog(argv[i]);
    events.insert(events.end(), std::make_move_iterator(e.begin()), std::make_move_iterator(e.end()));
  }
  writeLcmSeeds(out / "lcm", events, std::make_index_sequence<std::tuple_size_v<fuzz::LcmTypes>>{});
  return 0;
}
