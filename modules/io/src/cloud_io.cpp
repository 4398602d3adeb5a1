#include "ess/io/cloud_io.hpp"

#include "ess/common/error.hpp"
#include "pcd_codec.hpp"
#include "ply_codec.hpp"

namespace ess::io {
namespace {

// Binary point records (the scans' decoder): the points and their labels (-1 when none).
world::LabeledCloud readRecords(detail::DataFile& file, const detail::RecordLayout& l) {
  world::LabeledCloud c;
  if (l.rec > 0 && l.count <= file.availableFrom(l.data_offset) / l.rec) {  // else decodeRecords throws
    c.points.resize(l.count);
    c.labels.resize(l.count);
  }
  detail::decodeRecords(file, l, true, [&c](std::size_t i, const Eigen::Vector3f& p, std::int32_t label) {
    c.points[i] = p;
    c.labels[i] = label;
  });
  return c;
}

world::LabeledCloud readPcd(const std::string& path) {
  detail::DataFile file(path);
  const auto h = detail::readPcdHeader(file);
  const auto l = detail::pcdRecords(path, h);
  if (h.data == "binary") return readRecords(file, l);
  if (h.data != "ascii") throw ParseError(path, h.data_line, "unsupported PCD DATA '" + h.data + "' for a cloud (ascii or binary)");
  std::size_t vx = 0, vy = 0, vz = 0, vl = 0;
  bool has_label = false;
  for (std::size_t i = 0; i < h.fields.size(); ++i) {
    const std::size_t k = detail::pcdValueIndex(h, i);
    if (h.fields[i] == "x") vx = k;
    if (h.fields[i] == "y") vy = k;
    if (h.fields[i] == "z") vz = k;
    if ((h.fields[i] == "label" || h.fields[i] == "object_id") && !has_label) {
      vl = k;
      has_label = true;
    }
  }
  world::LabeledCloud c;
  c.points.reserve(l.count);
  c.labels.reserve(l.count);
  detail::readPcdAscii(file, h, [&](std::size_t, const std::vector<double>& v) {
    const Eigen::Vector3f p(static_cast<float>(v[vx]), static_cast<float>(v[vy]), static_cast<float>(v[vz]));
    if (!p.allFinite()) throw ParseError(path, 0, "PCD has a non-finite point");
    c.points.push_back(p);
    std::int32_t label = -1;
    if (has_label && !detail::wholeInt32(v[vl], label))  // a cast of 4e45 was undefined (found by fuzzing)
      throw ParseError(path, 0, "PCD label of point " + std::to_string(c.labels.size()) + " is not a 32-bit integer");
    c.labels.push_back(label);
  });
  return c;
}

world::LabeledCloud readCloudPly(const std::string& path) {
  detail::DataFile file(path);
  const auto h = detail::readPlyHeader(file);
  int vel = -1;
  for (std::size_t i = 0; i < h.elements.size(); ++i)
    if (h.elements[i].name == "vertex") vel = static_cast<int>(i);
  if (vel < 0) throw ParseError(path, h.end_line, "PLY vertex lacks x, y or z");
  const auto& ve = h.elements[static_cast<std::size_t>(vel)];
  for (const auto& p : ve.props)
    if (p.isList()) throw ParseError(path, p.line, "PLY vertex lists are not supported");
  if (ve.find("x") < 0 || ve.find("y") < 0 || ve.find("z") < 0) throw ParseError(path, ve.line, "PLY vertex lacks x, y or z");
  // Binary with the vertices first: the scans' record decoder.
  if (h.format == "binary_little_endian" && vel == 0) return readRecords(file, detail::plyVertexRecords(path, h));
  const int vx = ve.find("x"), vy = ve.find("y"), vz = ve.find("z");
  int vl = ve.find("object_id");
  if (vl < 0) vl = ve.find("label");
  world::LabeledCloud c;
  detail::readPlyItems(file, h, [&](std::size_t e, std::size_t, const std::vector<double>& vals) {
    if (e != static_cast<std::size_t>(vel)) return;
    const Eigen::Vector3f p(static_cast<float>(vals[vx]), static_cast<float>(vals[vy]), static_cast<float>(vals[vz]));
    if (!p.allFinite()) throw ParseError(path, 0, "PLY has a non-finite point");
    c.points.push_back(p);
    std::int32_t label = -1;
    if (vl >= 0 && !detail::wholeInt32(vals[vl], label))
      throw ParseError(path, 0, "PLY label of vertex " + std::to_string(c.labels.size()) + " is not a 32-bit integer");
    c.labels.push_back(label);
  });
  return c;
}

std::string withRecords(std::string header, const world::LabeledCloud& cloud) {
  detail::appendXyzLabelRecords(header, cloud.points, cloud.labels);
  return header;
}

}  // namespace

void writePcd(const std::string& path, const world::LabeledCloud& cloud) {
  detail::writeWhole(path, withRecords(detail::pcdXyzLabelHeader({".PCD v0.7 - Point Cloud Data file format"}, cloud.size(),
                                                                 "0 0 0 1 0 0 0"),
                                       cloud));
}

void writeCloudPly(const std::string& path, const world::LabeledCloud& cloud) {
  detail::writeWhole(path, withRecords(detail::plyHeader({"ess labelled cloud, metres"},
                                                         {detail::plyXyzLabelVertices(cloud.size())}),
                                       cloud));
}

world::LabeledCloud readCloud(const std::string& path) {
  const auto dot = path.find_last_of('.');
  const std::string ext = dot == std::string::npos ? "" : path.substr(dot + 1);
  if (ext == "pcd" || ext == "PCD") return readPcd(path);
  if (ext == "ply" || ext == "PLY") return readCloudPly(path);
  throw IoError(path + ": unknown point-cloud format (expected .pcd or .ply)");
}

}  // namespace ess::io
