// The check report's pictures (Fig. 3.11, 4.4, 4.17, 4.18, 4.19).
#include "ess/check_job/check_pictures.hpp"

#include "ess/common/error.hpp"
#include "ess/draw/text.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace ess::checkjob {
namespace {

const cv::Scalar kBlack(0, 0, 0), kGrey(150, 150, 150), kLight(215, 215, 215);
// The width a picture needs for its title at `scale` with 20 px margins: map pictures of small
// worlds are widened to it rather than shrinking their titles.
int widthFor(const std::string& title, double scale) { return draw::fitText(title, 1 << 20, scale).width_px + 40; }

void text(cv::Mat& img, const std::string& s, cv::Point p, double scale = 0.45, cv::Scalar c = kBlack) {
  cv::putText(img, s, p, cv::FONT_HERSHEY_SIMPLEX, scale, c, 1, cv::LINE_AA);
}

void writePng(const std::string& path, const cv::Mat& img) {
  if (!cv::imwrite(path, img)) throw IoError(path + ": cannot write the picture");
}

// Diverging blue - white - red for v in [-1, 1] (BGR).
cv::Scalar diverging(double v) {
  v = std::clamp(v, -1.0, 1.0);
  if (v < 0) return cv::Scalar(255, 255 * (1 + v), 255 * (1 + v));
  return cv::Scalar(255 * (1 - v), 255 * (1 - v), 255);
}

// Jet-like for t in [0, 1].
cv::Scalar jet(double t) {
  t = std::clamp(t, 0.0, 1.0);
  const double r = std::clamp(1.5 - std::abs(4 * t - 3), 0.0, 1.0);
  const double g = std::clamp(1.5 - std::abs(4 * t - 2), 0.0, 1.0);
  const double b = std::clamp(1.5 - std::abs(4 * t - 1), 0.0, 1.0);
  return cv::Scalar(255 * b, 255 * g, 255 * r);
}

struct MapFrame {
  world::HallConfig hall;
  double ppm;  // pixels per metre
  int x0, y0;  // top-left pixel of the hall
  cv::Point px(double x, double y) const {
    return {x0 + static_cast<int>(std::lround((x - hall.x_min_m) * ppm)),
            y0 + static_cast<int>(std::lround((hall.y_max_m - y) * ppm))};
  }
  int w() const { return static_cast<int>(std::lround((hall.x_max_m - hall.x_min_m) * ppm)); }
  int h() const { return static_cast<int>(std::lround((hall.y_max_m - hall.y_min_m) * ppm)); }
};

void drawHall(cv::Mat& img, const MapFrame& f, const world::Scene& scene) {
  cv::rectangle(img, f.px(f.hall.x_min_m, f.hall.y_max_m), f.px(f.hall.x_max_m, f.hall.y_min_m), kBlack, 1);
  for (const auto& p : f.hall.pillars) {
    const double h = 0.5 * f.hall.pillar_size_m;
    cv::rectangle(img, f.px(p.x() - h, p.y() + h), f.px(p.x() + h, p.y() - h), kGrey, cv::FILLED);
  }
  for (const auto& o : scene.objects) {
    std::vector<cv::Point> poly;
    for (const auto& p : o.footprint) poly.push_back(f.px(p.x(), p.y()));
    if (poly.size() >= 3) cv::polylines(img, poly, true, kLight, 1, cv::LINE_AA);
  }
}

void colourBar(cv::Mat& img, cv::Point at, int w, int h, const std::string& lo, const std::string& mid,
               const std::string& hi, bool div) {
  for (int i = 0; i < w; ++i) {
    const double t = static_cast<double>(i) / (w - 1);
    cv::line(img, {at.x + i, at.y}, {at.x + i, at.y + h}, div ? diverging(2 * t - 1) : jet(t));
  }
  cv::rectangle(img, at, {at.x + w, at.y + h}, kBlack, 1);
  text(img, lo, {at.x - 10, at.y + h + 15}, 0.4);
  if (!mid.empty()) text(img, mid, {at.x + w / 2 - 10, at.y + h + 15}, 0.4);
  text(img, hi, {at.x + w - 25, at.y + h + 15}, 0.4);
}

}  // namespace

