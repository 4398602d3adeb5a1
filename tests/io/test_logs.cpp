// The rawlog and LCM-log readers (issue #12): small files written here with MRPT
// (CFileGZOutputStream, CRawlog's sensory-frame layout) and with lcm::LogFile, then bad input:
// truncated, no laser, NaN, out-of-order and repeated timestamps.
#include "ess/common/error.hpp"
#include "ess/io/lcm_log.hpp"
#include "ess/io/rawlog_io.hpp"
#include "test_util.hpp"

#include <mrpt/io/CFileGZOutputStream.h>
#include <mrpt/obs/CActionCollection.h>
#include <mrpt/obs/CActionRobotMovement2D.h>
#include <mrpt/obs/CObservation2DRangeScan.h>
#include <mrpt/obs/CObservationComment.h>
#include <mrpt/obs/CRawlog.h>
#include <mrpt/obs/CSensoryFrame.h>
#include <mrpt/serialization/CArchive.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

using namespace ess;

namespace {

/// A 181-ray scan over 180 deg of a wall 4 m ahead, at t seconds; sensor 0.2 m ahead of the base.
mrpt::obs::CObservation2DRangeScan::Ptr scanAt(double t, float nan_ray = -1) {
  auto s = mrpt::obs::CObservation2DRangeScan::Create();
  s->sensorLabel = "LASER";
  s->timestamp = mrpt::Clock::fromDouble(t);
  s->aperture = static_cast<float>(M_PI);
  s->rightToLeft = true;
  s->maxRange = 30.0f;
  s->setSensorPose(mrpt::poses::CPose3D(0.2, 0, 0.3, 0, 0, 0));
  s->resizeScan(181);
  for (int i = 0; i < 181; ++i) {
    const double a = -M_PI / 2 + i * M_PI / 180.0;
    const double r = std::abs(std::cos(a)) > 0.1 ? 4.0 / std::abs(std::cos(a)) : 0.0;
    s->setScanRange(i, static_cast<float>(std::min(r, 29.0)));
    s->setScanRangeValidity(i, r > 0 && r < 29.0);
  }
  if (nan_ray >= 0) s->setScanRange(static_cast<std::size_t>(nan_ray), std::numeric_limits<float>::quiet_NaN());
  return s;
}

/// A rawlog of the sensory-frame layout (CRawlog's): action (odometry increment), frame (scan).
void writeSfRawlog(const std::string& path, const std::vector<double>& times, bool with_laser = true) {
  mrpt::obs::CRawlog log;
  for (double t : times) {
    mrpt::obs::CActionRobotMovement2D mv;
    mrpt::obs::CActionRobotMovement2D::TMotionModelOptions opts;
    mv.computeFromOdometry(mrpt::poses::CPose2D(0.1, 0, 0.01), opts);
    mv.timestamp = mrpt::Clock::fromDouble(t);
    mrpt::obs::CActionCollection acts;
    acts.insert(mv);
    mrpt::obs::CSensoryFrame sf;
    if (with_laser) sf.insert(scanAt(t));
    else {
      auto c = mrpt::obs::CObservationComment::Create();
      c->text = "no laser here";
      c->timestamp = mrpt::Clock::fromDouble(t);
      sf.insert(c);
    }
    log.insert(acts);
    log.insert(sf);
  }
  ASSERT_TRUE(log.saveToRawLogFile(path));
}

std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return {};
}

}  // namespace

TEST(RawlogTest, ReadsTheSensoryFrameLayoutWithOdometryIncrements) {
  test::TempDir dir;
  const std::string f = dir / "a.rawlog";
  writeSfRawlog(f, {100.0, 100.1, 100.2, 100.3});
  io::RawlogReport rep;
  const auto recs = io::readRawlog(f, &rep);
  EXPECT_EQ(rep.lasers, 4);
  EXPECT_EQ(rep.odometry, 4);
  EXPECT_EQ(rep.rejected(), 0);
  ASSERT_EQ(recs.size(), 8u);
  const io::RawlogLaser* first = nullptr;
  const io::RawlogOdometry* last_odo = nullptr;
  for (const auto& r : recs) {
    if (r.kind == io::RawlogRecord::Kind::Laser && !first) first = &r.laser;
    if (r.kind == io::RawlogRecord::Kind::Odometry) last_odo = &r.odometry;
  }
  ASSERT_TRUE(first && last_odo);
  EXPECT_TRUE(first->planar);
  EXPECT_EQ(first->ranges_m.size(), 181u);
  EXPECT_NEAR(first->angle0_rad, -M_PI / 2, 1e-6);
  EXPECT_NEAR(first->increment_rad, M_PI / 180, 1e-6);
  EXPECT_NEAR(first->sensor_in_base.translation().z(), 0.3, 1e-9);
  EXPECT_EQ(first->utime, 100'000'000);
  // The ray straight ahead hits the wall at 4 m in the sensor frame.
  EXPECT_NEAR(first->ranges_m[90], 4.0f, 1e-4);
  // Four increments of (0.1, 0, 0.01) composed.
  EXPECT_NEAR(last_odo->yaw_rad, 0.04, 1e-9);
  EXPECT_NEAR(last_odo->x_m, 0.4, 0.01);
}

