// Off-screen rendering over EGL: a rendered AprilTag is detected with the right id and pose, and
// the depth-rendering LiDAR agrees with the Embree one on a known scene.
#include "ess/bridge/convert.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/nodes/husky.hpp"
#include "ess/nodes/renderer.hpp"
#include "ess/sensors/embree_lidar.hpp"
#include "ess/render/camera.hpp"
#include "scene_util.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>

using namespace ess;

namespace {
/// EGL may be missing on a bare machine (no Mesa EGL, no device): skip with the reason.
bool eglAvailable(std::string& why) {
  try {
    render::CameraConfig c;
    c.width = 32;
    c.height = 24;
    c.supersample = 1;
    render::FboCamera cam(test::smallHall(false), {}, c);
    cam.render(render::forwardCamera(0, 0, 1, 0));
    return true;
  } catch (const std::exception& e) {
    why = e.what();
    return false;
  }
}
}  // namespace

TEST(RenderTest, AprilTagDetectedWithIdAndPoseAtTwoMetres) {
  if (std::string why; !eglAvailable(why)) GTEST_SKIP() << "no EGL rendering here: " << why;
  const auto scene = test::smallHall(false);
  struct Case { int id; double x, y, z, yaw; };
  for (int W : {640})
  for (const Case c : {Case{3, 2.0, 0.0, 1.0, 180.0}, Case{17, 1.95, 0.35, 1.15, 165.0}}) {
    render::Marker m;
    m.id = c.id;
    m.size_m = 0.16;
    m.pose = render::wallMarkerPose(c.x, c.y, c.z, c.yaw);
    render::CameraConfig cfg;
    cfg.gray = true;
    cfg.width = W;
    cfg.height = W * 3 / 4;
    render::FboCamera cam(scene, {m}, cfg);
    const Eigen::Isometry3d cam_pose = render::forwardCamera(0, 0, 1.0, 0);  // at (0,0,1) looking +x
    const auto im = cam.render(cam_pose);
    const auto dets = render::detectTag36h11(im.pixels, im.width, im.height, im.fx, im.fy, im.cx, im.cy, m.size_m);
    ASSERT_EQ(dets.size(), 1u) << "id " << c.id;
    EXPECT_EQ(dets[0].id, c.id);
    EXPECT_EQ(dets[0].hamming, 0);
    const Eigen::Vector3d p = cam_pose * dets[0].tag_in_camera.translation();
    std::printf("tag %d at %.2f m: position error %.4f m\n", c.id, (m.pose.translation() - cam_pose.translation()).norm(),
                (p - m.pose.translation()).norm());
    EXPECT_LT((p - m.pose.translation()).norm(), 0.01) << "detected at " << p.transpose() << ", placed at "
                                                       << m.pose.translation().transpose() << " W " << W;
    // AprilTag's tag frame has z into the tag: its z axis is minus our face normal.
    const Eigen::Vector3d z_tag = cam_pose.linear() * dets[0].tag_in_camera.linear().col(2);
    EXPECT_GT(z_tag.dot(-m.pose.linear().col(2)), std::cos(5.0 * M_PI / 180.0));
  }
}

