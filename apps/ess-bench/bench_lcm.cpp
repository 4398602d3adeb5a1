#include "bench_lcm.hpp"

#include "ess/bridge/codec.hpp"
#include "ess/bridge/convert.hpp"
#include "ess/sensors/embree_lidar.hpp"
#include "ess/io/world_io.hpp"
#include "ess/render/camera.hpp"

#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <sched.h>
#include <thread>

namespace ess::bench {
namespace {

using Clock = std::chrono::steady_clock;
double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

world::Scene loadFactoryScene(const std::string& source_dir) {
  const auto w = io::loadWorld(source_dir + "/datasets/worlds/factory");
  return world::buildScene(w.hall, w.layout, w.templates, w.layout_path);
}

struct Counter {
  std::atomic<long> received{0}, last_seq{-1}, out_of_order{0};
  static void on(const lcm::ReceiveBuffer* rb, const std::string&, Counter* c) {
    ess_msgs::lidar_scan_t m;
    std::string err;
    if (!bridge::decode(rb->data, rb->data_size, m, err)) return;
    if (m.seq <= c->last_seq) ++c->out_of_order;
    c->last_seq = m.seq;
    ++c->received;
  }
};

}  // namespace

Json benchLcmThroughput(const std::string&) {
  Json j = Json::object();
  bool netns = false;
  if (unshare(CLONE_NEWNET) == 0 && std::system("ip link set lo up && ip route add 224.0.0.0/4 dev lo") == 0) netns = true;
  // A receive buffer of 16 MB (LCM's URL option; the kernel caps it at net.core.rmem_max).
  const std::string url = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=16777216";
  j["lcm_throughput.private_netns"] = netns;
  j["lcm_throughput.url"] = url;

  // A real-sized OS0-128 message.
  bridge::RangeImage r;
  r.rows = 128;
  r.cols = 2048;
  for (int k = 0; k < 128; ++k) r.elevation_rad.push_back(static_cast<float>((45.0 - k * 90.0 / 127.0) * M_PI / 180.0));
  r.range_m.resize(128u * 2048u);
  for (std::size_t i = 0; i < r.range_m.size(); ++i) r.range_m[i] = 0.5f + static_cast<float>((i * 7919u) % 40000u) * 0.001f;
  auto msg = bridge::toLcm(r);
  const auto probe = bridge::encode(msg);
  j["lcm_throughput.bytes_per_msg"] = static_cast<unsigned long>(probe.size());

  lcm::LCM pub(url), sub(url);
  if (!pub.good() || !sub.good()) throw std::runtime_error("lcm_throughput: LCM " + url + " unavailable");
  Counter c;
  sub.subscribeFunction("BENCH_LIDAR", &Counter::on, &c);
  std::atomic<bool> stop{false};
  std::thread rx([&] {
    while (!stop) sub.handleTimeout(50);
  });
  long seq = 0;
  auto run = [&](double rate_hz, int n) {
    c.received = 0;
    const auto t0 = Clock::now();
    for (int k = 0; k < n; ++k) {
      if (rate_hz > 0) std::this_thread::sleep_until(t0 + std::chrono::duration<double>(k / rate_hz));
      msg.seq = seq++;
      const auto buf = bridge::encode(msg);
      pub.publish("BENCH_LIDAR", buf.data(), static_cast<unsigned>(buf.size()));
    }
    const double pub_s = seconds(t0, Clock::now());
    // Drain.
    long before = -1;
    while (c.received != before) {
      before = c.received;
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
    }
    return std::make_pair(pub_s, static_cast<long>(c.received));
  };
  run(20, 10);  // warm-up
  double best = 0;
  Json rates = Json::object();
  for (double hz : {50.0, 100.0, 200.0, 400.0}) {
    const int n = static_cast<int>(hz * 2);  // 2 s each
    const auto [pub_s, got] = run(hz, n);
    const double achieved = n / pub_s;
    rates[std::to_string(static_cast<int>(hz)) + "_hz_lost"] = static_cast<long>(n - got);
    if (got == n) best = std::max(best, achieved);
  }
  const int n = 300;
  const auto [afap_s, afap_got] = run(0, n);
  stop = true;
  rx.join();
  j["lcm_throughput.msgs_per_s"] = best;
  j["lcm_throughput.target_msgs_per_s"] = 50.0;
  j["lcm_throughput.paced"] = rates;
  j["lcm_throughput.afap_published_per_s"] = n / afap_s;
  j["lcm_throughput.afap_lost"] = static_cast<long>(n - afap_got);
  j["lcm_throughput.afap_received_per_s"] = afap_got / afap_s;
  j["lcm_throughput.mb_per_s_at_best"] = best * static_cast<double>(probe.size()) / 1e6;
  return j;
}

namespace {
Json lidarRenderEgl(const std::string& source_dir);
}

Json benchLidarRenderEgl(const std::string& source_dir) {
  // A machine without EGL (no Mesa EGL, no device) must not fail the whole benchmark run.
  try {
    return lidarRenderEgl(source_dir);
  } catch (const std::exception& e) {
    Json j = Json::object();
    j["lidar_render.egl_error"] = std::string(e.what());
    return j;
  }
}

namespace {
Json lidarRenderEgl(const std::string& source_dir) {
  const auto scene = loadFactoryScene(source_dir);
  const auto spec = sim::ScanSpec::os0_128(1.0);
  const int views = 6, width = 512;
  const auto t_build = Clock::now();
  render::EglDepthLidar egl(scene, spec, views, width);
  const double build_s = seconds(t_build, Clock::now());
  const sim::MeshScene mesh = sim::MeshScene::fromScene(scene);
  sensors::EmbreeLidar embree(mesh, spec, false, 1);
  // Poses along the aisle by the start position.
  std::vector<Eigen::Isometry3d> poses;
  for (int k = 0; k < 10; ++k) {
    Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
    p.linear() = Eigen::AngleAxisd(0.1 * k, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    p.translation() = Eigen::Vector3d(scene.hall.start_xy.x() + 0.5 * k, scene.hall.start_xy.y(), 1.0);
    poses.push_back(p);
  }
  bridge::RangeImage a, b;
  egl.render(poses[0], b);  // warm-up
  const auto t0 = Clock::now();
  for (const auto& p : poses) egl.render(p, b);
  const double egl_s = seconds(t0, Clock::now());
  // Agreement on the last pose.
  embree.render(poses.back(), a);
  std::vector<double> err;
  std::size_t mask = 0;
  for (std::size_t i = 0; i < a.range_m.size(); ++i) {
    const bool ha = a.range_m[i] > 0, hb = b.range_m[i] > 0;
    if (ha != hb) ++mask;
    if (ha && hb) err.push_back(std::abs(a.range_m[i] - b.range_m[i]));
  }
  std::sort(err.begin(), err.end());
  Json j = Json::object();
  j["lidar_render.egl_scans_per_s"] = static_cast<double>(poses.size()) / egl_s;
  j["lidar_render.egl_seconds_per_scan"] = egl_s / static_cast<double>(poses.size());
  j["lidar_render.egl_views"] = views;
  j["lidar_render.egl_view_width_px"] = width;
  j["lidar_render.egl_setup_s"] = build_s;
  j["lidar_render.egl_device"] = std::getenv("MRPT_EGL_DEVICE") ? std::getenv("MRPT_EGL_DEVICE") : "EGL device 0 (Mesa software here)";
  j["lidar_render.egl_vs_embree_median_m"] = err.empty() ? 0.0 : err[err.size() / 2];
  j["lidar_render.egl_vs_embree_p95_m"] = err.empty() ? 0.0 : err[err.size() * 95 / 100];
  j["lidar_render.egl_vs_embree_mask_diff"] = static_cast<double>(mask) / static_cast<double>(a.range_m.size());
  return j;
}
}  // namespace

}  // namespace ess::bench
