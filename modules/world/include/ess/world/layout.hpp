#pragma once
// The layout file of the thesis's Fig. A.3: one object a row, metres and radians.

#include <Eigen/Core>
#include <istream>
#include <ostream>
#include <string>
#include <vector>

namespace ess::world {

/// One layout row.
struct LayoutObject {
  std::string name;                         ///< "Node name", unique
  Eigen::Vector3d xyz{Eigen::Vector3d::Zero()};  ///< position, m
  Eigen::Vector3d rpy{Eigen::Vector3d::Zero()};  ///< RX, RY, RZ, rad (R = Rz Ry Rx)
  std::string filename;                     ///< template name (file stem, or a file name)
  int line = 0;                             ///< 1-based line in the source file (0: generated)
};

struct Layout {
  std::vector<LayoutObject> objects;
  /// Index of the object named `name`, or -1.
  int find(const std::string& name) const;
};

/// Parses a layout. The first non-empty, non-comment line must be the header
/// `Node name  X  Y  Z  RX  RY  RZ  Filename` (units in brackets allowed). Columns are separated by
/// tabs, or by runs of spaces when a row has no tab. Lines starting with '#' are comments.
/// Throws ess::ParseError naming `source` and the line for: a wrong column count, a non-number, a
/// non-finite number, a duplicate name, an empty name or filename.
Layout parseLayout(std::istream& in, const std::string& source);

/// Writes a layout in the Fig. A.3 format (tab separated, header with units).
void writeLayout(std::ostream& out, const Layout& layout);

/// Template stem of a Filename entry: strips a directory and a .obj/.ply extension.
std::string templateStem(const std::string& filename);

}  // namespace ess::world
