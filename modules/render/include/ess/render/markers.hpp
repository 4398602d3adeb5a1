#pragma once
// AprilTag markers placed in the hall (thesis Sec. 5.3.2: markers for localization), as
// params/markers/*.ini says, and their tag36h11 bitmaps.

#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

namespace ess::render {

/// One marker. Its frame: origin at the tag's centre, +z the normal out of the printed face,
/// +x to the right and +y up as one reads the tag facing it.
struct Marker {
  std::string name;
  int id = 0;                 ///< tag36h11 id, 0..586
  double size_m = 0.16;       ///< edge of the black square (AprilTag's "tag size")
  Eigen::Isometry3d pose{Eigen::Isometry3d::Identity()};  ///< marker -> world
};

/// A marker on a vertical surface at centre (x, y, z) whose face looks toward yaw_deg (the
/// normal in the x-y plane), tag "up" = world +z.
Eigen::Isometry3d wallMarkerPose(double x_m, double y_m, double z_m, double yaw_deg);

/// Every section of the file is a marker: family (tag36h11 only), id, size_m, x_m, y_m, z_m,
/// yaw_deg (the face's direction), optional pitch_deg (tilt of the face, up positive).
/// Throws ess::ParseError naming the file, section and key.
std::vector<Marker> readMarkerFile(const std::string& path);
/// readMarkerFile on `path` when it is a file, or on every *.ini in it (sorted) when a directory.
std::vector<Marker> readMarkers(const std::string& path);

/// The tag36h11 bitmap of `id` including its white border: 10 x 10 cells (the black square is
/// the inner 8 x 8), row-major, 0 black / 255 white, row 0 at the top. Throws on a bad id.
std::vector<std::uint8_t> tag36h11Bitmap(int id, int& cells);

/// A detected tag and its pose in the camera frame (x right, y down, z forward).
struct TagDetection {
  int id = -1;
  int hamming = 0;
  double decision_margin = 0.0;
  Eigen::Vector2d center_px{Eigen::Vector2d::Zero()};
  Eigen::Isometry3d tag_in_camera{Eigen::Isometry3d::Identity()};  ///< AprilTag's tag frame
  double pose_error = 0.0;
};

/// AprilTag tag36h11 detection on an 8-bit grey image (row-major, no padding) and the pose of
/// each tag of edge `tag_size_m` with the pinhole intrinsics.
std::vector<TagDetection> detectTag36h11(const std::vector<std::uint8_t>& gray, int width, int height, double fx, double fy,
                                         double cx, double cy, double tag_size_m);

}  // namespace ess::render
