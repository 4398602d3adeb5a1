#pragma once
// The module's one PLY codec (private to ess::io): the header (format, elements, properties,
// comments), the elements' items (ascii or binary little endian), the vertex records of point
// files, and the header writer. Meshes, clouds and scans read and write PLY through it.

#include "codec.hpp"

#include <functional>
#include <string>
#include <vector>

namespace ess::io::detail {

struct PlyProperty {
  std::string name;
  Ty type = Ty::Bad;        ///< scalar type, or the item type of a list
  Ty count_type = Ty::Bad;  ///< the length's type of a list; Ty::Bad for a scalar
  int line = 0;
  bool isList() const { return count_type != Ty::Bad; }
};

struct PlyElement {
  std::string name;
  std::size_t count = 0;
  std::vector<PlyProperty> props;
  int line = 0;
  int find(const std::string& n) const;
};

struct PlyComment {
  std::string text;  ///< what follows "comment"
  int line = 0;
};

struct PlyHeader {
  std::string format;  ///< ascii or binary_little_endian
  int format_line = 0, end_line = 0;
  std::vector<PlyElement> elements;
  std::vector<PlyComment> comments;
  std::size_t data_offset = 0;  ///< the first byte after end_header
};

/// Reads and checks a PLY header: magic, format (ascii or binary_little_endian), elements and
/// their properties (known types), end_header. Throws ParseError with the file and line.
PlyHeader readPlyHeader(DataFile& file);

/// Every item of every element, in file order: `on_item(element, item, values)`, values holding
/// the scalars in property order and, for a list, its length followed by its items.
void readPlyItems(DataFile& file, const PlyHeader& h,
                  const std::function<void(std::size_t, std::size_t, const std::vector<double>&)>& on_item);

/// The records of a binary file's first element, `vertex` (no list properties), with x y z and
/// the label (object_id, else label) located; nullptr-like (count 0, rec 0) checks are the
/// caller's. Throws ParseError when the first element is not vertex or has a list.
RecordLayout plyVertexRecords(const std::string& path, const PlyHeader& h);

/// An element to write: its name, item count and "property" lines ("float x", "list uchar int
/// vertex_indices").
struct PlyElementDecl {
  std::string name;
  std::size_t count = 0;
  std::vector<std::string> properties;
};

/// A binary_little_endian PLY header with `comments` (one line each) and `elements`.
std::string plyHeader(const std::vector<std::string>& comments, const std::vector<PlyElementDecl>& elements);

/// The x y z (float), object_id (int) vertex element of point files.
PlyElementDecl plyXyzLabelVertices(std::size_t count);

}  // namespace ess::io::detail
