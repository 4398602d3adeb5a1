// The scan format of issue #13 (docs/scan-format.md): an organised PCD of ranges and intensities in
// the scanner frame with its grid layout and estimated pose (format 3), the truth beside it, the
// files of format 2 (x y z, binary_compressed) still read, and every bad file refused naming it.
#include "ess/common/error.hpp"
#include "ess/io/legacy_scan_io.hpp"
#include "ess/io/scan_io.hpp"
#include "../../modules/io/src/lzf.hpp"
#include "../test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>

using namespace ess;

namespace {
Eigen::Isometry3d somePose() {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitX())).toRotationMatrix();
  p.translation() = Eigen::Vector3d(12.5, -3.25, 1.0);
  return p;
}

// A 40 x 90 grid: a sphere of radius 5 + a ramp, every 7th cell without a return.
io::Scan someScan() {
  io::Scan s;
  s.rows = 40;
  s.cols = 90;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t r = 0; r < s.rows; ++r)
    for (std::size_t c = 0; c < s.cols; ++c) {
      const std::size_t i = r * s.cols + c;
      const double phi = (r + 0.5) * M_PI / s.rows, th = c * 2 * M_PI / s.cols, range = 5.0 + 0.001 * c;
      if (i % 7 == 3) {
        s.points.emplace_back(nan, nan, nan);
        s.intensity.push_back(0);
      } else {
        s.points.emplace_back(float(range * std::sin(phi) * std::cos(th)), float(range * std::sin(phi) * std::sin(th)),
                              float(range * std::cos(phi)));
        s.intensity.push_back(static_cast<std::uint8_t>(i % 256));
      }
    }
  s.pose = somePose();
  s.meta = {{"sensor", "terrestrial"}, {"h_res_deg", "4"}};
  s.layout = {0.0, 4.0, 2.25, 4.5};  // the directions above
  return s;
}

// What the file holds of `s`: each point as its range along its cell's direction.
io::Scan stored(io::Scan s) {
  io::snapToStored(s);
  return s;
}

void expectSame(const io::Scan& a, const io::Scan& b) {
  ASSERT_EQ(a.rows, b.rows);
  ASSERT_EQ(a.cols, b.cols);
  ASSERT_EQ(a.points.size(), b.points.size());
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    ASSERT_EQ(a.hasReturn(i), b.hasReturn(i)) << i;
    if (a.hasReturn(i)) {
      ASSERT_EQ(a.points[i], b.points[i]) << i;
      ASSERT_EQ(a.intensity[i], b.intensity[i]) << i;
    }
  }
  EXPECT_TRUE(a.pose.isApprox(b.pose, 1e-12));
  EXPECT_EQ(a.pose_kind, b.pose_kind);
  EXPECT_EQ(a.meta, b.meta);
}