TEST(RawlogTest, RoundTripsThroughTheWriter) {
  test::TempDir dir;
  writeSfRawlog(dir / "a.rawlog", {5.0, 5.1});
  const auto recs = io::readRawlog(dir / "a.rawlog");
  io::writeRawlog(dir / "b.rawlog", recs);
  io::RawlogReport rep;
  const auto back = io::readRawlog(dir / "b.rawlog", &rep);
  ASSERT_EQ(back.size(), recs.size());
  EXPECT_EQ(rep.types[0], "CObservationOdometry");
  for (std::size_t i = 0; i < back.size(); ++i) {
    EXPECT_EQ(back[i].utime(), recs[i].utime());
    if (back[i].kind == io::RawlogRecord::Kind::Laser) EXPECT_EQ(back[i].laser.points_sensor.size(), recs[i].laser.points_sensor.size());
  }
}

TEST(RawlogTest, NoLaserIsAnErrorNamingTheFile) {
  test::TempDir dir;
  writeSfRawlog(dir / "c.rawlog", {1.0, 2.0}, false);
  const std::string e = errorOf([&] { io::readRawlog(dir / "c.rawlog"); });
  EXPECT_NE(e.find("c.rawlog: no laser observation"), std::string::npos) << e;
  EXPECT_NE(e.find("CObservationComment"), std::string::npos) << e;
}

TEST(RawlogTest, TruncatedOrNotARawlogIsAnErrorNamingTheFile) {
  test::TempDir dir;
  writeSfRawlog(dir / "a.rawlog", {1.0, 1.1, 1.2, 1.3, 1.4, 1.5});
  // Uncompress-free truncation: cut the (gzip) file in the middle.
  const auto full = io::readRawlog(dir / "a.rawlog").size();
  EXPECT_EQ(full, 12u);
  std::string bytes = test::slurp(dir / "a.rawlog");
  test::writeText(dir / "t.rawlog", bytes.substr(0, bytes.size() / 2));
  const std::string e = errorOf([&] { io::readRawlog(dir / "t.rawlog"); });
  EXPECT_NE(e.find("t.rawlog: truncated"), std::string::npos) << e;
  test::writeText(dir / "x.rawlog", "this is not a rawlog at all\n");
  const std::string e2 = errorOf([&] { io::readRawlog(dir / "x.rawlog"); });
  EXPECT_NE(e2.find("x.rawlog"), std::string::npos) << e2;
  EXPECT_FALSE(e2.empty());
  EXPECT_NE(errorOf([&] { io::readRawlog(dir / "missing.rawlog"); }).find("missing.rawlog"), std::string::npos);
}

TEST(RawlogTest, NanAndBadTimestampsAreCountedRejections) {
  test::TempDir dir;
  const std::string f = dir / "bad.rawlog";
  {
    mrpt::io::CFileGZOutputStream out(f);
    auto ar = mrpt::serialization::archiveFrom(out);
    ar << *scanAt(1.0);
    ar << *scanAt(1.1, 90);   // one NaN ray: dropped, the scan kept
    ar << *scanAt(1.1);       // repeated
    ar << *scanAt(1.05);      // back in time
    auto s = scanAt(1.2);     // every ray NaN: no return
    for (std::size_t i = 0; i < s->getScanSize(); ++i) s->setScanRange(i, std::numeric_limits<float>::quiet_NaN());
    ar << *s;
    auto p = scanAt(1.3);     // a NaN sensor pose
    p->setSensorPose(mrpt::poses::CPose3D(std::nan(""), 0, 0, 0, 0, 0));
    ar << *p;
    ar << *scanAt(1.4);
  }
  io::RawlogReport rep;
  const auto recs = io::readRawlog(f, &rep);
  EXPECT_EQ(rep.lasers, 3);
  EXPECT_EQ(rep.rejected_repeated, 1);
  EXPECT_EQ(rep.rejected_out_of_order, 1);
  EXPECT_EQ(rep.rejected_empty, 1);
  EXPECT_EQ(rep.rejected_nan, 1);
  EXPECT_EQ(rep.nan_points, 1 + 181);
  ASSERT_EQ(rep.messages.size(), 4u);
  EXPECT_NE(rep.messages[0].find("bad.rawlog: entry 3: laser at t="), std::string::npos) << rep.messages[0];
  for (std::size_t i = 1; i < recs.size(); ++i) EXPECT_GT(recs[i].utime(), recs[i - 1].utime());
}

