// Message round trips and malformed-message rejection (no transport).
#include "ess/bridge/codec.hpp"
#include "ess/bridge/convert.hpp"

#include <gtest/gtest.h>
#include <ess_msgs/mission_state_t.hpp>
#include <ess_msgs/scan_done_t.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

using namespace ess;

namespace {
Eigen::Isometry3d somePose() {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(-0.1, Eigen::Vector3d::UnitX())).toRotationMatrix();
  p.translation() = Eigen::Vector3d(1.5, -2.25, 0.8);
  return p;
}
template <typename T>
T roundTrip(const T& m) {
  const auto buf = bridge::encode(m);
  T out;
  std::string err;
  EXPECT_TRUE(bridge::decode(buf.data(), buf.size(), out, err)) << err;
  return out;
}
}  // namespace

TEST(BridgeTest, PoseRoundTrip) {
  bridge::PoseWithCov p;
  p.utime = 123456;
  p.pose = somePose();
  p.covariance(0, 0) = 0.01;
  p.covariance(5, 5) = 0.002;
  const auto back = bridge::fromLcm(roundTrip(bridge::toLcm(p)));
  ASSERT_TRUE(back) << back.error;
  EXPECT_EQ(back->utime, 123456);
  EXPECT_TRUE(back->pose.isApprox(p.pose, 1e-12));
  EXPECT_DOUBLE_EQ(back->covariance(5, 5), 0.002);
}

TEST(BridgeTest, OdometryAndCommandRoundTrip) {
  bridge::WheelOdometry o;
  o.utime = 5;
  o.x_m = 1;
  o.yaw_rad = -0.5;
  o.left_m = 3.25;
  const auto ob = bridge::fromLcm(roundTrip(bridge::toLcm(o)));
  ASSERT_TRUE(ob);
  EXPECT_DOUBLE_EQ(ob->left_m, 3.25);
  EXPECT_DOUBLE_EQ(ob->yaw_rad, -0.5);
  bridge::VelocityCommand c;
  c.v_mps = 0.5;
  c.w_radps = -0.2;
  c.source = "nav";
  const auto cb = bridge::fromLcm(roundTrip(bridge::toLcm(c)));
  ASSERT_TRUE(cb);
  EXPECT_EQ(cb->source, "nav");
  EXPECT_DOUBLE_EQ(cb->w_radps, -0.2);
}

TEST(BridgeTest, LidarRoundTripMillimetres) {
  bridge::RangeImage r;
  r.rows = 3;
  r.cols = 8;
  r.elevation_rad = {0.5f, 0.0f, -0.5f};
  r.azimuth0_rad = static_cast<float>(-M_PI);
  r.sensor_pose_world = somePose();
  for (int i = 0; i < 24; ++i) r.range_m.push_back(i == 5 ? 0.0f : 0.3f + 2.0137f * static_cast<float>(i));
  r.range_m[7] = std::numeric_limits<float>::infinity();
  const auto m = bridge::toLcm(r);
  EXPECT_EQ(m.num_ranges, 24);
  const auto back = bridge::fromLcm(roundTrip(m));
  ASSERT_TRUE(back) << back.error;
  ASSERT_EQ(back->range_m.size(), 24u);
  for (int i = 0; i < 24; ++i) {
    if (i == 5 || i == 7) EXPECT_EQ(back->range_m[i], 0.0f);
    else EXPECT_NEAR(back->range_m[i], r.range_m[i], 0.0005f + 1e-6f);
  }
  // 45 m needs the unsigned interpretation of the 16-bit field.
  r.range_m[0] = 45.0f;
  EXPECT_NEAR(bridge::fromLcm(bridge::toLcm(r))->range_m[0], 45.0f, 1e-3f);
  EXPECT_EQ(back->pointsWorld().size(), 22u);
}

TEST(BridgeTest, ImageRoundTripRawAndPng) {
  bridge::CameraImage im;
  im.width = 7;
  im.height = 5;
  im.channels = 3;
  im.fx = im.fy = 100;
  im.cx = 3;
  im.cy = 2;
  for (int i = 0; i < 7 * 5 * 3; ++i) im.pixels.push_back(static_cast<std::uint8_t>(i * 7));
  for (bool png : {false, true}) {
    const auto back = bridge::fromLcm(roundTrip(bridge::toLcm(im, png)));
    ASSERT_TRUE(back) << back.error;
    EXPECT_EQ(back->pixels, im.pixels) << "png " << png;
  }
}