void expectParseErrorNaming(const std::string& path, const std::function<void()>& f, const std::string& what) {
  try {
    f();
    ADD_FAILURE() << path << " accepted (expected '" << what << "')";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

std::string fileText(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}
}  // namespace

TEST(ScanFormat, RoundTripKeepsGridPoseKindAndMeta) {
  test::TempDir dir;
  for (io::PoseKind k : {io::PoseKind::Estimated, io::PoseKind::GroundTruth, io::PoseKind::Registered}) {
    io::Scan s = someScan();
    s.pose_kind = k;
    const std::string path = dir / (std::string("s_") + io::toString(k) + ".pcd");
    io::writeScan(path, s);
    const io::Scan back = io::readScan(path);
    expectSame(stored(s), back);
    // Snapping moves a point by float rounding only: the layout describes the points' directions.
    for (std::size_t i = 0; i < s.points.size(); ++i)
      if (s.hasReturn(i)) ASSERT_LT((s.points[i] - back.points[i]).norm(), 1e-5f) << i;
    EXPECT_EQ(back.layout.polar_step_deg, 4.5);
    // Written again, a scan read back keeps its bits (so does a snapped one: expectSame above).
    // (the data; the VIEWPOINT's last digits may move through the quaternion and back).
    io::writeScan(path + ".again.pcd", back);
    auto data = [](const std::string& text) { return text.substr(text.find("DATA binary\n")); };
    EXPECT_TRUE(data(fileText(path + ".again.pcd")) == data(fileText(path)));
    EXPECT_EQ(back.layout.azimuth0_deg, 0.0);
    const io::ScanHeader h = io::readScanHeader(path);
    EXPECT_EQ(h.rows, 40u);
    EXPECT_EQ(h.cols, 90u);
    EXPECT_EQ(h.pose_kind, k);
    EXPECT_EQ(h.meta.at("sensor"), "terrestrial");
    EXPECT_EQ(h.format, 3);
    EXPECT_EQ(h.layout.azimuth_step_deg, 4.0);
    // The header is a PCD any reader understands: organised, binary, pose in VIEWPOINT.
    const std::string text = fileText(path);
    EXPECT_NE(text.find("WIDTH 90\nHEIGHT 40\n"), std::string::npos);
    EXPECT_NE(text.find("FIELDS range intensity\nSIZE 4 1\nTYPE F U\n"), std::string::npos);
    EXPECT_NE(text.find("# ess grid azimuth0_deg 0 azimuth_step_deg 4 polar0_deg 2.25 polar_step_deg 4.5\n"), std::string::npos);
    EXPECT_NE(text.find("DATA binary\n"), std::string::npos);
    EXPECT_NE(text.find(std::string("# ess pose_kind ") + io::toString(k) + "\n"), std::string::npos);
    EXPECT_NE(text.find("VIEWPOINT 12.5 -3.25 1 "), std::string::npos);
  }
  EXPECT_EQ(someScan().returns(), 40u * 90u - (40u * 90u + 3u) / 7u);
}

TEST(ScanFormat, ReadScanPointsTransformsByTheFilePoseOrAGivenOne) {
  test::TempDir dir;
  const io::Scan s = stored(someScan());
  io::writeScan(dir / "s.pcd", s);
  const io::ScanPoints own = io::readScanPoints(dir / "s.pcd");
  EXPECT_EQ(own.points, io::worldPoints(s, s.pose));
  EXPECT_EQ(own.points_in_file, s.returns());
  EXPECT_NEAR((own.points[0].cast<double>() - s.pose * s.points[0].cast<double>()).norm(), 0.0, 1e-5);
  Eigen::Isometry3d other = somePose();
  other.translation().x() += 0.25;
  const io::ScanPoints moved = io::readScanPoints(dir / "s.pcd", {}, &other);
  ASSERT_EQ(moved.points.size(), own.points.size());
  EXPECT_NEAR(moved.points[10].x() - own.points[10].x(), 0.25, 1e-5);
  EXPECT_TRUE(moved.header.pose.isApprox(s.pose));  // the file's pose is still reported
  const io::ScanPoints kept = io::readScanPoints(dir / "s.pcd", [](const Eigen::Vector3f& p) { return p.z() > 1.0f; });
  std::size_t above = 0;
  for (const auto& p : own.points) above += p.z() > 1.0f;
  EXPECT_EQ(kept.points.size(), above);
  EXPECT_GT(above, 0u);
  EXPECT_LT(above, own.points.size());
}

TEST(ScanFormat, FiveBytesACellAndNanCells) {
  test::TempDir dir;
  io::Scan s = someScan();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i < s.points.size() / 2; ++i) s.points[i] = Eigen::Vector3f(nan, nan, nan);
  io::writeScan(dir / "half.pcd", s);
  // 4 bytes of range + 1 of intensity a cell, with or without a return, plus the header.
  const std::string text = fileText(dir / "half.pcd");
  const std::size_t data_at = text.find("DATA binary\n") + std::string("DATA binary\n").size();
  EXPECT_EQ(text.size() - data_at, 5u * s.points.size());
  EXPECT_LT(data_at, 1000u);
  expectSame(stored(s), io::readScan(dir / "half.pcd"));
}

