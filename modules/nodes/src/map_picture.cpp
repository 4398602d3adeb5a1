#include "ess/nodes/map_picture.hpp"

#include "ess/io/fs.hpp"
#include "ess/io/sps_csv.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>

namespace ess::nodes {

MapPicture::MapPicture(const world::Scene& scene, std::vector<Eigen::Vector2d> sps, double px_per_m)
    : scene_(scene), sps_(std::move(sps)), ppm_(px_per_m) {}

void MapPicture::update(const std::string& path, double t_s, const Eigen::Isometry3d& pose) {
  const auto& h = scene_.hall;
  const Eigen::Vector2d p = pose.translation().head<2>();
  if (trail_.empty() || (trail_.back() - p).norm() > 0.05) trail_.push_back(p);
  const int W = static_cast<int>(std::ceil((h.x_max_m - h.x_min_m) * ppm_)) + 1;
  const int H = static_cast<int>(std::ceil((h.y_max_m - h.y_min_m) * ppm_)) + 1 + 24;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  auto px = [&](const Eigen::Vector2d& q) {
    return cv::Point(static_cast<int>(std::lround((q.x() - h.x_min_m) * ppm_)), 24 + static_cast<int>(std::lround((h.y_max_m - q.y()) * ppm_)));
  };
  for (const auto& o : scene_.objects) {
    std::vector<cv::Point> poly;
    for (const auto& q : o.footprint) poly.push_back(px(q));
    if (poly.size() >= 3) cv::fillConvexPoly(img, poly, cv::Scalar(150, 150, 150), cv::LINE_AA);
  }
  for (const auto& c : h.pillars) {
    const double s = 0.5 * h.pillar_size_m;
    cv::rectangle(img, px(c + Eigen::Vector2d(-s, s)), px(c + Eigen::Vector2d(s, -s)), cv::Scalar(60, 60, 60), cv::FILLED);
  }
  for (std::size_t i = 1; i < trail_.size(); ++i) cv::line(img, px(trail_[i - 1]), px(trail_[i]), cv::Scalar(255, 120, 0), 2, cv::LINE_AA);
  for (std::size_t i = 0; i < sps_.size(); ++i) {
    cv::circle(img, px(sps_[i]), 5, cv::Scalar(0, 0, 220), cv::FILLED, cv::LINE_AA);
    cv::putText(img, std::to_string(i + 1), px(sps_[i]) + cv::Point(6, -6), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 160), 1, cv::LINE_AA);
  }
  const double yaw = std::atan2(pose.linear()(1, 0), pose.linear()(0, 0));
  const int r = std::max(3, static_cast<int>(0.45 * ppm_));
  cv::circle(img, px(p), r, cv::Scalar(0, 160, 0), 2, cv::LINE_AA);
  cv::line(img, px(p), px(p + 0.6 * Eigen::Vector2d(std::cos(yaw), std::sin(yaw))), cv::Scalar(0, 160, 0), 2, cv::LINE_AA);
  char label[160];
  std::snprintf(label, sizeof label, "t = %.1f s   robot (%.2f, %.2f) m, %.0f deg   SPs %zu", t_s, p.x(), p.y(), yaw * 180 / M_PI, sps_.size());
  cv::putText(img, label, cv::Point(6, 17), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  std::vector<std::uint8_t> png;
  cv::imencode(".png", img, png);
  io::writeFileAtomic(path, std::string(png.begin(), png.end()));
}

std::vector<Eigen::Vector2d> readSpsCsv(const std::string& path) {
  std::vector<Eigen::Vector2d> out;
  for (const auto& row : io::readSpsCsv(path)) out.push_back(row.xy);
  return out;
}

}  // namespace ess::nodes
