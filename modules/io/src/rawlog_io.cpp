#include "ess/io/rawlog_io.hpp"

#include "ess/common/error.hpp"

#include <mrpt/io/CFileGZInputStream.h>
#include <mrpt/io/CFileGZOutputStream.h>
#include <mrpt/maps/CSimplePointsMap.h>
#include <mrpt/obs/CActionCollection.h>
#include <mrpt/obs/CActionRobotMovement2D.h>
#include <mrpt/obs/CObservation2DRangeScan.h>
#include <mrpt/obs/CObservation3DRangeScan.h>
#include <mrpt/obs/CObservationOdometry.h>
#include <mrpt/obs/CObservationPointCloud.h>
#include <mrpt/obs/CObservationVelodyneScan.h>
#include <mrpt/obs/CRawlog.h>
#include <mrpt/obs/CSensoryFrame.h>
#include <mrpt/poses/CPose3D.h>
#include <mrpt/serialization/CArchive.h>
#include <mrpt/system/datetime.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <unistd.h>

namespace ess::io {
namespace {

constexpr std::size_t kMaxMessages = 20;

std::int64_t toUtime(const mrpt::Clock::time_point& t) {
  if (t == INVALID_TIMESTAMP) return -1;
  return static_cast<std::int64_t>(std::llround(mrpt::Clock::toDouble(t) * 1e6));
}

mrpt::Clock::time_point fromUtime(std::int64_t u) { return mrpt::Clock::fromDouble(static_cast<double>(u) * 1e-6); }

Eigen::Isometry3d toIso(const mrpt::poses::CPose3D& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const auto R = p.getRotationMatrix();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = R(r, c);
  T.translation() = Eigen::Vector3d(p.x(), p.y(), p.z());
  return T;
}

mrpt::poses::CPose3D fromIso(const Eigen::Isometry3d& T) {
  mrpt::math::CMatrixDouble44 M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = T.matrix()(r, c);
  return mrpt::poses::CPose3D(M);
}

/// The MRPT class name without its namespace ("CObservation2DRangeScan").
std::string className(const mrpt::serialization::CSerializable& o) {
  const std::string n = o.GetRuntimeClass()->className;
  const auto k = n.rfind("::");
  return k == std::string::npos ? n : n.substr(k + 2);
}

bool finitePose(const Eigen::Isometry3d& T) { return T.matrix().allFinite(); }

class Reader {
 public:
  Reader(std::string path, RawlogReport& rep) : path_(std::move(path)), rep_(rep) {}

  void reject(long& counter, long entry, const std::string& why) {
    ++counter;
    if (rep_.messages.size() < kMaxMessages) rep_.messages.push_back(path_ + ": entry " + std::to_string(entry) + ": " + why);
  }

  void seen(const std::string& type) {
    if (std::find(rep_.types.begin(), rep_.types.end(), type) == rep_.types.end()) rep_.types.push_back(type);
  }

  /// Time order per stream: a record that goes back or repeats is left out.
  bool inOrder(std::int64_t utime, std::optional<std::int64_t>& last, long entry, const char* what) {
    if (last && utime == *last) {
      reject(rep_.rejected_repeated, entry, std::string(what) + " at t=" + std::to_string(utime) + " us repeats the previous timestamp");
      return false;
    }
    if (last && utime < *last) {
      reject(rep_.rejected_out_of_order, entry,
             std::string(what) + " at t=" + std::to_string(utime) + " us is older than the previous one (" + std::to_string(*last) + ")");
      return false;
    }
    last = utime;
    return true;
  }

