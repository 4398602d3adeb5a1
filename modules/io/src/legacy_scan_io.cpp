#include "ess/io/legacy_scan_io.hpp"

#include "ess/common/error.hpp"
#include "ess/io/fs.hpp"
#include "pcd_codec.hpp"
#include "ply_codec.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <stdexcept>

namespace ess::io::legacy {
namespace {

enum class Ext { Ply, Pcd };

Ext extensionOf(const std::string& path) {
  const auto slash = path.find_last_of('/');
  const auto dot = path.find_last_of('.');
  std::string ext = dot == std::string::npos || (slash != std::string::npos && dot < slash) ? "" : path.substr(dot + 1);
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == "ply") return Ext::Ply;
  if (ext == "pcd") return Ext::Pcd;
  throw IoError(path + ": unknown scan format (expected .ply or .pcd)");
}

std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

bool isWord(const std::string& s) {
  if (s.empty()) return false;
  for (char c : s)
    if (std::isspace(static_cast<unsigned char>(c)) || !std::isprint(static_cast<unsigned char>(c))) return false;
  return true;
}

// "KEY VALUE" after a "meta" keyword.
void parseMeta(const std::string& rest, ScanData& scan) {
  std::size_t a = rest.find_first_not_of(' ');
  if (a == std::string::npos) return;
  const std::size_t b = rest.find(' ', a);
  const std::string key = rest.substr(a, b == std::string::npos ? std::string::npos : b - a);
  const std::string value = b == std::string::npos ? "" : rest.substr(b + 1);
  scan.meta[key] = value;
}

Eigen::Isometry3d poseFrom(const double t[3], double qw, double qx, double qy, double qz, const std::string& path,
                           int line) {
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(t[i])) throw ParseError(path, line, "sensor pose is not finite");
  Eigen::Quaterniond q(qw, qx, qy, qz);
  const double n = q.norm();
  if (!std::isfinite(n) || std::abs(n - 1.0) > 1e-3)
    throw ParseError(path, line, "sensor pose quaternion is not unit (norm " + num(n) + ")");
  q.normalize();
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = q.toRotationMatrix();
  p.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
  return p;
}

using detail::DataFile;
using detail::RecordLayout;

// A PLY scan: binary, the vertex element first (float or double x y z), the pose in a comment.
RecordLayout readPlyScanHeader(const std::string& path, DataFile& file, ScanData& scan) {
  const auto h = detail::readPlyHeader(file);
  if (h.format != "binary_little_endian")
    throw ParseError(path, h.format_line, "scan PLY must be binary_little_endian (found '" + h.format + "')");
  bool have_pose = false;
  long long comment_points = -1;
  for (const auto& c : h.comments) {
    std::istringstream s(c.text);
    std::string what;
    s >> what;
    if (what == "sensor_pose") {
      double v[7];
      for (double& x : v)
        if (!(s >> x)) throw ParseError(path, c.line, "sensor_pose needs x y z qx qy qz qw");
      scan.sensor_pose_world = poseFrom(v, v[6], v[3], v[4], v[5], path, c.line);
      have_pose = true;
    } else if (what == "points") {
      std::string tok;
      s >> tok;
      comment_points = static_cast<long long>(detail::parseCount(tok, path, c.line, "point count"));
    } else if (what == "meta") {
      std::string rest;
      std::getline(s, rest);
      parseMeta(rest, scan);
    }
  }
  if (h.elements.empty()) throw ParseError(path, h.end_line, "PLY has no vertex element");
  const RecordLayout l = detail::plyVertexRecords(path, h);
  if (l.fx.offset < 0 || l.fy.offset < 0 || l.fz.offset < 0) throw ParseError(path, h.end_line, "PLY vertex lacks x, y or z");
  for (const auto* f : {&l.fx, &l.fy, &l.fz})
    if (f->type != detail::Ty::F32 && f->type != detail::Ty::F64)
      throw ParseError(path, h.end_line, "PLY x y z must be float or double");
  if (!have_pose) throw ParseError(path, h.end_line, "PLY has no 'comment sensor_pose x y z qx qy qz qw'");
  if (comment_points >= 0 && static_cast<std::size_t>(comment_points) != l.count)
    throw ParseError(path, h.end_line, "'comment points " + std::to_string(comment_points) +
                                           "' disagrees with 'element vertex " + std::to_string(l.count) + "'");
  return l;
}

// A PCD scan: binary, POINTS = WIDTH x HEIGHT, float or double x y z, the pose in VIEWPOINT.
RecordLayout readPcdScanHeader(const std::string& path, DataFile& file, ScanData& scan) {
  const auto h = detail::readPcdHeader(file);
  for (const auto& c : h.comments) {
    std::istringstream s(c);
    std::string what;
    s >> what;
    if (what == "meta") {
      std::string rest;
      std::getline(s, rest);
      parseMeta(rest, scan);
    }
  }
  if (h.data != "binary") throw ParseError(path, h.data_line, "unsupported PCD DATA '" + h.data + "' for a world-frame scan (binary)");
  if (h.points < 0) throw ParseError(path, h.data_line, "PCD header has no POINTS");
  if (h.width >= 0 && h.height >= 0 && h.width * h.height != h.points)
    throw ParseError(path, h.data_line, "PCD WIDTH x HEIGHT disagrees with POINTS");
  if (h.viewpoint_line == 0) throw ParseError(path, h.data_line, "PCD has no VIEWPOINT (the sensor pose)");
  if (h.viewpoint.size() < 7) throw ParseError(path, h.viewpoint_line, "VIEWPOINT needs tx ty tz qw qx qy qz");
  const auto& v = h.viewpoint;
  scan.sensor_pose_world = poseFrom(v.data(), v[3], v[4], v[5], v[6], path, h.viewpoint_line);
  const RecordLayout l = detail::pcdRecords(path, h);
  for (const auto* f : {&l.fx, &l.fy, &l.fz})
    if (f->type != detail::Ty::F32 && f->type != detail::Ty::F64)
      throw ParseError(path, h.data_line, "PCD x y z must be F 4 or F 8");
  return l;
}

