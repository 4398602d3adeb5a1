#pragma once
// The module's one PCD codec (private to ess::io): the header (fields, sizes, types, counts,
// WIDTH/HEIGHT/POINTS, VIEWPOINT, DATA, '#' comments), the point records (binary) or values
// (ascii), and the header writer. Clouds and scans read and write PCD through it.

#include "codec.hpp"

#include <functional>
#include <string>
#include <vector>

namespace ess::io::detail {

struct PcdHeader {
  std::vector<std::string> fields;
  std::vector<int> sizes, counts;  ///< counts: all 1 when the file has no COUNT line
  std::vector<char> types;
  long long width = -1, height = -1, points = -1;  ///< -1: absent
  std::vector<double> viewpoint;  ///< the VIEWPOINT numbers as written (empty: absent)
  int viewpoint_line = 0;
  std::string data;  ///< ascii, binary or binary_compressed
  int data_line = 0;
  std::vector<std::string> comments;  ///< the '#' lines, without the '#'
  std::size_t data_offset = 0;
};

/// Reads and checks a PCD header: known keywords, numbers where numbers belong, consistent
/// FIELDS/SIZE/TYPE/COUNT, a DATA line of ascii, binary or binary_compressed (the
/// readers of clouds and legacy scans refuse binary_compressed themselves). Throws ParseError with file and line.
PcdHeader readPcdHeader(DataFile& file);

/// The point records: x y z and the label (label, else object_id) located, each field's type
/// checked (ParseError for an unsupported one). Points: POINTS (0 when absent).
RecordLayout pcdRecords(const std::string& path, const PcdHeader& h);

/// ascii data: `on_point(i, values)` for each of the POINTS lines (every field's values in order).
void readPcdAscii(DataFile& file, const PcdHeader& h, const std::function<void(std::size_t, const std::vector<double>&)>& on_point);

/// The index of field `f`'s first value in a point's values (fields before it may have COUNT > 1).
std::size_t pcdValueIndex(const PcdHeader& h, std::size_t f);

/// A v0.7 header, FIELDS x y z label (F F F I, 4 bytes each), DATA binary, `count` points,
/// `comments` as '# ' lines first, VIEWPOINT `viewpoint` (tx ty tz qw qx qy qz).
std::string pcdXyzLabelHeader(const std::vector<std::string>& comments, std::size_t count, const std::string& viewpoint);

}  // namespace ess::io::detail
