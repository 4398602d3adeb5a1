#include "ess/io/mesh_io.hpp"

#include "ess/common/error.hpp"
#include "ply_codec.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace ess::io {
namespace {

std::string lowerExt(const std::string& path) {
  const auto dot = path.find_last_of('.');
  if (dot == std::string::npos) return "";
  std::string e = path.substr(dot + 1);
  for (auto& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

world::Mesh readObj(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError(path + ": cannot open");
  world::Mesh m;
  std::string line;
  int line_no = 0;
  std::vector<int> poly;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    std::string kw;
    s >> kw;
    if (kw == "v") {
      Eigen::Vector3d v;
      std::string tok[3];
      if (!(s >> tok[0] >> tok[1] >> tok[2])) throw ParseError(path, line_no, "vertex needs x y z");
      for (int k = 0; k < 3; ++k) {
        char* end = nullptr;
        v[k] = std::strtod(tok[k].c_str(), &end);
        if (end == tok[k].c_str() || *end != '\0')
          throw ParseError(path, line_no, "vertex coordinate '" + tok[k] + "' is not a number");
        if (!std::isfinite(v[k])) throw ParseError(path, line_no, "vertex coordinate is not finite");
      }
      m.vertices.push_back(v);
    } else if (kw == "f") {
      poly.clear();
      std::string tok;
      while (s >> tok) {
        // v, v/vt, v//vn, v/vt/vn; negative = relative to the end
        const std::string first = tok.substr(0, tok.find('/'));
        char* end = nullptr;
        const long idx = std::strtol(first.c_str(), &end, 10);
        if (end == first.c_str() || *end != '\0' || idx == 0)
          throw ParseError(path, line_no, "bad face index '" + tok + "'");
        const long resolved = idx > 0 ? idx - 1 : static_cast<long>(m.vertices.size()) + idx;
        if (resolved < 0 || resolved >= static_cast<long>(m.vertices.size()))
          throw ParseError(path, line_no, "face index " + std::to_string(idx) + " refers to a missing vertex");
        poly.push_back(static_cast<int>(resolved));
      }
      if (poly.size() < 3) throw ParseError(path, line_no, "face needs at least 3 vertices");
      for (std::size_t k = 1; k + 1 < poly.size(); ++k) m.faces.emplace_back(poly[0], poly[k], poly[k + 1]);
    }
    // vt, vn, o, g, s, usemtl, mtllib, l: not geometry we need
  }
  return m;
}

world::Mesh readPlyMesh(const std::string& path) {
  detail::DataFile file(path);
  const auto h = detail::readPlyHeader(file);
  world::Mesh m;
  int vx = -1, vy = -1, vz = -1, fi = -1;
  std::size_t vertex_el = static_cast<std::size_t>(-1), face_el = static_cast<std::size_t>(-1);
  const auto& els = h.elements;
  for (std::size_t i = 0; i < els.size(); ++i) {
    if (els[i].name == "vertex") {
      vertex_el = i;
      vx = els[i].find("x"); vy = els[i].find("y"); vz = els[i].find("z");
      if (vx < 0 || vy < 0 || vz < 0) throw ParseError(path, els[i].line, "PLY vertex lacks x, y or z");
    } else if (els[i].name == "face") {
      face_el = i;
      fi = els[i].find("vertex_indices");
      if (fi < 0) fi = els[i].find("vertex_index");
      if (fi < 0) throw ParseError(path, els[i].line, "PLY face lacks vertex_indices");
      // A scalar there was read as the index count: 1.8e9 indices (found by fuzzing).
      if (!els[i].props[static_cast<std::size_t>(fi)].isList())
        throw ParseError(path, els[i].props[static_cast<std::size_t>(fi)].line, "PLY face's vertex indices must be a list");
    }
  }
  detail::readPlyItems(file, h, [&](std::size_t e, std::size_t, const std::vector<double>& vals) {
    // Values are flattened: compute the offset of each property (lists expand).
    auto offsetOf = [&](std::size_t el, int prop) {
      std::size_t off = 0;
      for (int p = 0; p < prop; ++p) {
        if (!els[el].props[p].isList()) ++off;
        else off += 1 + static_cast<std::size_t>(vals[off]);
      }
      return off;
    };
    if (e == vertex_el) {
      const Eigen::Vector3d v(vals[offsetOf(e, vx)], vals[offsetOf(e, vy)], vals[offsetOf(e, vz)]);
      if (!v.allFinite()) throw ParseError(path, 0, "non-finite vertex " + std::to_string(m.vertices.size()));
      m.vertices.push_back(v);
    } else if (e == face_el) {
      const std::size_t off = offsetOf(e, fi);
      const auto n = static_cast<std::size_t>(vals[off]);  // a list's length: a whole number in [0, 1000], readPlyItems checked it
      if (n < 3) throw ParseError(path, 0, "face with fewer than 3 vertices");
      if (off + 1 + n > vals.size()) throw ParseError(path, 0, "face " + std::to_string(m.faces.size()) + " is shorter than its length");
      std::vector<std::int32_t> idx(n);
      for (std::size_t k = 0; k < n; ++k)  // a float index of 1e20 was cast to int (undefined)
        if (!detail::wholeInt32(vals[off + 1 + k], idx[k]))
          throw ParseError(path, 0, "face " + std::to_string(m.faces.size()) + ": a vertex index that is not a 32-bit integer");
      for (std::size_t k = 1; k + 1 < n; ++k) m.faces.emplace_back(idx[0], idx[k], idx[k + 1]);
    }
  });
  return m;
}

}  // namespace

world::Mesh readMesh(const std::string& path, std::size_t* dropped_faces) {
  const std::string ext = lowerExt(path);
  world::Mesh m;
  if (ext == "obj") m = readObj(path);
  else if (ext == "ply") m = readPlyMesh(path);
  else throw IoError(path + ": unknown mesh format (expected .obj or .ply)");
  const auto report = world::cleanMesh(m);
  if (report.non_finite_vertices) throw ParseError(path, 0, "mesh has non-finite vertices");
  if (report.out_of_range_faces)
    throw ParseError(path, 0, std::to_string(report.out_of_range_faces) + " faces index missing vertices");
  if (m.empty()) throw ParseError(path, 0, "mesh has no usable triangle");
  if (dropped_faces) *dropped_faces = report.degenerate_faces_dropped;
  return m;
}

void writeObj(const std::string& path, const world::Mesh& mesh, const std::string& comment) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw IoError(path + ": cannot write");
  if (!comment.empty()) std::fprintf(f, "# %s\n", comment.c_str());
  std::fprintf(f, "# %zu vertices, %zu triangles, metres\n", mesh.vertices.size(), mesh.faces.size());
  for (const auto& v : mesh.vertices) {
    auto z = [](double x) { return std::fabs(x) < 5e-7 ? 0.0 : x; };  // no "-0.000000"
    std::fprintf(f, "v %.6f %.6f %.6f\n", z(v.x()), z(v.y()), z(v.z()));
  }
  for (const auto& t : mesh.faces) std::fprintf(f, "f %d %d %d\n", t[0] + 1, t[1] + 1, t[2] + 1);
  const bool ok = std::ferror(f) == 0;
  if (std::fclose(f) != 0 || !ok) throw IoError(path + ": write failed");
}

void writePly(const std::string& path, const world::Mesh& mesh, const std::vector<std::int32_t>* labels) {
  detail::PlyElementDecl faces{"face", mesh.faces.size(), {"list uchar int vertex_indices"}};
  if (labels) faces.properties.push_back("int object_id");
  std::string out = detail::plyHeader({"ess world mesh, metres"},
                                      {{"vertex", mesh.vertices.size(), {"float x", "float y", "float z"}}, faces});
  const std::size_t vrec = 12, frec = 1 + 12 + (labels ? 4 : 0);
  std::size_t at = out.size();
  out.resize(at + vrec * mesh.vertices.size() + frec * mesh.faces.size());
  for (const auto& v : mesh.vertices) {
    const float xyz[3] = {static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z())};
    std::memcpy(&out[at], xyz, vrec);
    at += vrec;
  }
  for (std::size_t i = 0; i < mesh.faces.size(); ++i, at += frec) {
    out[at] = 3;
    std::memcpy(&out[at + 1], mesh.faces[i].data(), 12);
    if (labels) std::memcpy(&out[at + 13], &(*labels)[i], 4);
  }
  detail::writeWhole(path, out);
}

}  // namespace ess::io
