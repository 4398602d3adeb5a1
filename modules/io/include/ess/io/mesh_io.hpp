#pragma once
// Mesh files: Wavefront OBJ (the thesis's template format) and PLY (ASCII or binary).

#include "ess/world/mesh.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace ess::io {

/// Reads an OBJ or PLY mesh (by extension). Polygons are fan-triangulated, degenerate faces are
/// dropped (their count is returned in `dropped_faces`). Throws ess::ParseError (file and line)
/// for malformed content, a face index out of range, a non-finite vertex or an empty mesh, and
/// ess::IoError when the file cannot be opened.
world::Mesh readMesh(const std::string& path, std::size_t* dropped_faces = nullptr);

/// Writes an OBJ (ASCII, 1e-6 m precision).
void writeObj(const std::string& path, const world::Mesh& mesh, const std::string& comment = "");
/// Writes a binary little-endian PLY; `face_labels` (optional, one per face) adds an int
/// property `object_id` to each face.
void writePly(const std::string& path, const world::Mesh& mesh,
              const std::vector<std::int32_t>* face_labels = nullptr);

}  // namespace ess::io
