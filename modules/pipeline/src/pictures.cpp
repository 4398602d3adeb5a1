#include "ess/pipeline/pictures.hpp"

#include "ess/common/error.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <map>

namespace ess::pipeline {
namespace {

cv::Scalar categoryColor(const std::string& c) {
  static const std::map<std::string, cv::Scalar> colors = {
      {"manipulator", {0, 110, 255}},      {"car_body_holder", {200, 60, 160}},
      {"type_tag_reader", {0, 200, 200}},  {"lifter", {40, 170, 40}},
      {"filtration_station", {160, 120, 0}}, {"conveyor", {120, 60, 200}},
      {"cable_channel", {90, 90, 90}},    {"closet", {180, 140, 90}},
      {"cabinet", {140, 100, 60}}};
  const auto it = colors.find(c);
  return it == colors.end() ? cv::Scalar(60, 160, 220) : it->second;
}

}  // namespace

void drawProjectionPicture(const std::string& path, const world::Grid2D& grid, const world::Scene& scene,
                           const std::string& title) {
  const int scale = grid.width < 800 ? 2 : 1;
  const int margin_top = 40, margin_bottom = 70, margin_side = 20;
  const int W = grid.width * scale + 2 * margin_side, H = grid.height * scale + margin_top + margin_bottom;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  auto toPx = [&](const Eigen::Vector2d& p) {
    const double u = (p.x() - grid.origin.x()) / grid.resolution * scale + margin_side;
    const double v = margin_top + (grid.height - (p.y() - grid.origin.y()) / grid.resolution) * scale;
    return cv::Point(static_cast<int>(std::lround(u)), static_cast<int>(std::lround(v)));
  };
  for (int j = 0; j < grid.height; ++j)
    for (int i = 0; i < grid.width; ++i)
      if (grid.at(i, j))
        cv::rectangle(img, cv::Rect(margin_side + i * scale, margin_top + (grid.height - 1 - j) * scale, scale, scale),
                      cv::Scalar(110, 40, 20), cv::FILLED);
  for (const auto& o : scene.objects) {
    std::vector<cv::Point> poly;
    for (const auto& p : o.footprint) poly.push_back(toPx(p));
    if (poly.size() >= 3) cv::polylines(img, poly, true, categoryColor(o.category), 1, cv::LINE_AA);
  }
  const auto start = toPx(scene.hall.start_xy);
  cv::circle(img, start, 6, cv::Scalar(0, 0, 230), 2, cv::LINE_AA);
  cv::putText(img, "start", start + cv::Point(8, -6), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 230), 1, cv::LINE_AA);
  cv::putText(img, title, {margin_side, 26}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  // Scale bar: 5 m.
  const int bar = static_cast<int>(std::lround(5.0 / grid.resolution * scale));
  const int by = H - margin_bottom + 25;
  cv::line(img, {margin_side, by}, {margin_side + bar, by}, cv::Scalar(0, 0, 0), 3);
  cv::putText(img, "5 m", {margin_side + bar + 6, by + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  // Legend.
  int lx = margin_side + bar + 60;
  auto legend = [&](const std::string& label, cv::Scalar c) {
    cv::rectangle(img, cv::Rect(lx, by - 7, 12, 12), c, cv::FILLED);
    cv::putText(img, label, {lx + 16, by + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    lx += 16 + static_cast<int>(label.size()) * 8 + 14;
  };
  legend("occupied 0.1-0.9 m", cv::Scalar(110, 40, 20));
  legend("manipulator", categoryColor("manipulator"));
  legend("car body holder", categoryColor("car_body_holder"));
  legend("lifter", categoryColor("lifter"));
  legend("other object", categoryColor(""));
  cv::putText(img, "+x right, +y up; outlines: object footprints", {margin_side, by + 28},
              cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(80, 80, 80), 1, cv::LINE_AA);
  if (!cv::imwrite(path, img)) throw IoError(path + ": cannot write PNG");
}

}  // namespace ess::pipeline
