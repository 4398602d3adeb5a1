#include "ess/pipeline/pictures.hpp"

#include "ess/common/error.hpp"
#include "ess/draw/text.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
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
  draw::drawTitle(img, title, {margin_side, 26}, 0.6);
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

namespace ess::pipeline {
namespace {

// Distinct colours for SP indices (BGR).
cv::Scalar spColor(int k) {
  static const cv::Scalar c[] = {{180, 119, 31}, {14, 127, 255}, {44, 160, 44}, {40, 39, 214}, {189, 103, 148},
                                 {75, 86, 140},  {194, 119, 227}, {127, 127, 127}, {34, 189, 188}, {207, 190, 23}};
  return c[k % 10] * (k / 10 % 2 ? 0.7 : 1.0);
}

struct GridCanvas {
  cv::Mat img;
  int scale, left, top, w, h;
  GridCanvas(int width, int height, int s, int ml, int mt, int mb, int panels = 1, int gap = 20)
      : scale(s), left(ml), top(mt), w(width), h(height) {
    img = cv::Mat(height * s + mt + mb, panels * (width * s) + (panels - 1) * gap + 2 * ml, CV_8UC3, cv::Scalar(255, 255, 255));
  }
  cv::Point px(double ci, double cj, int panel = 0, int gap = 20) const {
    return {left + panel * (w * scale + gap) + static_cast<int>(std::lround(ci * scale)),
            top + static_cast<int>(std::lround((h - cj) * scale))};
  }
  void cell(int i, int j, cv::Scalar c, int panel = 0) {
    const cv::Point p = px(i, j + 1, panel);
    cv::rectangle(img, cv::Rect(p.x, p.y, scale, scale), c, cv::FILLED);
  }
};

void scaleBar(cv::Mat& img, int x, int y, double res, int scale) {
  const int bar = static_cast<int>(std::lround(5.0 / res * scale));
  cv::line(img, {x, y}, {x + bar, y}, cv::Scalar(0, 0, 0), 3);
  cv::putText(img, "5 m", {x + bar + 6, y + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
}

void legendItem(cv::Mat& img, int& x, int y, const std::string& label, cv::Scalar c) {
  cv::rectangle(img, cv::Rect(x, y - 8, 12, 12), c, cv::FILLED);
  cv::rectangle(img, cv::Rect(x, y - 8, 12, 12), cv::Scalar(0, 0, 0), 1);
  cv::putText(img, label, {x + 16, y + 3}, cv::FONT_HERSHEY_SIMPLEX, 0.42, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  x += 16 + static_cast<int>(label.size()) * 8 + 16;
}

void writePng(const std::string& path, const cv::Mat& img) {
  if (!cv::imwrite(path, img)) throw IoError(path + ": cannot write PNG");
}

}  // namespace

void drawPkOutput(const std::string& path, const pk::PkResult& r, const pk::BitSet& scanned, const std::string& title) {
  const auto& g = r.projection;
  const int scale = std::clamp(1000 / std::max(1, g.width), 1, 6);
  GridCanvas cv_(g.width, g.height, scale, 20, 40, 70);
  const cv::Scalar white(255, 255, 255), red(60, 60, 230), blue(200, 80, 30), green(60, 170, 60),
      grey(200, 200, 200);
  // Free cells that no path reaches from the start are inside objects (solids are hollow surfaces).
  const auto open = r.candidates.empty() ? std::vector<std::uint8_t>(g.cells.size(), 1)
                                         : pk::reachableFrom(g, r.candidates.front().cell);
  for (int j = 0; j < g.height; ++j)
    for (int i = 0; i < g.width; ++i) {
      const std::size_t idx = static_cast<std::size_t>(j) * g.width + i;
      const bool occ = g.at(i, j) != 0, seen = scanned.test(idx);
      cv_.cell(i, j, occ ? (seen ? blue : green) : !open[idx] ? grey : (seen ? white : red));
    }
  auto cellPx = [&](const Eigen::Vector2i& c) { return cv_.px(c.x() + 0.5, c.y() + 0.5); };
  for (const auto& seg : r.path_cells)
    for (std::size_t k = 1; k < seg.size(); ++k)
      cv::line(cv_.img, cellPx(seg[k - 1]), cellPx(seg[k]), cv::Scalar(255, 0, 255), 2, cv::LINE_AA);
  for (const auto& sp : r.sps) {
    const auto p = cellPx(r.candidates[sp.candidate].cell);
    cv::circle(cv_.img, p, 7, cv::Scalar(0, 0, 0), cv::FILLED, cv::LINE_AA);
    cv::circle(cv_.img, p, 7, cv::Scalar(255, 0, 255), 2, cv::LINE_AA);
    const std::string n = std::to_string(sp.order + 1);
    cv::putText(cv_.img, n, p + cv::Point(9, -7), cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
    cv::putText(cv_.img, n, p + cv::Point(9, -7), cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  draw::drawTitle(cv_.img, title, {20, 26}, 0.6);
  const int by = cv_.img.rows - 45;
  scaleBar(cv_.img, 20, by, g.resolution, scale);
  int lx = 20 + static_cast<int>(5.0 / g.resolution * scale) + 60;
  legendItem(cv_.img, lx, by, "scanned free", white);
  legendItem(cv_.img, lx, by, "unseen free", red);
  legendItem(cv_.img, lx, by, "scanned occupied", blue);
  legendItem(cv_.img, lx, by, "unseen occupied", green);
  legendItem(cv_.img, lx, by, "enclosed", grey);
  legendItem(cv_.img, lx, by, "path", cv::Scalar(255, 0, 255));
  cv::putText(cv_.img, "numbers: SP order; 2D view of what the SPs see at the projection band", {20, by + 28},
              cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(80, 80, 80), 1, cv::LINE_AA);
  writePng(path, cv_.img);
}

void drawCandidates(const std::string& path, const pk::PkResult& r, const std::string& title) {
  const auto& g = r.projection;
  const int scale = std::clamp(500 / std::max(1, g.width), 1, 6);
  const int gap = 20;
  GridCanvas c(g.width, g.height, scale, 20, 50, 60, 2, gap);
  const cv::Scalar obst(150, 60, 20), infl(230, 180, 140), free(255, 255, 255), unreach(215, 215, 215);
  for (int j = 0; j < g.height; ++j)
    for (int i = 0; i < g.width; ++i) {
      const std::size_t idx = static_cast<std::size_t>(j) * g.width + i;
      c.cell(i, j, g.at(i, j) ? obst : free, 0);
      c.cell(i, j, g.at(i, j) ? obst : r.inflated.at(i, j) ? infl : (r.reachable.empty() || r.reachable[idx]) ? free : unreach, 1);
    }
  for (int panel = 0; panel < 2; ++panel)
    for (const auto& cand : r.candidates) {
      const auto p = c.px(cand.cell.x() + 0.5, cand.cell.y() + 0.5, panel, gap);
      if (cand.is_start) {
        cv::circle(c.img, p, 7, cv::Scalar(0, 160, 0), 2, cv::LINE_AA);
      } else {
        cv::circle(c.img, p, 2, cv::Scalar(30, 30, 220), cv::FILLED, cv::LINE_AA);
      }
    }
  draw::drawTitle(c.img, title, {20, 24}, 0.6);
  cv::putText(c.img, "projection", c.px(0, g.height, 0) + cv::Point(0, -6), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(c.img, "inflated (robot radius + margin), unreachable grey", c.px(0, g.height, 1, gap) + cv::Point(0, -6),
              cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  const int by = c.img.rows - 30;
  scaleBar(c.img, 20, by, g.resolution, scale);
  int lx = 20 + static_cast<int>(5.0 / g.resolution * scale) + 60;
  legendItem(c.img, lx, by, "obstacle", obst);
  legendItem(c.img, lx, by, "inflation", infl);
  legendItem(c.img, lx, by, "candidate", cv::Scalar(30, 30, 220));
  legendItem(c.img, lx, by, "start", cv::Scalar(0, 160, 0));
  writePng(path, c.img);
}

void drawVisibility3D(const std::string& path, const world::GridGeometry& geo, const pk::OccupiedIndex& index,
                      const pk::PkResult& r, const std::string& title) {
  // Owner of each counted voxel: the first SP in path order that sees it (-1: unseen).
  std::vector<int> owner(index.size(), -1);
  for (const auto& sp : r.sps)
    for (auto id : r.visibility[sp.candidate].members())
      if (owner[id] < 0) owner[id] = sp.order;
  // Oblique orthographic view: azimuth -35 deg, elevation 35 deg; painter's order far to near.
  const double az = -35.0 * M_PI / 180, el = 35.0 * M_PI / 180;
  const double ca = std::cos(az), sa = std::sin(az), ce = std::cos(el), se = std::sin(el);
  struct P { double u, v, depth; int owner; };
  std::vector<P> pts;
  pts.reserve(index.size());
  double umin = 1e300, umax = -1e300, vmin = 1e300, vmax = -1e300;
  for (std::size_t id = 0; id < index.size(); ++id) {
    const Eigen::Vector3d c = geo.center(index.voxel(id));
    if (c.z() > 8.0) continue;  // leave the roof out: it hides everything
    // Cut the walls at 3 m so that they do not hide the hall.
    const bool wall = index.voxel(id).x() <= 1 || index.voxel(id).y() <= 1 || index.voxel(id).x() >= geo.size.x() - 2 ||
                      index.voxel(id).y() >= geo.size.y() - 2;
    if (wall && c.z() > 3.0) continue;
    const double x = ca * c.x() - sa * c.y(), y = sa * c.x() + ca * c.y();
    const P p{x, -(y * se + c.z() * ce), y * ce - c.z() * se, owner[id]};
    umin = std::min(umin, p.u); umax = std::max(umax, p.u);
    vmin = std::min(vmin, p.v); vmax = std::max(vmax, p.v);
    pts.push_back(p);
  }
  const int W = 1400, top = 40, bottom = 50;
  const double s = (W - 40) / std::max(1e-9, umax - umin);
  const int H = static_cast<int>((vmax - vmin) * s) + top + bottom + 10;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  std::sort(pts.begin(), pts.end(), [](const P& a, const P& b) { return a.depth > b.depth; });
  const int dot = std::max(2, static_cast<int>(std::ceil(geo.resolution * s)));
  for (const auto& p : pts) {
    const cv::Point q(20 + static_cast<int>((p.u - umin) * s), top + static_cast<int>((p.v - vmin) * s));
    cv::rectangle(img, cv::Rect(q.x, q.y, dot, dot), p.owner < 0 ? cv::Scalar(225, 225, 225) : spColor(p.owner), cv::FILLED);
  }
  draw::drawTitle(img, title, {20, 26}, 0.6);
  int lx = 20;
  const int by = H - 20;
  for (std::size_t k = 0; k < r.sps.size() && k < 15; ++k) legendItem(img, lx, by, "SP " + std::to_string(k + 1), spColor(static_cast<int>(k)));
  legendItem(img, lx, by, "unseen", cv::Scalar(225, 225, 225));
  writePng(path, img);
}

}  // namespace ess::pipeline

namespace ess::pipeline {

void drawMissionPath(const std::string& path, const world::Grid2D& g, const std::vector<Eigen::Vector2d>& sps,
                     const std::vector<std::vector<Eigen::Vector2i>>& legs, const Eigen::Vector2d& start,
                     const std::string& title, const std::vector<Eigen::Vector2d>& skipped) {
  const int scale = std::clamp(1000 / std::max(1, g.width), 1, 6);
  GridCanvas c(g.width, g.height, scale, 20, 40, 50);
  for (int j = 0; j < g.height; ++j)
    for (int i = 0; i < g.width; ++i)
      if (g.at(i, j)) c.cell(i, j, cv::Scalar(150, 60, 20));
  auto px = [&](const Eigen::Vector2d& p) {
    return c.px((p.x() - g.origin.x()) / g.resolution, (p.y() - g.origin.y()) / g.resolution);
  };
  for (const auto& leg : legs)
    for (std::size_t k = 1; k < leg.size(); ++k)
      cv::line(c.img, c.px(leg[k - 1].x() + 0.5, leg[k - 1].y() + 0.5), c.px(leg[k].x() + 0.5, leg[k].y() + 0.5),
               cv::Scalar(255, 0, 255), 2, cv::LINE_AA);
  cv::circle(c.img, px(start), 8, cv::Scalar(0, 160, 0), 2, cv::LINE_AA);
  for (std::size_t k = 0; k < sps.size(); ++k) {
    const auto p = px(sps[k]);
    cv::circle(c.img, p, 6, cv::Scalar(0, 0, 0), cv::FILLED, cv::LINE_AA);
    const std::string n = std::to_string(k + 1);
    cv::putText(c.img, n, p + cv::Point(8, -6), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
    cv::putText(c.img, n, p + cv::Point(8, -6), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  for (const auto& s : skipped) {
    const auto p = px(s);
    cv::line(c.img, p + cv::Point(-7, -7), p + cv::Point(7, 7), cv::Scalar(0, 0, 230), 3, cv::LINE_AA);
    cv::line(c.img, p + cv::Point(-7, 7), p + cv::Point(7, -7), cv::Scalar(0, 0, 230), 3, cv::LINE_AA);
  }
  draw::drawTitle(c.img, title, {20, 26}, 0.6);
  const int by = c.img.rows - 20;
  scaleBar(c.img, 20, by, g.resolution, scale);
  int lx = 20 + static_cast<int>(5.0 / g.resolution * scale) + 60;
  legendItem(c.img, lx, by, "obstacle 0.1-0.9 m", cv::Scalar(150, 60, 20));
  legendItem(c.img, lx, by, "path", cv::Scalar(255, 0, 255));
  legendItem(c.img, lx, by, "start", cv::Scalar(0, 160, 0));
  if (!skipped.empty()) legendItem(c.img, lx, by, "skipped SP", cv::Scalar(0, 0, 230));
  writePng(path, c.img);
}

void drawSeriesPlot(const std::string& path, const std::vector<std::vector<double>>& series,
                    const std::vector<std::string>& names, const std::string& x_label, const std::string& y_label,
                    const std::string& title, const std::vector<std::string>& x_ticks) {
  const int W = 900, H = 620, L = 80, R = 30, T = 70, B = 130;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  double ymin = 0, ymax = 1e-9;
  std::size_t n = 1;
  for (const auto& s : series) {
    n = std::max(n, s.size());
    for (double v : s) { ymin = std::min(ymin, v); ymax = std::max(ymax, v); }
  }
  ymax = std::ceil(ymax * 10.0) / 10.0;
  ymin = std::floor(ymin * 10.0) / 10.0;
  if (ymax - ymin < 1e-9) ymax = ymin + 1;
  auto P = [&](double x, double y) {
    const double fx = n > 1 ? (x - 1) / static_cast<double>(n - 1) : 0.5;
    return cv::Point(L + static_cast<int>(fx * (W - L - R)), T + static_cast<int>((ymax - y) / (ymax - ymin) * (H - T - B)));
  };
  cv::rectangle(img, {L, T}, {W - R, H - B}, cv::Scalar(0, 0, 0), 1);
  for (int k = 0; k <= 5; ++k) {
    const double y = ymin + (ymax - ymin) * k / 5.0;
    const auto p = P(1, y);
    cv::line(img, {L, p.y}, {W - R, p.y}, cv::Scalar(225, 225, 225), 1);
    char b[32];
    std::snprintf(b, sizeof b, "%.2f", y);
    cv::putText(img, b, {L - 60, p.y + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  const std::size_t xt = x_ticks.empty() ? std::max<std::size_t>(1, n / 10) : 1;
  for (std::size_t x = 1; x <= n; x += xt) {
    const auto p = P(static_cast<double>(x), ymin);
    const std::string label = x_ticks.empty() ? std::to_string(x) : (x <= x_ticks.size() ? x_ticks[x - 1] : "");
    const int shift = static_cast<int>(label.size()) * 4;
    cv::putText(img, label, {p.x - shift, H - B + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  for (std::size_t s = 0; s < series.size(); ++s) {
    const auto col = spColor(static_cast<int>(s));
    for (std::size_t k = 0; k < series[s].size(); ++k) {
      const auto p = P(static_cast<double>(k + 1), series[s][k]);
      cv::circle(img, p, 3, col, cv::FILLED, cv::LINE_AA);
      if (k) cv::line(img, P(static_cast<double>(k), series[s][k - 1]), p, col, 2, cv::LINE_AA);
    }
  }
  draw::drawTitle(img, title, {20, 30}, 0.55);
  cv::putText(img, x_label, {W / 2 - 40, H - B + 45}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, y_label, {L, T - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  int lx = L, ly = H - B + 70;
  for (std::size_t s = 0; s < names.size(); ++s) {
    if (lx + 16 + static_cast<int>(names[s].size()) * 8 > W - 10) {  // wrap the legend
      lx = L;
      ly += 20;
    }
    legendItem(img, lx, ly, names[s], spColor(static_cast<int>(s)));
  }
  writePng(path, img);
}

}  // namespace ess::pipeline