  void laser(const mrpt::obs::CObservation::Ptr& obs, long entry, std::int64_t fallback_utime) {
    const std::string type = className(*obs);
    RawlogLaser L;
    L.type = type;
    L.label = obs->sensorLabel;
    L.utime = toUtime(obs->timestamp);
    if (L.utime < 0) L.utime = fallback_utime;
    mrpt::poses::CPose3D sp;
    obs->getSensorPose(sp);
    L.sensor_in_base = toIso(sp);
    if (!finitePose(L.sensor_in_base)) return reject(rep_.rejected_nan, entry, type + ": the sensor pose is not finite");
    const Eigen::Isometry3d base_to_sensor = L.sensor_in_base.inverse();
    if (auto s = std::dynamic_pointer_cast<mrpt::obs::CObservation2DRangeScan>(obs)) {
      const std::size_t n = s->getScanSize();
      if (n < 2) return reject(rep_.rejected_empty, entry, type + ": fewer than 2 rays");
      L.planar = true;
      L.max_range_m = s->maxRange;
      const double ap = s->aperture, inc = ap / static_cast<double>(n - 1);
      L.increment_rad = s->rightToLeft ? inc : -inc;
      L.angle0_rad = s->rightToLeft ? -0.5 * ap : 0.5 * ap;
      L.ranges_m.resize(n, 0.0f);
      for (std::size_t i = 0; i < n; ++i) {
        const float r = s->getScanRange(i);
        if (!std::isfinite(r)) {
          ++rep_.nan_points;
          continue;
        }
        if (!s->getScanRangeValidity(i) || r <= 0.0f) continue;
        L.ranges_m[i] = r;
        const double a = L.angle0_rad + static_cast<double>(i) * L.increment_rad;
        L.points_sensor.emplace_back(static_cast<float>(r * std::cos(a)), static_cast<float>(r * std::sin(a)), 0.0f);
      }
    } else {
      // Every other laser through MRPT's own projection (points in the vehicle frame).
      mrpt::maps::CSimplePointsMap m;
      m.insertionOptions.minDistBetweenLaserPoints = 0;
      m.insertionOptions.also_interpolate = false;
      if (auto v = std::dynamic_pointer_cast<mrpt::obs::CObservationVelodyneScan>(obs); v && v->point_cloud.size() == 0) {
        mrpt::obs::CObservationVelodyneScan::TGeneratePointCloudParameters gp;
        v->generatePointCloud(gp);
      }
      if (auto d = std::dynamic_pointer_cast<mrpt::obs::CObservation3DRangeScan>(obs)) d->load();
      m.insertObservation(*obs);
      const auto& xs = m.getPointsBufferRef_x();
      const auto& ys = m.getPointsBufferRef_y();
      const auto& zs = m.getPointsBufferRef_z();
      for (std::size_t i = 0; i < xs.size(); ++i) {
        const Eigen::Vector3d p(xs[i], ys[i], zs[i]);
        if (!p.allFinite()) {
          ++rep_.nan_points;
          continue;
        }
        L.points_sensor.push_back((base_to_sensor * p).cast<float>());
      }
    }
    if (L.points_sensor.empty()) return reject(rep_.rejected_empty, entry, type + ": no valid return");
    if (!inOrder(L.utime, last_laser_, entry, "laser")) return;
    RawlogRecord r;
    r.kind = RawlogRecord::Kind::Laser;
    r.laser = std::move(L);
    out_.push_back(std::move(r));
    ++rep_.lasers;
  }

  void odometry(const RawlogOdometry& o, long entry) {
    if (!std::isfinite(o.x_m) || !std::isfinite(o.y_m) || !std::isfinite(o.yaw_rad) || !std::isfinite(o.v_mps) || !std::isfinite(o.w_radps))
      return reject(rep_.rejected_nan, entry, "odometry is not finite");
    if (!inOrder(o.utime, last_odo_, entry, "odometry")) return;
    RawlogRecord r;
    r.kind = RawlogRecord::Kind::Odometry;
    r.odometry = o;
    out_.push_back(r);
    ++rep_.odometry;
  }

  void observation(const mrpt::obs::CObservation::Ptr& obs, long entry, std::int64_t fallback_utime) {
    const std::string type = className(*obs);
    seen(type);
    if (std::dynamic_pointer_cast<mrpt::obs::CObservation2DRangeScan>(obs) || std::dynamic_pointer_cast<mrpt::obs::CObservation3DRangeScan>(obs) ||
        std::dynamic_pointer_cast<mrpt::obs::CObservationPointCloud>(obs) || std::dynamic_pointer_cast<mrpt::obs::CObservationVelodyneScan>(obs))
      return laser(obs, entry, fallback_utime);
    if (auto o = std::dynamic_pointer_cast<mrpt::obs::CObservationOdometry>(obs)) {
      RawlogOdometry r;
      r.utime = toUtime(o->timestamp);
      if (r.utime < 0) r.utime = fallback_utime;
      r.x_m = o->odometry.x();
      r.y_m = o->odometry.y();
      r.yaw_rad = o->odometry.phi();
      r.has_velocity = o->hasVelocities;
      if (o->hasVelocities) {
        r.v_mps = o->velocityLocal.vx;
        r.w_radps = o->velocityLocal.omega;
      }
      return odometry(r, entry);
    }
    ++rep_.other;
  }

