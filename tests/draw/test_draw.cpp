// Titles fit their picture (cv::putText would clip them at the edge without a word).
#include "ess/draw/text.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace {

const std::string kLong =
    "factory_with_a_long_name: PK phase, 15 SPs (3D visibility), predicted coverage 95.3 %, path 251.7 m, "
    "and a remark that makes this title far wider than any picture it could be drawn on";

// Columns of `img` from `x0` on that hold anything but white.
int inkedColumnsFrom(const cv::Mat& img, int x0) {
  int n = 0;
  for (int x = x0; x < img.cols; ++x)
    for (int y = 0; y < img.rows; ++y)
      if (img.at<cv::Vec3b>(y, x) != cv::Vec3b(255, 255, 255)) {
        ++n;
        break;
      }
  return n;
}

}  // namespace

TEST(DrawTitle, ShortTitleKeepsItsScaleOnOneLine) {
  const auto t = ess::draw::fitText("density", 600, 0.6);
  ASSERT_EQ(t.lines.size(), 1u);
  EXPECT_DOUBLE_EQ(t.scale, 0.6);
}

TEST(DrawTitle, LongTitleIsShrunkOrWrappedToTheWidth) {
  for (int width : {120, 300, 500, 800, 1200}) {
    const auto t = ess::draw::fitText(kLong, width, 0.6);
    EXPECT_LE(t.width_px, width) << width;
    int base = 0;
    for (const auto& l : t.lines)
      EXPECT_LE(cv::getTextSize(l, cv::FONT_HERSHEY_SIMPLEX, t.scale, 1, &base).width, width) << width << ": " << l;
    std::string joined;
    for (const auto& l : t.lines) joined += (joined.empty() ? "" : " ") + l;
    EXPECT_EQ(joined, kLong) << "no word lost at width " << width;
  }
}

TEST(DrawTitle, NeverDrawsBeyondTheImageWidth) {
  for (int W : {200, 400, 700, 1000}) {
    // The picture is W wide; a canvas 300 px wider shows anything drawn past its edge.
    cv::Mat img(400, W + 300, CV_8UC3, cv::Scalar(255, 255, 255));
    ess::draw::drawTitle(img, kLong, {20, 26}, 0.6, cv::Scalar(0, 0, 0), W - 20);
    EXPECT_EQ(inkedColumnsFrom(img, W), 0) << W;
    EXPECT_GT(inkedColumnsFrom(img, 0), 0);
    // Without right_px the right margin equals the left one.
    cv::Mat pic(400, W, CV_8UC3, cv::Scalar(255, 255, 255));
    ess::draw::drawTitle(pic, kLong, {20, 26});
    EXPECT_EQ(inkedColumnsFrom(pic, W - 20 + 1), 0) << W;
  }
}