TEST(BridgeTest, ChecksumStable) {
  io::Scan d;
  d.rows = 1;
  d.cols = 3;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  d.points = {{1, 2, 3}, {nan, nan, nan}, {4, 5, 6}};
  d.intensity = {10, 0, 20};
  const auto a = bridge::scanChecksum(d);
  EXPECT_EQ(a.rfind("fnv1a64:", 0), 0u);
  EXPECT_EQ(a.size(), 8u + 16u);
  EXPECT_EQ(a, bridge::scanChecksum(d));
  d.intensity[2] = 21;
  EXPECT_NE(a, bridge::scanChecksum(d));
  d.intensity[2] = 20;
  d.points[2].x() = 4.0001f;
  EXPECT_NE(a, bridge::scanChecksum(d));
}

TEST(BridgeMalformedTest, NanPoseRejected) {
  bridge::PoseWithCov p;
  auto m = bridge::toLcm(p);
  m.position[1] = std::nan("");
  const auto r = bridge::fromLcm(m);
  EXPECT_FALSE(r);
  EXPECT_NE(r.error.find("not finite"), std::string::npos) << r.error;
  EXPECT_THROW(bridge::encode(m), std::invalid_argument);
  p.pose.translation().x() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(bridge::toLcm(p), std::invalid_argument);
  auto q = bridge::toLcm(bridge::PoseWithCov{});
  q.orientation[0] = 2.0;
  EXPECT_NE(bridge::validate(q).find("unit quaternion"), std::string::npos);
}

TEST(BridgeMalformedTest, WrongArrayLengthRejected) {
  bridge::RangeImage r;
  r.rows = 2;
  r.cols = 4;
  r.elevation_rad = {0.1f, -0.1f};
  r.range_m.assign(8, 1.0f);
  auto m = bridge::toLcm(r);
  m.num_ranges = 7;  // disagrees with rows * cols
  EXPECT_NE(bridge::validate(m).find("num_ranges"), std::string::npos);
  EXPECT_THROW(bridge::encode(m), std::invalid_argument);  // never reads past the vector
  m.num_ranges = 8;
  m.ranges.resize(5);
  EXPECT_NE(bridge::validate(m).find("ranges has 5"), std::string::npos) << bridge::validate(m);
  r.range_m.resize(3);
  EXPECT_THROW(bridge::toLcm(r), std::invalid_argument);

  ess_msgs::teleop_t t;
  t.version = t.kVersion;
  t.utime = 0;
  t.num_axes = 2;
  t.axes = {0.5f};
  t.num_buttons = 0;
  EXPECT_FALSE(bridge::validate(t).empty());
}

// Found by fuzzing (tests/fuzz/regressions/lcm): LCM's decoder keeps a NUL inside a string, so
// "/runs/a.pcd\0/etc" passed a check of the path that the file system would see as "/runs/a.pcd".
TEST(BridgeMalformedTest, AStringWithANulByteInsideIsMalformed) {
  ess_msgs::scan_done_t m{};
  m.version = ess_msgs::scan_done_t::kVersion;
  m.request_id = 3;
  m.path = "/runs/r/scans/sp01.pcd";
  m.checksum = "fnv1a64:0123456789abcdef";
  m.sensor_orientation[0] = 1;
  m.duration_us = 1000000;
  auto buf = bridge::encode(m);
  ess_msgs::scan_done_t out;
  std::string err;
  ASSERT_EQ(bridge::decodeAs(buf.data(), buf.size(), out, err), bridge::Decoded::Ok) << err;
  const std::string needle = "/scans/";
  const auto at = std::search(buf.begin(), buf.end(), needle.begin(), needle.end());
  ASSERT_NE(at, buf.end());
  *at = 0;  // "/runs/r\0scans/sp01.pcd": the same length field
  EXPECT_EQ(bridge::decodeAs(buf.data(), buf.size(), out, err), bridge::Decoded::Malformed);
  EXPECT_NE(err.find("a string holds a NUL byte"), std::string::npos) << err;
}