  /// An action collection: CActionRobotMovement2D increments integrated into an odometry pose,
  /// stamped with the action's time (or that of the sensory frame that follows it).
  void actions(mrpt::obs::CActionCollection& acts, std::int64_t utime_hint, long entry) {
    for (std::size_t i = 0; i < acts.size(); ++i) {
      mrpt::obs::CAction::Ptr a = acts.get(i);
      seen(className(*a));
      auto m = std::dynamic_pointer_cast<mrpt::obs::CActionRobotMovement2D>(a);
      if (!m) continue;
      const mrpt::poses::CPose2D d = m->poseChange->getMeanVal();
      if (!std::isfinite(d.x()) || !std::isfinite(d.y()) || !std::isfinite(d.phi())) {
        reject(rep_.rejected_nan, entry, "CActionRobotMovement2D: the increment is not finite");
        continue;
      }
      odo_ = odo_ + d;
      RawlogOdometry r;
      r.utime = toUtime(m->timestamp);
      if (r.utime < 0) r.utime = utime_hint;
      r.x_m = odo_.x();
      r.y_m = odo_.y();
      r.yaw_rad = odo_.phi();
      odometry(r, entry);
    }
  }

  std::vector<RawlogRecord> run() {
    namespace fs = std::filesystem;
    rep_.file = path_;
    if (!fs::is_regular_file(path_)) throw IoError(path_ + ": no such rawlog file");
    mrpt::io::CFileGZInputStream in;
    if (!in.open(path_)) throw IoError(path_ + ": cannot open the rawlog");
    auto ar = mrpt::serialization::archiveFrom(in);
    long entry = 0;
    for (;;) {
      mrpt::serialization::CSerializable::Ptr obj;
      const auto pos = in.getPosition();
      try {
        ar >> obj;
      } catch (const mrpt::serialization::CExceptionEOF&) {
        if (in.getPosition() != pos) throw IoError(path_ + ": truncated after entry " + std::to_string(entry) + " (an object ends early)");
        break;
      } catch (const std::exception& e) {
        if (in.checkEOF() || in.getPosition() != pos)
          throw IoError(path_ + ": truncated or corrupt after entry " + std::to_string(entry) + " (" + firstLine(e.what()) + ")");
        throw IoError(path_ + ": not a rawlog or corrupt at entry " + std::to_string(entry) + " (" + firstLine(e.what()) + ")");
      }
      ++entry;
      ++rep_.entries;
      if (auto acts = std::dynamic_pointer_cast<mrpt::obs::CActionCollection>(obj)) {
        pending_actions_ = acts;  // stamped once its sensory frame is read
        pending_entry_ = entry;
      } else if (auto sf = std::dynamic_pointer_cast<mrpt::obs::CSensoryFrame>(obj)) {
        std::int64_t t = -1;
        for (const auto& o : *sf)
          if (o && toUtime(o->timestamp) >= 0) {
            t = toUtime(o->timestamp);
            break;
          }
        if (t < 0) t = last_time_ + 1;
        if (pending_actions_) actions(*pending_actions_, t, pending_entry_);
        pending_actions_.reset();
        for (const auto& o : *sf)
          if (o) observation(o, entry, t);
        last_time_ = t;
      } else if (auto o = std::dynamic_pointer_cast<mrpt::obs::CObservation>(obj)) {
        const std::int64_t t = toUtime(o->timestamp);
        observation(o, entry, t >= 0 ? t : last_time_ + 1);
        if (t >= 0) last_time_ = t;
      } else if (obj) {
        seen(className(*obj));
        ++rep_.other;
      }
    }
    if (pending_actions_) actions(*pending_actions_, last_time_ + 1, pending_entry_);
    if (entry == 0) throw IoError(path_ + ": empty or not a rawlog (no object could be read)");
    if (rep_.lasers == 0) {
      std::string types;
      for (const auto& t : rep_.types) types += (types.empty() ? "" : ", ") + t;
      throw IoError(path_ + ": no laser observation (CObservation2DRangeScan, CObservation3DRangeScan, CObservationPointCloud or "
                            "CObservationVelodyneScan) among " + std::to_string(entry) + " entries" + (types.empty() ? "" : " of " + types) +
                    (rep_.rejected() ? "; " + std::to_string(rep_.rejected()) + " rejected" : ""));
    }
    // One stream in time order (stable: a laser and its odometry at one time keep file order).
    std::stable_sort(out_.begin(), out_.end(), [](const RawlogRecord& a, const RawlogRecord& b) { return a.utime() < b.utime(); });
    return std::move(out_);
  }