RecordLayout readHeader(const std::string& path, Ext ext, DataFile& file, ScanData& scan) {
  return ext == Ext::Ply ? readPlyScanHeader(path, file, scan) : readPcdScanHeader(path, file, scan);
}

}  // namespace

void writeScan(const std::string& path, const std::vector<Eigen::Vector3f>& points_world,
               const std::vector<std::int32_t>& labels, const Eigen::Isometry3d& sensor_pose_world,
               const std::map<std::string, std::string>& meta) {
  const Ext ext = extensionOf(path);
  if (points_world.size() != labels.size())
    throw std::invalid_argument("writeScan: " + std::to_string(points_world.size()) + " points but " +
                                std::to_string(labels.size()) + " labels");
  for (std::size_t i = 0; i < points_world.size(); ++i)
    if (!points_world[i].allFinite()) throw std::invalid_argument("writeScan: point " + std::to_string(i) + " is not finite");
  const Eigen::Matrix3d R = sensor_pose_world.linear();
  const Eigen::Vector3d t = sensor_pose_world.translation();
  if (!R.allFinite() || !t.allFinite() || (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 ||
      R.determinant() < 0.0)
    throw std::invalid_argument("writeScan: the sensor pose is not a finite rigid transform");
  for (const auto& [k, v] : meta)
    if (!isWord(k) || v.find_first_of("\r\n") != std::string::npos)
      throw std::invalid_argument("writeScan: bad meta entry '" + k + "' (key a word, value one line)");
  Eigen::Quaterniond q(R);
  q.normalize();
  const std::size_t n = points_world.size();

  std::string content;
  if (ext == Ext::Ply) {
    std::vector<std::string> comments = {"ess scan, world frame, metres",
                                         "sensor_pose " + num(t.x()) + " " + num(t.y()) + " " + num(t.z()) + " " +
                                             num(q.x()) + " " + num(q.y()) + " " + num(q.z()) + " " + num(q.w()),
                                         "points " + std::to_string(n)};
    for (const auto& [k, v] : meta) comments.push_back("meta " + k + " " + v);
    content = detail::plyHeader(comments, {detail::plyXyzLabelVertices(n)});
  } else {
    std::vector<std::string> comments = {".PCD v0.7 - Point Cloud Data file format",
                                         "ess scan, world frame, metres; VIEWPOINT = sensor pose"};
    for (const auto& [k, v] : meta) comments.push_back("meta " + k + " " + v);
    content = detail::pcdXyzLabelHeader(comments, n,
                                        num(t.x()) + " " + num(t.y()) + " " + num(t.z()) + " " + num(q.w()) + " " +
                                            num(q.x()) + " " + num(q.y()) + " " + num(q.z()));
  }
  content.reserve(content.size() + 16 * n);
  detail::appendXyzLabelRecords(content, points_world, labels);
  writeFileAtomic(path, content);
}

void writeScan(const std::string& path, const ScanData& scan) {
  writeScan(path, scan.points_world, scan.labels, scan.sensor_pose_world, scan.meta);
}

ScanData readScan(const std::string& path) {
  const Ext ext = extensionOf(path);
  DataFile file(path);
  ScanData scan;
  const RecordLayout l = readHeader(path, ext, file, scan);
  if (l.rec > 0 && l.count <= file.availableFrom(l.data_offset) / l.rec) {  // else decodeRecords throws
    scan.points_world.resize(l.count);
    scan.labels.resize(l.count);
  }
  Eigen::Vector3f* pts = scan.points_world.data();
  std::int32_t* labels = scan.labels.data();
  detail::decodeRecords(file, l, true, [pts, labels](std::size_t i, const Eigen::Vector3f& p, std::int32_t label) {
    pts[i] = p;
    labels[i] = label;
  });
  return scan;
}

ScanPoints readScanPoints(const std::string& path, const std::function<bool(const Eigen::Vector3f&)>& keep) {
  const Ext ext = extensionOf(path);
  DataFile file(path);
  ScanData header;
  const RecordLayout l = readHeader(path, ext, file, header);
  ScanPoints out;
  out.sensor_pose_world = header.sensor_pose_world;
  out.points_in_file = l.count;
  const bool fits = l.rec > 0 && l.count <= file.availableFrom(l.data_offset) / l.rec;  // else decodeRecords throws
  if (!keep) {
    if (fits) out.points.resize(l.count);
    Eigen::Vector3f* pts = out.points.data();
    detail::decodeRecords(file, l, false, [pts](std::size_t i, const Eigen::Vector3f& p, std::int32_t) { pts[i] = p; });
  } else {
    detail::decodeRecords(file, l, false, [&](std::size_t, const Eigen::Vector3f& p, std::int32_t) {
      if (keep(p)) out.points.push_back(p);
    });
  }
  return out;
}

}  // namespace ess::io::legacy
