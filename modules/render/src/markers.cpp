#include "ess/render/markers.hpp"

#include "ess/common/error.hpp"
#include "ess/io/ini.hpp"

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/apriltag_pose.h>
#include <apriltag/tag36h11.h>
}

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <stdexcept>

namespace ess::render {

Eigen::Isometry3d wallMarkerPose(double x, double y, double z, double yaw_deg) {
  const double a = yaw_deg * M_PI / 180.0;
  const Eigen::Vector3d n(std::cos(a), std::sin(a), 0.0), up = Eigen::Vector3d::UnitZ();
  Eigen::Matrix3d R;
  R.col(0) = up.cross(n);
  R.col(1) = up;
  R.col(2) = n;
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = R;
  p.translation() = Eigen::Vector3d(x, y, z);
  return p;
}

std::vector<Marker> readMarkerFile(const std::string& path) {
  const io::Ini ini(path);
  std::vector<Marker> out;
  for (const auto& s : ini.sections()) {
    Marker m;
    m.name = s;
    if (ini.string(s, "family", "tag36h11") != "tag36h11") ini.fail(s, "family", ini.string(s, "family", ""), "tag36h11");
    const long long id = ini.integer(s, "id", -1);
    if (id < 0 || id > 586) ini.fail(s, "id", std::to_string(id), "a tag36h11 id (0..586)");
    m.id = static_cast<int>(id);
    m.size_m = ini.number(s, "size_m", m.size_m);
    if (!(m.size_m > 0)) ini.fail(s, "size_m", std::to_string(m.size_m), "positive");
    m.pose = wallMarkerPose(ini.number(s, "x_m", 0), ini.number(s, "y_m", 0), ini.number(s, "z_m", 1.0), ini.number(s, "yaw_deg", 0));
    const double pitch = ini.number(s, "pitch_deg", 0.0) * M_PI / 180.0;
    m.pose.linear() = m.pose.linear() * Eigen::AngleAxisd(-pitch, Eigen::Vector3d::UnitX()).toRotationMatrix();
    out.push_back(m);
  }
  return out;
}

std::vector<Marker> readMarkers(const std::string& path) {
  namespace fs = std::filesystem;
  if (fs::is_regular_file(path)) return readMarkerFile(path);
  if (!fs::is_directory(path)) throw IoError(path + ": no marker file or directory");
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(path))
    if (e.path().extension() == ".ini") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  std::vector<Marker> out;
  for (const auto& f : files) {
    auto m = readMarkerFile(f);
    out.insert(out.end(), m.begin(), m.end());
  }
  return out;
}

namespace {
struct Family {
  apriltag_family_t* f = tag36h11_create();
  ~Family() { tag36h11_destroy(f); }
};
Family& family() {
  static Family fam;
  return fam;
}
}  // namespace

std::vector<std::uint8_t> tag36h11Bitmap(int id, int& cells) {
  auto* fam = family().f;
  if (id < 0 || static_cast<std::uint32_t>(id) >= fam->ncodes) throw std::invalid_argument("tag36h11: no id " + std::to_string(id));
  image_u8_t* im = apriltag_to_image(fam, id);
  cells = im->width;
  std::vector<std::uint8_t> out(static_cast<std::size_t>(im->width * im->height));
  for (int y = 0; y < im->height; ++y)
    for (int x = 0; x < im->width; ++x) out[static_cast<std::size_t>(y * im->width + x)] = im->buf[y * im->stride + x];
  image_u8_destroy(im);
  return out;
}

std::vector<TagDetection> detectTag36h11(const std::vector<std::uint8_t>& gray, int width, int height, double fx, double fy,
                                         double cx, double cy, double tag_size_m) {
  if (gray.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height))
    throw std::invalid_argument("detectTag36h11: image size mismatch");
  apriltag_detector_t* td = apriltag_detector_create();
  apriltag_detector_add_family(td, family().f);
  td->quad_decimate = 1.0f;
  td->nthreads = 1;
  td->refine_edges = 1;
  image_u8_t im{width, height, width, const_cast<std::uint8_t*>(gray.data())};
  zarray_t* dets = apriltag_detector_detect(td, &im);
  std::vector<TagDetection> out;
  for (int i = 0; i < zarray_size(dets); ++i) {
    apriltag_detection_t* det;
    zarray_get(dets, i, &det);
    TagDetection t;
    t.id = det->id;
    t.hamming = det->hamming;
    t.decision_margin = det->decision_margin;
    t.center_px = Eigen::Vector2d(det->c[0], det->c[1]);
    apriltag_detection_info_t info{det, tag_size_m, fx, fy, cx, cy};
    apriltag_pose_t pose;
    t.pose_error = estimate_tag_pose(&info, &pose);
    Eigen::Matrix3d R;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R(r, c) = pose.R->data[r * 3 + c];
    t.tag_in_camera.linear() = R;
    t.tag_in_camera.translation() = Eigen::Vector3d(pose.t->data[0], pose.t->data[1], pose.t->data[2]);
    std::free(pose.R);  // matd_destroy is not exported: a matd_t is one allocation
    std::free(pose.t);
    out.push_back(t);
  }
  apriltag_detections_destroy(dets);
  apriltag_detector_destroy(td);
  return out;
}

}  // namespace ess::render