 private:
  static std::string firstLine(const std::string& s) { return s.substr(0, s.find('\n')); }

  std::string path_;
  RawlogReport& rep_;
  std::vector<RawlogRecord> out_;
  std::optional<std::int64_t> last_laser_, last_odo_;
  std::int64_t last_time_ = 0;
  mrpt::obs::CActionCollection::Ptr pending_actions_;
  long pending_entry_ = 0;
  mrpt::poses::CPose2D odo_{0, 0, 0};
};

}  // namespace

std::vector<RawlogRecord> readRawlog(const std::string& path, RawlogReport* report) {
  RawlogReport local;
  Reader r(path, report ? *report : local);
  return r.run();
}

std::int64_t rawlogTimeOffset(const std::vector<RawlogRecord>& records) {
  for (const auto& r : records)
    if (r.utime() < 1'000'000'000'000LL) return kSimEpochUs;  // before 1970-01-12: a simulated clock
  return 0;
}

void writeRawlog(const std::string& path, const std::vector<RawlogRecord>& records, std::int64_t off) {
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  try {
    {
      mrpt::io::CFileGZOutputStream out;
      if (!out.open(tmp)) throw IoError(path + ": cannot write");
      auto ar = mrpt::serialization::archiveFrom(out);
      for (const auto& r : records) {
        if (r.kind == RawlogRecord::Kind::Odometry) {
          auto o = mrpt::obs::CObservationOdometry::Create();
          o->sensorLabel = "ODOMETRY";
          o->timestamp = fromUtime(r.odometry.utime + off);
          o->odometry = mrpt::poses::CPose2D(r.odometry.x_m, r.odometry.y_m, r.odometry.yaw_rad);
          o->hasVelocities = r.odometry.has_velocity;
          o->velocityLocal = mrpt::math::TTwist2D(r.odometry.v_mps, 0.0, r.odometry.w_radps);
          ar << *o;
          continue;
        }
        const auto& L = r.laser;
        if (L.planar) {
          auto s = mrpt::obs::CObservation2DRangeScan::Create();
          s->sensorLabel = L.label.empty() ? "LIDAR" : L.label;
          s->timestamp = fromUtime(L.utime + off);
          s->setSensorPose(fromIso(L.sensor_in_base));
          const std::size_t n = L.ranges_m.size();
          s->resizeScan(n);
          s->aperture = static_cast<float>(std::abs(L.increment_rad) * static_cast<double>(n - 1));
          s->rightToLeft = L.increment_rad > 0;
          s->maxRange = L.max_range_m;
          for (std::size_t i = 0; i < n; ++i) {
            s->setScanRange(i, L.ranges_m[i]);
            s->setScanRangeValidity(i, L.ranges_m[i] > 0 && L.ranges_m[i] < L.max_range_m);
          }
          ar << *s;
        } else {
          auto p = mrpt::obs::CObservationPointCloud::Create();
          p->sensorLabel = L.label.empty() ? "LIDAR" : L.label;
          p->timestamp = fromUtime(L.utime + off);
          p->sensorPose = fromIso(L.sensor_in_base);
          auto pts = mrpt::maps::CSimplePointsMap::Create();
          pts->reserve(L.points_sensor.size());
          for (const auto& q : L.points_sensor) pts->insertPointFast(q.x(), q.y(), q.z());
          p->pointcloud = pts;
          ar << *p;
        }
      }
    }
    std::filesystem::rename(tmp, path);
  } catch (const IoError&) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw;
  } catch (const std::exception& e) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw IoError(path + ": cannot write the rawlog: " + e.what());
  }
}

}  // namespace ess::io