// The scanner-frame files of format 2 (x y z intensity, binary_compressed: the ESS before the
// range layout) are still read, point for point, by both readers.
TEST(ScanFormat, FormatTwoFilesAreStillRead) {
  test::TempDir dir;
  const io::Scan s = someScan();
  io::legacy::writeScanFormat2(dir / "v2.pcd", s);
  EXPECT_NE(fileText(dir / "v2.pcd").find("FIELDS x y z intensity\n"), std::string::npos);
  const io::Scan back = io::readScan(dir / "v2.pcd");
  expectSame(s, back);  // exact: format 2 stores the floats
  EXPECT_FALSE(back.layout.valid());
  EXPECT_EQ(io::readScanHeader(dir / "v2.pcd").format, 2);
  EXPECT_EQ(io::readScanPoints(dir / "v2.pcd").points, io::worldPoints(s, s.pose));
  // Format 3 of the same scan: the same points to float rounding, 5 instead of 13 bytes a cell.
  io::writeScan(dir / "v3.pcd", s);
  const auto p2 = io::readScanPoints(dir / "v2.pcd").points, p3 = io::readScanPoints(dir / "v3.pcd").points;
  ASSERT_EQ(p2.size(), p3.size());
  for (std::size_t k = 0; k < p2.size(); ++k) ASSERT_LT((p2[k] - p3[k]).norm(), 2e-5f) << k;
}

// The writer needs the grid's layout and refuses a point that does not lie along its cell.
TEST(ScanFormat, WriterNeedsALayoutThatFitsThePoints) {
  test::TempDir dir;
  io::Scan s = someScan();
  s.layout = {};
  EXPECT_THROW(io::writeScan(dir / "a.pcd", s), std::invalid_argument);
  s = someScan();
  s.layout.azimuth0_deg = 30.0;  // every column 30 deg off
  try {
    io::writeScan(dir / "a.pcd", s);
    ADD_FAILURE() << "a layout 30 deg off was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("off its cell's direction"), std::string::npos) << e.what();
  }
  s = someScan();
  s.points[5] *= -1.0f;  // the opposite direction
  EXPECT_THROW(io::writeScan(dir / "a.pcd", s), std::invalid_argument);
  EXPECT_FALSE(std::filesystem::exists(dir / "a.pcd"));
}

TEST(ScanFormat, TruthFileRoundTripAndPath) {
  test::TempDir dir;
  EXPECT_EQ(io::truthPathOf("/a/scans/scan_03.pcd"), "/a/scans/scan_03.truth");
  EXPECT_EQ(io::truthPathOf("x.y/scan"), "x.y/scan.truth");
  io::ScanTruth t;
  t.rows = 40;
  t.cols = 90;
  t.pose = somePose();
  for (std::size_t i = 0; i < t.rows * t.cols; ++i) t.labels.push_back(i % 7 == 3 ? io::kNoReturnLabel : static_cast<std::int32_t>(i / 100) - 1);
  io::writeScanTruth(dir / "s.truth", t);
  const io::ScanTruth b = io::readScanTruth(dir / "s.truth");
  EXPECT_EQ(b.labels, t.labels);
  EXPECT_TRUE(b.pose.isApprox(t.pose, 1e-12));
  EXPECT_EQ(b.rows, 40u);
  std::string bytes = fileText(dir / "s.truth");
  test::writeText(dir / "cut.truth", bytes.substr(0, bytes.size() - 3));
  expectParseErrorNaming(dir / "cut.truth", [&] { io::readScanTruth(dir / "cut.truth"); }, "truncated");
  test::writeText(dir / "bad.truth", "ESSTRUTX" + bytes.substr(8));
  expectParseErrorNaming(dir / "bad.truth", [&] { io::readScanTruth(dir / "bad.truth"); }, "magic");
  t.labels.pop_back();
  EXPECT_THROW(io::writeScanTruth(dir / "x.truth", t), std::invalid_argument);
}