void drawErrorMap(const std::string& path, const CheckJobResult& r) {
  const world::Scene& scene = *r.prior;
  const auto& res = r.objects;
  const bool truth = r.have_truth;
  MapFrame f{scene.hall, 14.0, 20, 60};
  const char* names[3] = {"x", "y", "yaw"};
  const double scales[3] = {0.02, 0.02, 0.02};
  const std::string what = truth ? "error (estimate - truth)" : "estimated offset";
  std::string titles[3];
  for (int c = 0; c < 3; ++c)
    titles[c] = std::string(names[c]) + " " + what + (c == 2 ? ", rad" : ", m") + "; squares: shifted" +
                (truth ? " (truth)" : " (estimate)") + ", grey x: not enough data, red: missing, magenta: unexpected";
  const int pw = std::max(f.w() + 40, widthFor(titles[2], 0.5)), ph = f.h() + 110;
  cv::Mat img(ph * 3 + 20, pw, CV_8UC3, cv::Scalar(255, 255, 255));
  for (int c = 0; c < 3; ++c) {
    MapFrame g = f;
    g.y0 = f.y0 + c * ph;
    drawHall(img, g, scene);
    draw::drawTitle(img, titles[c], {20, g.y0 - 25}, 0.5);
    for (std::size_t i = 0; i < res.size() && i < scene.objects.size(); ++i) {
      const auto& o = res[i];
      const cv::Point p = g.px(scene.objects[i].pose.translation().x(), scene.objects[i].pose.translation().y());
      const check::TruthOffset* t = r.truthOf(o.name);
      if (o.status == check::ObjectStatus::Missing) {
        std::vector<cv::Point> poly;
        for (const auto& q : scene.objects[i].footprint) poly.push_back(g.px(q.x(), q.y()));
        if (poly.size() >= 3) cv::polylines(img, poly, true, cv::Scalar(0, 0, 220), 2, cv::LINE_AA);
        cv::drawMarker(img, p, cv::Scalar(0, 0, 220), cv::MARKER_TILTED_CROSS, 12, 2);
        continue;
      }
      if (o.status != check::ObjectStatus::Ok) {
        cv::drawMarker(img, p, kGrey, cv::MARKER_TILTED_CROSS, 10, 2);
        continue;
      }
      double v = c == 0 ? o.dx_m : c == 1 ? o.dy_m : o.dyaw_rad;
      if (t) v -= c == 0 ? t->dx_m : c == 1 ? t->dy_m : t->dyaw_rad;
      const bool shifted = t ? t->shifted : r.shifted(o);
      const cv::Scalar col = diverging(v / scales[c]);
      if (shifted) {
        cv::rectangle(img, p - cv::Point(6, 6), p + cv::Point(6, 6), col, cv::FILLED);
        cv::rectangle(img, p - cv::Point(6, 6), p + cv::Point(6, 6), kBlack, 1);
      } else {
        cv::circle(img, p, 5, col, cv::FILLED, cv::LINE_AA);
        cv::circle(img, p, 5, kBlack, 1, cv::LINE_AA);
      }
    }
    // Unexpected equipment: its footprint outline and id.
    for (const auto& u : r.unexpected) {
      std::vector<cv::Point> poly;
      for (const auto& q : u.hull) poly.push_back(g.px(q.x(), q.y()));
      const cv::Scalar magenta(200, 0, 200);
      if (poly.size() >= 3) cv::fillPoly(img, std::vector<std::vector<cv::Point>>{poly}, magenta, cv::LINE_AA);
      const cv::Point at = g.px(u.centre.x(), u.centre.y());
      cv::circle(img, at, 7, magenta, 2, cv::LINE_AA);
      text(img, "U" + std::to_string(u.id), at + cv::Point(8, -6), 0.4, magenta);
    }
    colourBar(img, {40, g.y0 + g.h() + 20}, 300, 14, c == 2 ? "-0.02" : "-2 cm", "0", c == 2 ? "+0.02" : "+2 cm", true);
  }
  writePng(path, img);
}