TEST(RenderTest, EglDepthLidarAgreesWithEmbree) {
  if (std::string why; !eglAvailable(why)) GTEST_SKIP() << "no EGL rendering here: " << why;
  const auto scene = test::smallHall(true);
  const auto mesh = sim::MeshScene::fromScene(scene);
  const auto spec = sim::ScanSpec::lidar(1.0, 2.0);
  sensors::EmbreeLidar embree(mesh, spec, false, 1);
  render::EglDepthLidar egl(scene, spec, 6, 512);
  ASSERT_EQ(embree.rows(), egl.rows());
  ASSERT_EQ(embree.cols(), egl.cols());
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(-1.0, 0.5, 0.8);
  bridge::RangeImage a, b;
  embree.render(pose, a);
  egl.render(pose, b);
  ASSERT_EQ(a.range_m.size(), b.range_m.size());
  std::vector<double> err;
  std::size_t mask_diff = 0;
  for (std::size_t i = 0; i < a.range_m.size(); ++i) {
    const bool ha = a.range_m[i] > 0, hb = b.range_m[i] > 0;
    if (ha != hb) ++mask_diff;
    if (ha && hb) err.push_back(std::abs(a.range_m[i] - b.range_m[i]));
  }
  ASSERT_GT(err.size(), a.range_m.size() * 9 / 10);
  std::sort(err.begin(), err.end());
  const double median = err[err.size() / 2], p95 = err[err.size() * 95 / 100];
  RecordProperty("median_abs_diff_m", std::to_string(median));
  RecordProperty("p95_abs_diff_m", std::to_string(p95));
  EXPECT_LT(median, 0.003);
  EXPECT_LT(p95, 0.01);
  EXPECT_LT(static_cast<double>(mask_diff), 0.01 * static_cast<double>(a.range_m.size()));
  std::printf("egl vs embree: median %.4f m, p95 %.4f m, max %.3f m, mask differences %zu of %zu\n", median, p95, err.back(),
              mask_diff, a.range_m.size());
}

TEST(RenderTest, RendererNodePublishesCameraImagesWithDetectableTags) {
  if (std::string why; !eglAvailable(why)) GTEST_SKIP() << "no EGL rendering here: " << why;
  const auto scene = test::smallHall(false);
  const auto mesh = sim::MeshScene::fromScene(scene);
  lcm::LCM lcm("memq://");
  nodes::Bus bus(lcm, "test");
  nodes::SimClock clock(bus, {});
  nodes::HuskyConfig hc;
  hc.base.odometry_errors = false;
  nodes::HuskySim husky(bus, hc, nodes::CollisionMap::fromScene(scene));  // at (0, 0), yaw 0
  sensors::EmbreeLidar lidar(mesh, sim::ScanSpec::lidar(4.0, 4.0), false, 1);
  render::Marker m;
  m.id = 42;
  m.pose = render::wallMarkerPose(2.5, 0.2, 0.7, 180.0);
  render::CameraConfig cc;
  cc.camera_in_base = render::forwardCamera(0.3, 0.0, 0.6, 0.0);
  render::FboCamera cam(scene, {m}, cc);
  nodes::RendererConfig rc;
  rc.camera_period_us = 200000;
  rc.camera_in_base = cc.camera_in_base;
  rc.camera_png = true;
  nodes::RendererNode node(bus, rc, lidar, &cam);
  std::vector<bridge::CameraImage> images;
  bus.subscribe<ess_msgs::image_t>(msgs::kCameraImage, [&](const ess_msgs::image_t& im) {
    auto r = bridge::fromLcm(im);
    ASSERT_TRUE(r) << r.error;
    images.push_back(*r);
  });
  for (int i = 0; i < 45; ++i) {
    clock.publishTick();
    bus.drain();
  }
  ASSERT_EQ(images.size(), 3u);  // 0.01, 0.21, 0.41 s
  const auto& im = images.back();
  EXPECT_EQ(im.channels, 3);
  std::vector<std::uint8_t> gray(static_cast<std::size_t>(im.width * im.height));
  for (std::size_t i = 0; i < gray.size(); ++i) gray[i] = static_cast<std::uint8_t>((im.pixels[3 * i] + im.pixels[3 * i + 1] + im.pixels[3 * i + 2]) / 3);
  const auto dets = render::detectTag36h11(gray, im.width, im.height, im.fx, im.fy, im.cx, im.cy, m.size_m);
  ASSERT_EQ(dets.size(), 1u);
  EXPECT_EQ(dets[0].id, 42);
  const Eigen::Vector3d p = im.camera_pose_world * dets[0].tag_in_camera.translation();
  // 2.2 m and off-axis through the message path (PNG, RGB): the pipeline, not the accuracy test.
  EXPECT_LT((p - m.pose.translation()).norm(), 0.03) << p.transpose();
}
