#pragma once
// Text that fits its picture: cv::putText clips at the image edge without a word, so every title
// is measured (cv::getTextSize) and shrunk, then wrapped, to the width it may use.

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace ess::draw {

/// How a title is laid out: its lines (one unless wrapped), the font scale, the line advance.
struct TextLayout {
  std::vector<std::string> lines;
  double scale = 0.6;
  int line_height_px = 0;
  int width_px = 0;  ///< of the widest line
};

/// Lays `text` out in at most `max_width_px`: at `scale` when it fits, else shrunk down to
/// `min_scale`, else wrapped at spaces at `min_scale` (a single word still too wide is shrunk
/// further). Hershey simplex, `thickness`.
TextLayout fitText(const std::string& text, int max_width_px, double scale, double min_scale = 0.4,
                   int thickness = 1);

/// Draws a title with its baseline at `origin` (the first line; wrapped lines go below), fitted to
/// the width between origin.x and `right_px` (default: the image width less the left margin
/// origin.x). Returns the layout used.
TextLayout drawTitle(cv::Mat& img, const std::string& text, cv::Point origin, double scale = 0.6,
                     cv::Scalar colour = cv::Scalar(0, 0, 0), int right_px = -1);

}  // namespace ess::draw
