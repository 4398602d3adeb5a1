#include "ess/render/camera.hpp"

#include "ess/raycast/scanner_model.hpp"

#include <mrpt/img/CImage.h>
#include <mrpt/img/TCamera.h>
#include <mrpt/math/CMatrixF.h>
#include <mrpt/opengl/CFBORender.h>
#include <mrpt/opengl/COpenGLScene.h>
#include <mrpt/opengl/CSetOfTriangles.h>
#include <mrpt/opengl/CTexturedPlane.h>
#include <mrpt/poses/CPose3D.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <stdexcept>

namespace ess::render {
namespace {

constexpr double kDeg = M_PI / 180.0;

mrpt::poses::CPose3D toMrpt(const Eigen::Isometry3d& p) {
  mrpt::math::CMatrixDouble44 m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = p.matrix()(r, c);
  return mrpt::poses::CPose3D(m);
}

mrpt::img::TColor labelColor(int label) {
  if (label < 0) return mrpt::img::TColor(200, 200, 195);
  const unsigned h = static_cast<unsigned>(label) * 2654435761u;
  return mrpt::img::TColor(static_cast<uint8_t>(80 + (h & 0x7f)), static_cast<uint8_t>(80 + ((h >> 8) & 0x7f)),
                           static_cast<uint8_t>(80 + ((h >> 16) & 0x7f)));
}

void addMesh(mrpt::opengl::COpenGLScene& gl, const world::Mesh& mesh, int label) {
  auto tris = mrpt::opengl::CSetOfTriangles::Create();
  const auto col = labelColor(label);
  for (const auto& f : mesh.faces) {
    const auto& a = mesh.vertices[static_cast<std::size_t>(f[0])];
    const auto& b = mesh.vertices[static_cast<std::size_t>(f[1])];
    const auto& c = mesh.vertices[static_cast<std::size_t>(f[2])];
    mrpt::opengl::TTriangle t(mrpt::math::TPoint3Df(a.x(), a.y(), a.z()), mrpt::math::TPoint3Df(b.x(), b.y(), b.z()),
                              mrpt::math::TPoint3Df(c.x(), c.y(), c.z()));
    t.setColor(col);
    t.computeNormals();
    tris->insertTriangle(t);
  }
  gl.insert(tris);
}

}  // namespace

double CameraConfig::fx() const { return 0.5 * width / std::tan(0.5 * hfov_deg * kDeg); }

Eigen::Isometry3d forwardCamera(double x, double y, double z, double pitch_deg) {
  // Camera axes in the base frame: z (forward) = +x, x (right) = -y, y (down) = -z; then pitch.
  Eigen::Matrix3d R;
  R.col(0) = -Eigen::Vector3d::UnitY();
  R.col(1) = -Eigen::Vector3d::UnitZ();
  R.col(2) = Eigen::Vector3d::UnitX();
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = Eigen::AngleAxisd(pitch_deg * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix() * R;
  p.translation() = Eigen::Vector3d(x, y, z);
  return p;
}

struct GlWorld::Impl {
  mrpt::opengl::COpenGLScene gl;
};

GlWorld::GlWorld(const world::Scene& scene, const std::vector<Marker>& markers) : impl_(std::make_unique<Impl>()) {
  auto& gl = impl_->gl;
  gl.getViewport()->setCustomBackgroundColor(mrpt::img::TColorf(0.6f, 0.7f, 0.8f));
  auto& L = gl.getViewport()->lightParameters();
  L.ambient = {0.55f, 0.55f, 0.55f, 1.0f};
  L.diffuse = {0.5f, 0.5f, 0.5f, 1.0f};
  addMesh(gl, scene.shell, -1);
  for (const auto& o : scene.objects) addMesh(gl, o.mesh, o.id);
  for (const auto& m : markers) {
    int cells = 0;
    const auto bmp = tag36h11Bitmap(m.id, cells);
    // kTexelsPerCell texels per cell, sampled linearly: edges are smooth as through a lens (a
    // quantized crisp edge biases AprilTag's edge refinement by ~1/2 pixel). The texture's first
    // row lands at the plane's y-min (the bottom): flip so that the tag reads upright.
    constexpr int kTexelsPerCell = 16;
    const int n = cells * kTexelsPerCell;
    mrpt::img::CImage im(n, n, mrpt::img::CH_GRAY);
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x)
        *im.ptr<uint8_t>(x, n - 1 - y) = bmp[static_cast<std::size_t>((y / kTexelsPerCell) * cells + x / kTexelsPerCell)];
    auto plane = mrpt::opengl::CTexturedPlane::Create();
    const double half = 0.5 * m.size_m * cells / (cells - 2);  // the image includes the white ring
    plane->setPlaneCorners(static_cast<float>(-half), static_cast<float>(half), static_cast<float>(-half), static_cast<float>(half));
    plane->assignImage(im);
    plane->enableTextureLinearInterpolation(true);
    plane->CRenderizableShaderTexturedTriangles::enableLight(false);
    // Lifted 2 mm off the surface it is stuck on (no z-fighting).
    Eigen::Isometry3d p = m.pose * Eigen::Translation3d(0, 0, 0.002);
    plane->setPose(toMrpt(p));
    gl.insert(plane);
  }
}

GlWorld::~GlWorld() = default;

struct FboCamera::Impl {
  GlWorld world;
  mrpt::opengl::CFBORender fbo;
  Impl(const world::Scene& s, const std::vector<Marker>& m, const CameraConfig& c)
      : world(s, m), fbo(static_cast<unsigned>(c.width * c.supersample), static_cast<unsigned>(c.height * c.supersample)) {}
};

FboCamera::FboCamera(const world::Scene& scene, const std::vector<Marker>& markers, const CameraConfig& cfg)
    : impl_(std::make_unique<Impl>(scene, markers, cfg)), cfg_(cfg) {
  if (cfg.supersample < 1 || cfg.supersample > 4) throw std::invalid_argument("CameraConfig: supersample must be 1..4");
  auto& cam = impl_->fbo.getCamera(impl_->world.impl().gl);
  mrpt::img::TCamera K;
  const int s = cfg.supersample;
  K.ncols = static_cast<uint32_t>(cfg.width * s);
  K.nrows = static_cast<uint32_t>(cfg.height * s);
  // Pixel (u, v) of the final image covers [u, u+1) x [v, v+1): the same in the big one, scaled.
  K.setIntrinsicParamsFromValues(cfg.fx() * s, cfg.fx() * s, cfg.cx() * s, cfg.cy() * s);
  cam.setProjectiveFromPinhole(K);
  cam.set6DOFMode(true);
  impl_->world.impl().gl.getViewport()->setViewportClipDistances(0.05f, 200.0f);
}

FboCamera::~FboCamera() = default;

sensors::CameraImage FboCamera::render(const Eigen::Isometry3d& pose) { return render(pose, nullptr); }

sensors::CameraImage FboCamera::render(const Eigen::Isometry3d& pose, std::vector<float>* depth) {
  auto& gl = impl_->world.impl().gl;
  // MRPT's 6-DOF camera pose is that of the vision frame (x right, y down, z forward).
  impl_->fbo.getCamera(gl).setPose(toMrpt(pose));
  mrpt::img::CImage big;
  mrpt::math::CMatrixFloat dbig;
  if (depth) impl_->fbo.render_RGBD(gl, big, dbig); else impl_->fbo.render_RGB(gl, big);
  const int s = cfg_.supersample;
  mrpt::img::CImage rgb;
  if (s > 1) {
    cv::Mat small;
    cv::resize(big.asCvMatRef(), small, cv::Size(cfg_.width, cfg_.height), 0, 0, cv::INTER_AREA);
    rgb = mrpt::img::CImage(small, mrpt::img::DEEP_COPY);
  } else {
    rgb = big;
  }
  sensors::CameraImage out;
  out.width = cfg_.width;
  out.height = cfg_.height;
  out.channels = cfg_.gray ? 1 : 3;
  out.fx = out.fy = cfg_.fx();
  out.cx = cfg_.cx();
  out.cy = cfg_.cy();
  out.camera_pose_world = pose;
  out.pixels.resize(static_cast<std::size_t>(out.width) * out.height * out.channels);
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x) {
      const uint8_t* px = rgb.ptr<uint8_t>(x, y);  // BGR
      const std::size_t i = static_cast<std::size_t>(y * out.width + x);
      if (cfg_.gray) {
        out.pixels[i] = static_cast<uint8_t>(std::lround(0.114 * px[0] + 0.587 * px[1] + 0.299 * px[2]));
      } else {
        out.pixels[3 * i] = px[2];
        out.pixels[3 * i + 1] = px[1];
        out.pixels[3 * i + 2] = px[0];
      }
    }
  if (depth) {
    depth->resize(static_cast<std::size_t>(out.width) * out.height);
    for (int y = 0; y < out.height; ++y)
      for (int x = 0; x < out.width; ++x) (*depth)[static_cast<std::size_t>(y * out.width + x)] = dbig(y * s + s / 2, x * s + s / 2);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------

struct EglDepthLidar::Impl {
  GlWorld world;
  mrpt::opengl::CFBORender fbo;
  int views, w, h;
  double f, cx, cy;
  std::vector<std::pair<double, double>> bands;  // near/far clip of each depth pass
  std::vector<Eigen::Vector3f> dirs;       // sensor frame, row-major (rows x cols)
  std::vector<int> view_of;                 // per beam
  std::vector<Eigen::Vector3d> cam_dir;     // per beam, in its view's camera frame
  std::vector<Eigen::Matrix3d> view_rot;    // camera -> sensor per view
  Impl(const world::Scene& s, int v, int width, int height) : world(s, {}), fbo(static_cast<unsigned>(width), static_cast<unsigned>(height)), views(v), w(width), h(height) {}
};

EglDepthLidar::EglDepthLidar(const world::Scene& scene, sim::ScanSpec spec, int views, int view_width_px) : spec_(std::move(spec)) {
  if (spec_.model.h_fov_deg != 360.0) throw std::invalid_argument("EglDepthLidar: the LiDAR must cover 360 deg");
  if (views < 4) throw std::invalid_argument("EglDepthLidar: at least 4 views");
  const auto dirs = raycast::directionSet(spec_.model);
  cols_ = static_cast<int>(std::ceil(spec_.model.h_fov_deg / spec_.model.h_res_deg - 1e-6));
  rows_ = static_cast<int>(dirs.size()) / cols_;
  // A view spans 360/views deg horizontally; vertically it must hold the highest beam at the
  // view's edge: tan(el_max) / cos(half width).
  const double half = M_PI / views;
  double max_el = 0;
  for (const auto& d : dirs) max_el = std::max(max_el, std::abs(std::asin(std::clamp(static_cast<double>(d.z()), -1.0, 1.0))));
  const double tx = std::tan(half) * 1.02, ty = std::tan(max_el) / std::cos(half) * 1.02;
  const int W = view_width_px, H = static_cast<int>(std::ceil(W * ty / tx / 2.0)) * 2;
  impl_ = std::make_unique<Impl>(scene, views, W, H);
  auto& I = *impl_;
  I.f = 0.5 * W / tx;
  I.cx = 0.5 * W;
  I.cy = 0.5 * H;
  // Depth bands with a near/far ratio of ~5 each (the depth read back loses precision as
  // z^2 / near): the nearest band that sees something wins.
  const double near = std::max(0.05, 0.8 * spec_.model.min_range_m * std::cos(half)), far = spec_.model.max_range_m * 1.05;
  for (double lo = near; lo < far;) {
    const double hi = std::min(far, std::max(2.5, lo * 5.0));
    I.bands.emplace_back(lo, hi);
    if (hi >= far) break;
    lo = hi * 0.8;
  }
  I.dirs = dirs;
  for (int k = 0; k < views; ++k) {
    const double az = -M_PI + (k + 0.5) * 2 * M_PI / views;  // view centres
    const Eigen::Vector3d fwd(std::cos(az), std::sin(az), 0.0), up = Eigen::Vector3d::UnitZ();
    Eigen::Matrix3d R;  // camera -> sensor: x right, y down, z forward
    R.col(2) = fwd;
    R.col(1) = -up;
    R.col(0) = R.col(1).cross(R.col(2));
    I.view_rot.push_back(R);
  }
  I.view_of.resize(dirs.size());
  I.cam_dir.resize(dirs.size());
  for (std::size_t i = 0; i < dirs.size(); ++i) {
    const Eigen::Vector3d d = dirs[i].cast<double>().normalized();
    double az = std::atan2(d.y(), d.x());
    int k = static_cast<int>(std::floor((az + M_PI) / (2 * M_PI / views)));
    k = std::clamp(k, 0, views - 1);
    I.view_of[i] = k;
    I.cam_dir[i] = I.view_rot[static_cast<std::size_t>(k)].transpose() * d;
  }
  auto& cam = I.fbo.getCamera(I.world.impl().gl);
  mrpt::img::TCamera K;
  K.ncols = static_cast<uint32_t>(W);
  K.nrows = static_cast<uint32_t>(H);
  K.setIntrinsicParamsFromValues(I.f, I.f, I.cx, I.cy);
  cam.setProjectiveFromPinhole(K);
  cam.set6DOFMode(true);
}

EglDepthLidar::~EglDepthLidar() = default;

void EglDepthLidar::render(const Eigen::Isometry3d& pose, sensors::RangeImage& out) {
  auto& I = *impl_;
  auto& gl = I.world.impl().gl;
  auto& cam = I.fbo.getCamera(gl);
  out.sensor = spec_.model.name + "-egl";
  out.sensor_pose_world = pose;
  out.min_range_m = static_cast<float>(spec_.model.min_range_m);
  out.max_range_m = static_cast<float>(spec_.model.max_range_m);
  out.azimuth0_rad = static_cast<float>(-M_PI);
  out.rows = rows_;
  out.cols = cols_;
  out.elevation_rad.resize(static_cast<std::size_t>(rows_));
  for (int r = 0; r < rows_; ++r)
    out.elevation_rad[static_cast<std::size_t>(r)] = std::asin(std::clamp(I.dirs[static_cast<std::size_t>(r) * cols_].z(), -1.0f, 1.0f));
  out.range_m.assign(I.dirs.size(), 0.0f);
  std::vector<mrpt::math::CMatrixFloat> D(I.bands.size());
  for (int k = 0; k < I.views; ++k) {
    Eigen::Isometry3d cp = pose;
    cp.linear() = pose.linear() * I.view_rot[static_cast<std::size_t>(k)];
    cam.setPose(toMrpt(cp));
    for (std::size_t b = 0; b < I.bands.size(); ++b) {
      gl.getViewport()->setViewportClipDistances(static_cast<float>(I.bands[b].first), static_cast<float>(I.bands[b].second));
      I.fbo.render_depth(gl, D[b]);
    }
    auto sample = [&](const mrpt::math::CMatrixFloat& Z, double u, double v) -> double {
      // Bilinear in inverse depth over the 4 neighbours; any empty neighbour: nearest only.
      const int u0 = static_cast<int>(std::floor(u - 0.5)), v0 = static_cast<int>(std::floor(v - 0.5));
      const double a = u - 0.5 - u0, b = v - 0.5 - v0;
      double acc = 0, wsum = 0;
      bool hole = false;
      for (int dv = 0; dv < 2; ++dv)
        for (int du = 0; du < 2; ++du) {
          const int x = std::clamp(u0 + du, 0, I.w - 1), y = std::clamp(v0 + dv, 0, I.h - 1);
          const double z = Z(y, x);
          if (!(z > 0)) { hole = true; continue; }
          const double wgt = (du ? a : 1 - a) * (dv ? b : 1 - b);
          acc += wgt / z;
          wsum += wgt;
        }
      if (hole) {
        const int x = std::clamp(static_cast<int>(u), 0, I.w - 1), y = std::clamp(static_cast<int>(v), 0, I.h - 1);
        return Z(y, x);
      }
      return wsum > 0 ? wsum / acc : 0.0;
    };
    for (std::size_t i = 0; i < I.dirs.size(); ++i) {
      if (I.view_of[i] != k) continue;
      const Eigen::Vector3d& c = I.cam_dir[i];
      const double u = I.cx + I.f * c.x() / c.z(), v = I.cy + I.f * c.y() / c.z();
      double z = 0;
      for (std::size_t b = 0; b < I.bands.size() && !(z > 0); ++b) {
        z = sample(D[b], u, v);
        if (b + 1 < I.bands.size() && z > I.bands[b + 1].first / 0.8 * 0.99) z = 0;  // the next band measures it better
      }
      if (!(z > 0)) continue;
      const double range = z / c.z();
      if (range >= spec_.model.min_range_m && range <= spec_.model.max_range_m) out.range_m[i] = static_cast<float>(range);
    }
  }
}

}  // namespace ess::render