TEST(ScanFormat, BadFilesAreErrorsNamingTheFile) {
  test::TempDir dir;
  io::writeScan(dir / "good.pcd", someScan());
  const std::string good = fileText(dir / "good.pcd");
  io::legacy::writeScanFormat2(dir / "good2.pcd", someScan());
  const std::string good2 = fileText(dir / "good2.pcd");
  const auto data_at = good2.find("DATA binary_compressed\n") + std::string("DATA binary_compressed\n").size();
  const std::string head = good2.substr(0, data_at), data = good2.substr(data_at);
  auto variant = [&](const std::string& name, const std::string& text, const std::string& what) {
    const std::string p = dir / name;
    test::writeText(p, text);
    expectParseErrorNaming(p, [&] { io::readScan(p); }, what);
    expectParseErrorNaming(p, [&] { io::readScanPoints(p); }, what);
  };
  auto replaced = [&](std::string s, const std::string& from, const std::string& to) {
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  // The header or the grid does not parse.
  variant("grid.pcd", replaced(good, "WIDTH 90", "WIDTH 91"), "not a grid");
  variant("kw.pcd", replaced(good, "VERSION 0.7", "VERSON 0.7"), "unexpected PCD header line");
  variant("cut.pcd", good.substr(0, good.size() - 100), "truncated");
  variant("range.pcd", replaced(good, "TYPE F U", "TYPE I U"), "range must be F 4");
  const auto grid_at = good.find("# ess grid"), grid_end = good.find('\n', grid_at) + 1;
  variant("nogrid.pcd", good.substr(0, grid_at) + good.substr(grid_end), "ess grid");
  variant("step.pcd", replaced(good, "azimuth_step_deg 4 ", "azimuth_step_deg 0 "), "steps must be positive");
  variant("gridnum.pcd", replaced(good, "polar0_deg 2.25", "polar0_deg x"), "has no number");
  {  // a negative range in cell 0
    std::string neg = good;
    const float minus = -1.0f;
    neg.replace(good.find("DATA binary\n") + std::string("DATA binary\n").size(), 4, reinterpret_cast<const char*>(&minus), 4);
    variant("neg.pcd", neg, "has range -1");
  }
  // The same for the files of format 2.
  variant("cut2.pcd", good2.substr(0, good2.size() - 100), "truncated");
  variant("size.pcd", head + data.substr(0, 4) + std::string("\x01\x02\x03\x04", 4) + data.substr(8), "uncompressed");
  std::string corrupt = data;
  for (std::size_t i = 8; i < corrupt.size(); i += 5) corrupt[i] = static_cast<char>(0xff);
  variant("lzf.pcd", head + corrupt, "does not decode");
  variant("xyz.pcd", replaced(good2, "TYPE F F F U", "TYPE F F I U"), "x y z must be F 4");
  // A pose that is not a rotation, a NaN pose, no pose, no pose kind.
  const auto vp = good.find("\nVIEWPOINT ") + 1, vp_end = good.find('\n', vp);
  variant("rot.pcd", good.substr(0, vp) + "VIEWPOINT 1 2 3 2 0 0 0" + good.substr(vp_end), "not a rotation");
  variant("nan.pcd", good.substr(0, vp) + "VIEWPOINT nan 2 3 1 0 0 0" + good.substr(vp_end), "not finite");
  variant("novp.pcd", good.substr(0, vp) + good.substr(vp_end + 1), "no VIEWPOINT");
  variant("nokind.pcd", replaced(good, "# ess pose_kind estimated\n", ""), "pose_kind");
  variant("kind.pcd", replaced(good, "# ess pose_kind estimated", "# ess pose_kind guessed"), "unknown pose kind");
  // An empty scan: every cell without a return (a hand-made binary PCD), or no cell at all.
  io::Scan empty = someScan();
  const float nanf = std::numeric_limits<float>::quiet_NaN();
  for (auto& p : empty.points) p = Eigen::Vector3f(nanf, nanf, nanf);
  EXPECT_THROW(io::writeScan(dir / "empty.pcd", empty), std::invalid_argument);
  std::string all_nan = "# ess pose_kind estimated\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 2\n"
                        "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\nDATA binary\n";
  for (int k = 0; k < 12; ++k) all_nan.append(reinterpret_cast<const char*>(&nanf), 4);
  variant("allnan.pcd", all_nan, "empty scan");
  variant("nocell.pcd", replaced(replaced(good, "WIDTH 90", "WIDTH 0"), "POINTS 3600", "POINTS 0"),
          "empty scan");
  // World-frame scans of an earlier ESS are refused with a message saying so.
  std::vector<Eigen::Vector3f> pts = {{1, 2, 3}, {4, 5, 6}};
  io::legacy::writeScan(dir / "old.ply", pts, {1, 2}, somePose());
  io::legacy::writeScan(dir / "old.pcd", pts, {1, 2}, somePose());
  for (const char* n : {"old.ply", "old.pcd"}) {
    expectParseErrorNaming(dir / n, [&] { io::readScan(dir / n); }, "earlier ESS");
    expectParseErrorNaming(dir / n, [&] { io::readScanHeader(dir / n); }, "earlier ESS");
  }
  EXPECT_THROW(io::readScan(dir / "missing.pcd"), IoError);
}

TEST(ScanFormat, WriterRefusesWhatTheReaderWould) {
  test::TempDir dir;
  io::Scan s = someScan();
  s.pose.linear() *= 2.0;  // not a rotation
  EXPECT_THROW(io::writeScan(dir / "a.pcd", s), std::invalid_argument);
  s = someScan();
  s.pose.translation().x() = std::nan("");
  EXPECT_THROW(io::writeScan(dir / "a.pcd", s), std::invalid_argument);
  s = someScan();
  s.points.pop_back();
  EXPECT_THROW(io::writeScan(dir / "a.pcd", s), std::invalid_argument);
  s = someScan();
  s.points[0].y() = std::numeric_limits<float>::infinity();
  EXPECT_THROW(io::writeScan(dir / "a.pcd", s), std::invalid_argument);
  s = someScan();
  s.meta["bad key"] = "v";
  EXPECT_THROW(io::writeScan(dir / "a.pcd", s), std::invalid_argument);
  EXPECT_THROW(io::writeScan(dir / "a.ply", someScan()), IoError);
  EXPECT_FALSE(std::filesystem::exists(dir / "a.pcd"));
}

TEST(Lzf, RoundTripOfNoiseRunsAndLongMatches) {
  std::mt19937 rng(7);
  std::string data;
  for (int k = 0; k < 2000; ++k) data.push_back(static_cast<char>(rng()));
  data += std::string(100000, '\x7f');
  for (int k = 0; k < 3000; ++k) data += "abcdefgh"[k % 8];
  for (int k = 0; k < 5000; ++k) data.push_back(static_cast<char>(rng() % 3));
  const std::string packed = io::detail::lzfCompress(data.data(), data.size());
  EXPECT_LT(packed.size(), data.size() / 5);
  std::string back(data.size(), '\0');
  ASSERT_TRUE(io::detail::lzfDecompress(packed.data(), packed.size(), back.data(), back.size()));
  EXPECT_EQ(back, data);
  // A wrong expected size or a cut stream is refused.
  EXPECT_FALSE(io::detail::lzfDecompress(packed.data(), packed.size(), back.data(), back.size() - 1));
  EXPECT_FALSE(io::detail::lzfDecompress(packed.data(), packed.size() / 2, back.data(), back.size()));
  EXPECT_TRUE(io::detail::lzfCompress(nullptr, 0).empty());
}