// Found by fuzzing (tests/fuzz/regressions/lcm): a string length of -2^31 made lcm-gen's decoder
// copy 2^31 - 1 bytes from past the message's end (modules/msgs/harden_decoders.cmake).
TEST(BridgeMalformedTest, AStringLengthBelowOneIsMalformedNotARead) {
  ess_msgs::mission_state_t m{};
  m.version = ess_msgs::mission_state_t::kVersion;
  m.cause = "arrived";
  auto buf = bridge::encode(m);
  ess_msgs::mission_state_t out;
  std::string err;
  ASSERT_EQ(bridge::decodeAs(buf.data(), buf.size(), out, err), bridge::Decoded::Ok) << err;
  // hash 8, version 2, utime 8, state 1, previous 1: then the cause's length (int32, big-endian).
  const std::size_t at = 8 + 2 + 8 + 1 + 1;
  ASSERT_EQ(buf[at + 3], 8);  // "arrived" and its NUL
  for (const std::uint32_t len : {0x80000000u, 0xffffffffu, 0u}) {
    auto bad = buf;
    for (int k = 0; k < 4; ++k) bad[at + k] = static_cast<std::uint8_t>(len >> (24 - 8 * k));
    EXPECT_EQ(bridge::decodeAs(bad.data(), bad.size(), out, err), bridge::Decoded::Malformed) << len;
    EXPECT_NE(err.find("cannot decode"), std::string::npos) << err;
  }
}

TEST(BridgeMalformedTest, GarbageAndTruncatedBuffersRejected) {
  bridge::RangeImage r;
  r.rows = 2;
  r.cols = 4;
  r.elevation_rad = {0.1f, -0.1f};
  r.range_m.assign(8, 1.0f);
  auto buf = bridge::encode(bridge::toLcm(r));
  ess_msgs::lidar_scan_t out;
  std::string err;
  EXPECT_FALSE(bridge::decode(buf.data(), buf.size() / 2, out, err));
  EXPECT_FALSE(err.empty());
  // Wrong type (hash mismatch).
  ess_msgs::pose_cov_t pose;
  EXPECT_FALSE(bridge::decode(buf.data(), buf.size(), pose, err));
  // A negative length field: find rows (int32 = 2, big-endian) and make it -1.
  std::vector<std::uint8_t> bad = buf;
  bool patched = false;
  for (std::size_t i = 8; i + 8 <= bad.size(); ++i)
    if (bad[i] == 0 && bad[i + 1] == 0 && bad[i + 2] == 0 && bad[i + 3] == 2 && bad[i + 4] == 0 && bad[i + 5] == 0 &&
        bad[i + 6] == 0 && bad[i + 7] == 4) {
      bad[i] = bad[i + 1] = bad[i + 2] = bad[i + 3] = 0xff;
      patched = true;
      break;
    }
  ASSERT_TRUE(patched);
  EXPECT_FALSE(bridge::decode(bad.data(), bad.size(), out, err));
  EXPECT_FALSE(err.empty());
  // A forged huge length (2^31 - 1 ranges in a small message) is refused before any allocation.
  bad = buf;
  // num_ranges sits after hash, version, utime, seq (26 bytes), the sensor string (4 + 8), the
  // pose (56), four floats (16), rows, cols (8) and 2 elevations (8).
  const std::size_t at = 26 + 12 + 56 + 16 + 8 + 8;
  ASSERT_EQ(bad[at + 3], 8);
  bad[at] = 0x7f;
  bad[at + 1] = bad[at + 2] = bad[at + 3] = 0xff;
  EXPECT_FALSE(bridge::decode(bad.data(), bad.size(), out, err));
  EXPECT_NE(err.find("ranges: an array length beyond the message"), std::string::npos) << err;
  // Random bytes.
  std::vector<std::uint8_t> noise(200);
  for (std::size_t i = 0; i < noise.size(); ++i) noise[i] = static_cast<std::uint8_t>(i * 37 + 11);
  EXPECT_FALSE(bridge::decode(noise.data(), noise.size(), out, err));
  EXPECT_FALSE(bridge::decode(nullptr, 0, out, err));
  // A wrong version.
  auto m = bridge::toLcm(r);
  m.version = 99;
  EXPECT_NE(bridge::validate(m).find("version"), std::string::npos);
}