TEST(RawlogTest, ReadsMrptsTelecomDataset) {
  const std::string f = "/usr/share/mrpt/datasets/2006-01ENE-21-SENA_Telecom Faculty_one_loop_only.rawlog";
  if (!std::filesystem::exists(f)) GTEST_SKIP() << "MRPT's datasets are not installed";
  io::RawlogReport rep;
  const auto recs = io::readRawlog(f, &rep);
  EXPECT_EQ(rep.lasers, 225);  // rawlog-edit --info: 449 objects, 225 sensory frames
  EXPECT_GT(rep.odometry, 200);
}

TEST(LcmLogTest, ReadsBackWhatWasWrittenAndCountsTimestampsGoingBack) {
  test::TempDir dir;
  const std::string f = dir / "a.lcm";
  {
    io::LcmLogWriter w(f);
    const char a[] = "abc", b[] = "defg";
    w.write(10, "A", a, 3);
    w.write(20, "B", b, 4);
    w.write(20, "A", a, 3);  // repeated
    w.write(15, "B", b, 4);  // back
    w.close();
  }
  io::LcmLogReport rep;
  const auto ev = io::readLcmLog(f, &rep);
  ASSERT_EQ(ev.size(), 4u);
  EXPECT_EQ(ev[1].channel, "B");
  EXPECT_EQ(std::string(ev[1].data.begin(), ev[1].data.end()), "defg");
  EXPECT_EQ(rep.timestamps_repeated, 1);
  EXPECT_EQ(rep.timestamps_back, 1);
}

namespace {
// An LCM log of five events of 1000 bytes on channel CH.
void writeFiveEvents(const std::string& f) {
  io::LcmLogWriter w(f);
  std::vector<char> big(1000, 'x');
  for (int i = 0; i < 5; ++i) w.write(i, "CH", big.data(), big.size());
  w.close();
}
}  // namespace

TEST(LcmLogTest, TruncatedOrNotALogIsAnErrorNamingTheFile) {
  test::TempDir dir;
  const std::string f = dir / "a.lcm";
  writeFiveEvents(f);
  const std::string bytes = test::slurp(f);
  test::writeText(dir / "t.lcm", bytes.substr(0, bytes.size() - 300));
  const std::string e = errorOf([&] { io::readLcmLog(dir / "t.lcm"); });
  EXPECT_NE(e.find("t.lcm: truncated or corrupt after event 4"), std::string::npos) << e;
  test::writeText(dir / "n.lcm", "hello");
  EXPECT_NE(errorOf([&] { io::readLcmLog(dir / "n.lcm"); }).find("n.lcm: not an LCM log"), std::string::npos);
  EXPECT_NE(errorOf([&] { io::readLcmLog(dir / "none.lcm"); }).find("none.lcm"), std::string::npos);
}

// Issue #16: a logger killed while it wrote (a power loss, then `ess-launch --resume`) leaves its
// last event cut short. A reader told to accept that reads the events before it and reports the
// cut; corruption before the end is still an error.
TEST(LcmLogTest, ALastEventCutShortIsAcceptedOnRequestAndCorruptionBeforeItIsNot) {
  test::TempDir dir;
  const std::string f = dir / "a.lcm";
  writeFiveEvents(f);
  const std::string bytes = test::slurp(f);
  auto readAll = [](const std::string& path, io::LcmLogReport& rep) {
    io::LcmLogReader r(path, true);
    io::LcmLogEvent e;
    long n = 0;
    while (r.next(e)) ++n;
    rep = r.report();
    return n;
  };
  io::LcmLogReport rep;
  for (const std::size_t cut : {300ul, 1010ul, 1020ul}) {  // inside the data, inside the header, after the sync word
    test::writeText(dir / "t.lcm", bytes.substr(0, bytes.size() - cut));
    EXPECT_EQ(readAll(dir / "t.lcm", rep), 4) << cut;
    EXPECT_EQ(rep.truncated_tail_bytes, 1030 - cut) << cut;  // an event: 28 header bytes, "CH", 1000 data bytes
    EXPECT_THROW(io::readLcmLog(dir / "t.lcm"), IoError);    // the default reader still refuses it
  }
  EXPECT_EQ(readAll(f, rep), 5);
  EXPECT_EQ(rep.truncated_tail_bytes, 0u);
  std::string bad = bytes;
  bad[1030 * 2] = 0;  // the third event's sync word, with complete events after it
  test::writeText(dir / "c.lcm", bad);
  EXPECT_THROW(readAll(dir / "c.lcm", rep), IoError);
}