void drawErrorScatter(const std::string& path, const CheckJobResult& result) {
  const auto& res = result.objects;
  const bool truth = result.have_truth;
  const int W = 1000, H = 560, L = 80, R = 30, T = 60, B = 70;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  const double ymax = 0.05;
  const std::size_t n = std::max<std::size_t>(1, res.size());
  auto P = [&](double i, double y) {
    y = std::clamp(y, -ymax, ymax);
    return cv::Point(L + static_cast<int>(i / static_cast<double>(n) * (W - L - R)),
                     T + static_cast<int>((ymax - y) / (2 * ymax) * (H - T - B)));
  };
  cv::rectangle(img, {L, T}, {W - R, H - B}, kBlack, 1);
  for (double y : {-0.05, -0.04, -0.03, -0.02, -0.01, 0.0, 0.01, 0.02, 0.03, 0.04, 0.05}) {
    const auto p = P(0, y);
    const bool key = std::abs(std::abs(y) - 0.01) < 1e-9 || std::abs(std::abs(y) - 0.02) < 1e-9;
    cv::line(img, {L, p.y}, {W - R, p.y}, key ? (std::abs(y) < 0.015 ? cv::Scalar(0, 160, 0) : cv::Scalar(0, 0, 200)) : kLight,
             key ? 2 : 1);
    char b[16];
    std::snprintf(b, sizeof b, "%+.2f", y);
    text(img, b, {L - 60, p.y + 5});
  }
  for (std::size_t i = 0; i < res.size(); ++i) {
    const auto& r = res[i];
    if (r.status != check::ObjectStatus::Ok) {
      cv::drawMarker(img, P(static_cast<double>(i) + 0.5, 0), kGrey, cv::MARKER_TILTED_CROSS, 7, 1);
      continue;
    }
    double ex = r.dx_m, ey = r.dy_m;
    bool shifted = false;
    if (const check::TruthOffset* t = result.truthOf(r.name)) {
      ex -= t->dx_m;
      ey -= t->dy_m;
      shifted = t->shifted;
    }
    const cv::Point px = P(static_cast<double>(i) + 0.5, ex), py = P(static_cast<double>(i) + 0.5, ey);
    if (shifted) {
      cv::rectangle(img, px - cv::Point(3, 3), px + cv::Point(3, 3), cv::Scalar(200, 80, 0), cv::FILLED);
      cv::rectangle(img, py - cv::Point(3, 3), py + cv::Point(3, 3), cv::Scalar(0, 120, 255), cv::FILLED);
    } else {
      cv::circle(img, px, 3, cv::Scalar(200, 80, 0), cv::FILLED, cv::LINE_AA);
      cv::circle(img, py, 3, cv::Scalar(0, 120, 255), cv::FILLED, cv::LINE_AA);
    }
  }
  draw::drawTitle(img, std::string(truth ? "x-y error (estimate - truth)" : "estimated x-y offset") +
                           " per object, m (clipped at +-5 cm)",
                  {20, 25}, 0.55);
  draw::drawTitle(img, "blue: x, orange: y; squares: shifted" + std::string(truth ? " (truth)" : "") +
                           "; grey x: not enough data; green: +-1 cm, red: +-2 cm",
                  {20, 48}, 0.45);
  text(img, "object index (layout order)", {W / 2 - 100, H - 25}, 0.5);
  writePng(path, img);
}

