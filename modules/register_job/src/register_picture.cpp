// links.png: the prior's floor plan (hall, pillars, object footprints), the scans at their
// registered x-y, the links coloured by status (as Cyclone's "link map").
#include "ess/register_job/register_job.hpp"

#include "ess/common/error.hpp"
#include "ess/draw/text.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace ess::regjob {

void drawLinks(const std::string& path, const RegisterJobResult& r) {
  using registration::LinkStatus;
  const auto& hall = r.prior->hall;
  const double w_m = hall.x_max_m - hall.x_min_m, h_m = hall.y_max_m - hall.y_min_m;
  const double ppm = std::clamp(1100.0 / std::max(w_m, 1.0), 5.0, 80.0);
  const int margin = 30, top = 60;
  const int W = static_cast<int>(w_m * ppm) + 2 * margin, H = static_cast<int>(h_m * ppm) + top + margin + 30;
  cv::Mat img(H, std::max(W, 500), CV_8UC3, cv::Scalar(255, 255, 255));
  auto px = [&](double x, double y) {
    return cv::Point(margin + static_cast<int>(std::lround((x - hall.x_min_m) * ppm)),
                     top + static_cast<int>(std::lround((hall.y_max_m - y) * ppm)));
  };
  const cv::Scalar black(0, 0, 0), grey(150, 150, 150), light(215, 215, 215);
  cv::rectangle(img, px(hall.x_min_m, hall.y_max_m), px(hall.x_max_m, hall.y_min_m), black, 1);
  for (const auto& p : hall.pillars) {
    const double hs = 0.5 * hall.pillar_size_m;
    cv::rectangle(img, px(p.x() - hs, p.y() + hs), px(p.x() + hs, p.y() - hs), grey, cv::FILLED);
  }
  for (const auto& o : r.prior->objects) {
    std::vector<cv::Point> poly;
    for (const auto& p : o.footprint) poly.push_back(px(p.x(), p.y()));
    if (poly.size() >= 3) cv::polylines(img, poly, true, light, 1, cv::LINE_AA);
  }
  const auto& R = r.result;
  auto colour = [](LinkStatus s) {
    switch (s) {
      case LinkStatus::Ok: return cv::Scalar(40, 160, 40);
      case LinkStatus::Weak: return cv::Scalar(0, 150, 255);
      case LinkStatus::Failed: return cv::Scalar(30, 30, 220);
      case LinkStatus::Degenerate: return cv::Scalar(200, 0, 200);
    }
    return cv::Scalar(0, 0, 0);
  };
  auto where = [&](std::size_t k) {
    const auto& t = R.scans[k].pose.translation();
    return px(t.x(), t.y());
  };
  for (const auto& l : R.links)
    cv::line(img, where(l.from), where(l.to), colour(l.status), l.status == LinkStatus::Ok ? 2 : 1, cv::LINE_AA);
  for (std::size_t k = 0; k < R.scans.size(); ++k) {
    const bool ok = R.scans[k].status == registration::ScanStatus::Registered;
    cv::circle(img, where(k), 5, ok ? cv::Scalar(200, 90, 0) : cv::Scalar(30, 30, 220), cv::FILLED, cv::LINE_AA);
    cv::putText(img, std::to_string(k + 1), where(k) + cv::Point(6, -6), cv::FONT_HERSHEY_SIMPLEX, 0.4, black, 1, cv::LINE_AA);
  }
  const std::string title = "Registration: " + std::to_string(R.registered()) + " of " + std::to_string(R.scans.size()) +
                            " scans registered, " + std::to_string(R.links.size()) + " links";
  draw::drawTitle(img, title, {margin, 30});
  cv::putText(img, "links: green ok, orange weak, red failed, magenta degenerate; scans numbered in file order",
              {margin, H - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.4, grey, 1, cv::LINE_AA);
  if (!cv::imwrite(path, img)) throw IoError(path + ": cannot write the picture");
}

}  // namespace ess::regjob
