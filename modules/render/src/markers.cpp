#include "ess/render/markers.hpp"

#include "ess/common/error.hpp"
#include "ess/common/params.hpp"
#include "ess/io/params_file.hpp"

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/apriltag_pose.h>
#include <apriltag/tag36h11.h>
}

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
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

namespace {

// One marker section, declared once (its keys, units, ranges).
struct MarkerEntry {
  std::string family = "tag36h11";
  int id = -1;
  double size_m = 0.16;
  double x_m = 0, y_m = 0, z_m = 1.0, yaw_deg = 0, pitch_deg = 0;
};

params::Schema markerSchema(const std::string& section, MarkerEntry& m) {
  params::Schema s;
  s.section(section);
  s.choice("family", m.family, {{"tag36h11", std::string("tag36h11")}}, "the tag family (tag36h11 only)");
  s.integer("id", m.id, "id", 0, 586, "tag36h11 id, unique per hall");
  // Finite ranges: "inf" is a number to the reader, but no place in a hall.
  s.number("size_m", m.size_m, "m", {0, 10, true, false}, "edge of the black square (AprilTag's tag size)");
  s.number("x_m", m.x_m, "m", params::between(-1e4, 1e4), "centre of the tag, world x");
  s.number("y_m", m.y_m, "m", params::between(-1e4, 1e4), "centre of the tag, world y");
  s.number("z_m", m.z_m, "m", params::between(-1e3, 1e3), "centre of the tag, world z");
  s.number("yaw_deg", m.yaw_deg, "deg", params::between(-360, 360), "direction the printed face looks at (its normal in the x-y plane)");
  s.number("pitch_deg", m.pitch_deg, "deg", params::between(-90, 90), "tilt of the face, up positive");
  return s;
}

}  // namespace

std::vector<Marker> readMarkerFile(const std::string& path) {
  const params::Document doc = io::readParamsFile(path);
  std::vector<Marker> out;
  std::map<std::string, std::vector<std::string>> known;
  std::map<int, std::string> ids;
  for (const auto& s : doc.sections()) {
    MarkerEntry e;
    const params::Schema schema = markerSchema(s, e);
    schema.apply(doc);
    known[s] = schema.known()[s];
    const params::Entry* id_entry = doc.find(s, "id");
    if (!id_entry) doc.fail(s, "[" + s + "] lacks its tag id");
    if (!ids.emplace(e.id, s).second)
      throw ParseError(id_entry->file, id_entry->line, "[" + s + "] id " + std::to_string(e.id) + " is also [" + ids[e.id] + "]'s (ids are unique per hall)");
    for (const char* k : {"x_m", "y_m", "z_m"})
      if (!doc.find(s, k)) doc.fail(s, "[" + s + "] lacks " + std::string(k) + " (a marker needs its whole position)");
    Marker m;
    m.name = s;
    m.id = e.id;
    m.size_m = e.size_m;
    m.pose = wallMarkerPose(e.x_m, e.y_m, e.z_m, e.yaw_deg);
    const double pitch = e.pitch_deg * M_PI / 180.0;
    m.pose.linear() = m.pose.linear() * Eigen::AngleAxisd(-pitch, Eigen::Vector3d::UnitX()).toRotationMatrix();
    out.push_back(m);
  }
  doc.rejectUnused(known);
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
  std::map<int, std::string> where;  // id -> file [section]
  for (const auto& f : files) {
    auto m = readMarkerFile(f);
    for (const auto& x : m)
      if (auto [it, fresh] = where.emplace(x.id, f + " [" + x.name + "]"); !fresh)
        throw ParseError(f, 0, "[" + x.name + "] id " + std::to_string(x.id) + " is also " + it->second + "'s (ids are unique per hall)");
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