void drawDensity(const std::string& path, const CheckJobResult& r) {
  const world::Scene& scene = *r.density_scene;  // footprints where the reference points were
  const check::DensityResult& d = r.density;
  const double cap_m = r.params.check.density_max_m;
  MapFrame f{scene.hall, 14.0, 20, 60};
  const int hist_w = 320;
  char title[200];
  std::snprintf(title, sizeof title,
                "density (%s model): mean distance reference -> nearest measured point per %.2f m cell (capped at %.0f cm)",
                toString(r.density_model), d.map_cell_m, cap_m * 100);
  const int W = std::max(f.w() + 60 + hist_w, widthFor(title, 0.5)), H = f.h() + 130;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  for (int j = 0; j < d.map_height; ++j)
    for (int i = 0; i < d.map_width; ++i) {
      const float v = d.map_mean_m[static_cast<std::size_t>(j) * d.map_width + i];
      if (v < 0) continue;
      const double x = d.map_origin.x() + i * d.map_cell_m, y = d.map_origin.y() + j * d.map_cell_m;
      cv::rectangle(img, f.px(x, y + d.map_cell_m), f.px(x + d.map_cell_m, y) - cv::Point(1, 1), jet(v / cap_m), cv::FILLED);
    }
  drawHall(img, f, scene);
  draw::drawTitle(img, title, {20, 30}, 0.5);
  colourBar(img, {40, f.y0 + f.h() + 25}, 300, 14, "0", "", std::to_string(static_cast<int>(cap_m * 100)) + " cm", false);
  // Histogram.
  const int hx = f.x0 + f.w() + 40, hy = f.y0, hh = f.h();
  std::size_t mx = 1;
  for (auto c : d.histogram) mx = std::max(mx, c);
  const std::size_t nb = d.histogram.size();
  const double bh = static_cast<double>(hh) / static_cast<double>(nb);
  for (std::size_t k = 0; k < nb; ++k) {
    const int y0 = hy + hh - static_cast<int>((k + 1) * bh), y1 = hy + hh - static_cast<int>(k * bh);
    const int len = static_cast<int>(static_cast<double>(d.histogram[k]) / static_cast<double>(mx) * (hist_w - 60));
    const double t = std::min(1.0, (static_cast<double>(k) + 0.5) * d.histogram_bin_m / cap_m);
    cv::rectangle(img, {hx, y0}, {hx + std::max(1, len), std::max(y0 + 1, y1 - 1)}, jet(t), cv::FILLED);
  }
  cv::rectangle(img, {hx, hy}, {hx + hist_w - 60, hy + hh}, kBlack, 1);
  text(img, "0", {hx - 15, hy + hh});
  text(img, ">=" + std::to_string(static_cast<int>(cap_m * 100)) + " cm", {hx - 5, hy - 8});
  text(img, "histogram of distances", {hx, hy + hh + 20});
  writePng(path, img);
}

void drawPercentiles(const std::string& path, const std::vector<SeriesPoint>& series) {
  std::vector<int> sps;
  std::vector<double> p50, p75, p90;
  for (const auto& s : series) {
    sps.push_back(s.sps);
    p50.push_back(s.p50);
    p75.push_back(s.p75);
    p90.push_back(s.p90);
  }
  const int W = 800, H = 520, L = 80, R = 30, T = 60, B = 80;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  double ymax = 0.01;
  for (const auto* s : {&p50, &p75, &p90})
    for (double v : *s)
      if (std::isfinite(v)) ymax = std::max(ymax, v);
  ymax = std::ceil(ymax * 200) / 200;  // 5 mm steps
  const std::size_t n = sps.size();
  auto P = [&](std::size_t k, double y) {
    const double fx = n > 1 ? static_cast<double>(k) / static_cast<double>(n - 1) : 0.5;
    return cv::Point(L + static_cast<int>(fx * (W - L - R)), T + static_cast<int>((ymax - y) / ymax * (H - T - B)));
  };
  cv::rectangle(img, {L, T}, {W - R, H - B}, kBlack, 1);
  for (int k = 0; k <= 5; ++k) {
    const double y = ymax * k / 5.0;
    const auto p = P(0, y);
    cv::line(img, {L, p.y}, {W - R, p.y}, kLight, 1);
    char b[16];
    std::snprintf(b, sizeof b, "%.3f", y);
    text(img, b, {L - 60, p.y + 5});
  }
  for (std::size_t k = 0; k < n; ++k) text(img, std::to_string(sps[k]), {P(k, 0).x - 8, H - B + 20});
  const cv::Scalar cols[3] = {cv::Scalar(200, 80, 0), cv::Scalar(0, 160, 0), cv::Scalar(0, 0, 210)};
  const std::vector<double>* ser[3] = {&p50, &p75, &p90};
  const char* lab[3] = {"median", "75th percentile", "90th percentile"};
  for (int s = 0; s < 3; ++s) {
    for (std::size_t k = 0; k < n; ++k) {
      const double v = (*ser[s])[k];
      if (!std::isfinite(v)) continue;
      cv::circle(img, P(k, v), 4, cols[s], cv::FILLED, cv::LINE_AA);
      if (k && std::isfinite((*ser[s])[k - 1])) cv::line(img, P(k - 1, (*ser[s])[k - 1]), P(k, v), cols[s], 2, cv::LINE_AA);
    }
    cv::line(img, {L + 10 + s * 200, H - 30}, {L + 40 + s * 200, H - 30}, cols[s], 3);
    text(img, lab[s], {L + 45 + s * 200, H - 25});
  }
  draw::drawTitle(img, "x-y position error percentiles (m) against the number of SPs (Fig. 4.18)", {20, 30}, 0.55);
  writePng(path, img);
}

}  // namespace ess::checkjob
