#include "ess/draw/text.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <sstream>

namespace ess::draw {
namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

int widthOf(const std::string& s, double scale, int thickness) {
  int base = 0;
  return cv::getTextSize(s, kFont, scale, thickness, &base).width;
}

// The scale at which `s` fits `max_w` (never above `scale`).
double scaleToFit(const std::string& s, int max_w, double scale, int thickness) {
  while (scale > 0.05 && widthOf(s, scale, thickness) > max_w) scale *= 0.95;
  return scale;
}

// Greedy word wrap at `scale`.
std::vector<std::string> wrap(const std::string& text, int max_w, double scale, int thickness) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  std::string word, line;
  while (in >> word) {
    const std::string wider = line.empty() ? word : line + " " + word;
    if (!line.empty() && widthOf(wider, scale, thickness) > max_w) {
      lines.push_back(line);
      line = word;
    } else {
      line = wider;
    }
  }
  if (!line.empty()) lines.push_back(line);
  return lines;
}

}  // namespace

TextLayout fitText(const std::string& text, int max_width_px, double scale, double min_scale, int thickness) {
  TextLayout t;
  const int max_w = std::max(1, max_width_px);
  t.scale = scaleToFit(text, max_w, scale, thickness);
  if (t.scale >= min_scale) {
    t.lines = {text};
  } else {
    t.scale = std::min(scale, min_scale);
    t.lines = wrap(text, max_w, t.scale, thickness);
    for (const auto& l : t.lines) t.scale = std::min(t.scale, scaleToFit(l, max_w, t.scale, thickness));
  }
  int base = 0;
  t.line_height_px = static_cast<int>(cv::getTextSize("Ag", kFont, t.scale, thickness, &base).height * 1.6) + 1;
  for (const auto& l : t.lines) t.width_px = std::max(t.width_px, widthOf(l, t.scale, thickness));
  return t;
}

TextLayout drawTitle(cv::Mat& img, const std::string& text, cv::Point origin, double scale, cv::Scalar colour,
                     int right_px) {
  const int right = right_px >= 0 ? right_px : img.cols - origin.x;
  const TextLayout t = fitText(text, right - origin.x, scale);
  for (std::size_t k = 0; k < t.lines.size(); ++k)
    cv::putText(img, t.lines[k], origin + cv::Point(0, static_cast<int>(k) * t.line_height_px), kFont, t.scale, colour, 1,
                cv::LINE_AA);
  return t;
}

}  // namespace ess::draw
