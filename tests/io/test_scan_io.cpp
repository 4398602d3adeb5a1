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
#include <cstdio>
#include <cstring>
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

// Found by fuzzing (tests/fuzz/regressions/scan): a truth file of a few dozen bytes whose header
// claimed 60 000 x 70 000 cells made the reader reserve 17 GB before it read the label runs.
TEST(ScanFormat, ATruthFileClaimingAGridBeyondTheLargestScanIsRefusedAndRunsMustCoverItFirst) {
  test::TempDir dir;
  io::ScanTruth t;
  t.rows = 2;
  t.cols = 3;
  t.pose = somePose();
  t.labels = {1, 1, 1, 2, 2, io::kNoReturnLabel};
  io::writeScanTruth(dir / "s.truth", t);
  const std::string bytes = fileText(dir / "s.truth");
  auto withGrid = [&](std::uint32_t rows, std::uint32_t cols) {
    std::string b = bytes;
    std::memcpy(&b[12], &rows, 4);  // after the magic (8) and the version (4)
    std::memcpy(&b[16], &cols, 4);
    return b;
  };
  test::writeText(dir / "huge.truth", withGrid(60000, 70000));
  expectParseErrorNaming(dir / "huge.truth", [&] { io::readScanTruth(dir / "huge.truth"); }, "beyond the largest scan");
  // At the limit the grid is allowed, but 3 runs of 6 cells do not cover it: refused.
  test::writeText(dir / "big.truth", withGrid(1u << 14, 1u << 14));
  expectParseErrorNaming(dir / "big.truth", [&] { io::readScanTruth(dir / "big.truth"); }, "cover 6 of 268435456 cells");
  EXPECT_EQ(io::readScanTruth(dir / "s.truth").labels, t.labels);
}

// Found by fuzzing (tests/fuzz/regressions/scan): readScan took a meta key with a control byte
// that writeScan then refused, so a scan read could not be written again.
TEST(ScanFormat, AMetaEntryThatWriteScanRefusesIsAParseError) {
  test::TempDir dir;
  io::Scan scan = someScan();
  scan.meta["sensor"] = "blk360";
  io::writeScan(dir / "good.pcd", scan);
  std::string text = fileText(dir / "good.pcd");
  const auto at = text.find("# meta sensor blk360\n");
  ASSERT_NE(at, std::string::npos);
  std::string control = text, cr = text;
  control[at + 10] = '\x01';                         // "sen\x01or"
  cr.replace(at, 21, "# meta sensor blk\r360\n");   // a carriage return in the value
  test::writeText(dir / "control.pcd", control);
  test::writeText(dir / "cr.pcd", cr);
  expectParseErrorNaming(dir / "control.pcd", [&] { io::readScan(dir / "control.pcd"); }, "bad meta entry");
  expectParseErrorNaming(dir / "cr.pcd", [&] { io::readScan(dir / "cr.pcd"); }, "bad meta entry");
  EXPECT_EQ(io::readScan(dir / "good.pcd").meta.at("sensor"), "blk360");
}

// Found by fuzzing (tests/fuzz/regressions/scan): a PCD header's WIDTH x HEIGHT beyond any scan,
// and one beyond 64 bits, which the reader of world-frame scans multiplied (signed overflow).
TEST(ScanFormat, AScanHeaderWithAGridBeyondTheLargestScanOrBeyond64BitsIsRefused) {
  test::TempDir dir;
  io::writeScan(dir / "good.pcd", someScan());
  const std::string good = fileText(dir / "good.pcd");
  auto withGrid = [&](const std::string& w, const std::string& h) {
    std::string text = good;
    for (const auto& [key, value] : {std::pair<std::string, std::string>{"POINTS ", "0"}, {"HEIGHT ", h}, {"WIDTH ", w}}) {
      const auto at = text.find(key);
      EXPECT_NE(at, std::string::npos) << key;
      text.replace(at, text.find('\n', at) - at, key + value);
    }
    return text;
  };
  test::writeText(dir / "huge.pcd", withGrid("100000", "100000"));
  expectParseErrorNaming(dir / "huge.pcd", [&] { io::readScan(dir / "huge.pcd"); }, "beyond the largest scan");
  test::writeText(dir / "overflow.pcd", withGrid("438132476", "943813247359924"));
  expectParseErrorNaming(dir / "overflow.pcd", [&] { io::readScan(dir / "overflow.pcd"); }, "beyond 64 bits");
  expectParseErrorNaming(dir / "overflow.pcd", [&] { io::legacy::readScan(dir / "overflow.pcd"); }, "beyond 64 bits");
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

namespace {
// A format-3 file written by hand: `fields` (PCD FIELDS/SIZE/TYPE lines), records made by
// `record(i)` (binary) or the columns `soa` (binary_compressed).
std::string handMadeScan(std::size_t rows, std::size_t cols, const io::ScanGridLayout& L, const Eigen::Isometry3d& pose,
                         const std::string& fields, const std::string& data_kind, const std::string& data) {
  char b[512];
  const Eigen::Quaterniond q(pose.linear());
  std::snprintf(b, sizeof b,
                "# .PCD v0.7 - Point Cloud Data file format\n# ess scan 3\n# ess pose_kind estimated\n"
                "# ess grid azimuth0_deg %.17g azimuth_step_deg %.17g polar0_deg %.17g polar_step_deg %.17g\n",
                L.azimuth0_deg, L.azimuth_step_deg, L.polar0_deg, L.polar_step_deg);
  std::string h = b;
  h += "VERSION 0.7\n" + fields + "WIDTH " + std::to_string(cols) + "\nHEIGHT " + std::to_string(rows) + "\n";
  const Eigen::Vector3d t = pose.translation();
  std::snprintf(b, sizeof b, "VIEWPOINT %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", t.x(), t.y(), t.z(), q.w(), q.x(),
                q.y(), q.z());
  h += b;
  h += "POINTS " + std::to_string(rows * cols) + "\nDATA " + data_kind + "\n";
  return h + data;
}
}  // namespace

// The format-3 reader (blocks of rows streamed through a small buffer, straight array loops)
// against the plain computation of each cell, bit for bit: a random grid with NaN cells (quiet,
// negative, signalling and payload NaNs, with intensities the reader must drop), over several
// blocks of rows and columns not a multiple of the reader's segments; the writer's 5-byte records,
// a wider record with the fields in another order, and binary_compressed.
TEST(ScanFormat, FastReadEqualsThePlainComputation) {
  test::TempDir dir;
  const std::size_t rows = 45, cols = 1101, n = rows * cols;  // 2 blocks of rows; 17 x 64 + 13 columns
  const io::ScanGridLayout L{-3.7, 360.0 / cols, 0.8, 0.17};
  std::mt19937 rng(13);
  std::uniform_real_distribution<float> ur(0.3f, 45.0f);
  std::uniform_int_distribution<int> ui(0, 255), un(0, 99);
  const std::uint32_t nans[4] = {0x7fc00000u, 0xffc00000u, 0x7f800001u, 0x7fc12345u};
  std::vector<float> range(n);
  std::vector<std::uint8_t> inten(n);
  std::size_t returns = 0;
  for (std::size_t i = 0; i < n; ++i) {
    inten[i] = static_cast<std::uint8_t>(ui(rng));
    const int k = un(rng);
    if (k < 15) std::memcpy(&range[i], &nans[k % 4], 4);
    else range[i] = k == 99 ? 0.0f : ur(rng);
    returns += !std::isnan(range[i]);
  }
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::Quaterniond(0.8, -0.05, 0.1, 0.58).normalized().toRotationMatrix();
  pose.translation() = Eigen::Vector3d(31.2, -7.9, 1.4);
  // The three encodings of the same grid.
  std::string aos5, aos9, soa(5 * n, '\0');
  for (std::size_t i = 0; i < n; ++i) {
    aos5.append(reinterpret_cast<const char*>(&range[i]), 4);
    aos5 += static_cast<char>(inten[i]);
    const float other = 0.5f;
    aos9 += static_cast<char>(inten[i]);
    aos9.append(reinterpret_cast<const char*>(&range[i]), 4);
    aos9.append(reinterpret_cast<const char*>(&other), 4);
    std::memcpy(&soa[4 * i], &range[i], 4);
    soa[4 * n + i] = static_cast<char>(inten[i]);
  }
  const std::string packed = io::detail::lzfCompress(soa.data(), soa.size());
  const std::uint32_t sizes[2] = {static_cast<std::uint32_t>(packed.size()), static_cast<std::uint32_t>(soa.size())};
  const std::string f5 = "FIELDS range intensity\nSIZE 4 1\nTYPE F U\nCOUNT 1 1\n";
  test::writeText(dir / "a.pcd", handMadeScan(rows, cols, L, pose, f5, "binary", aos5));
  test::writeText(dir / "b.pcd", handMadeScan(rows, cols, L, pose,
                                              "FIELDS intensity range normal_x\nSIZE 1 4 4\nTYPE U F F\nCOUNT 1 1 1\n",
                                              "binary", aos9));
  test::writeText(dir / "c.pcd", handMadeScan(rows, cols, L, pose, f5, "binary_compressed",
                                              std::string(reinterpret_cast<const char*>(sizes), 8) + packed));
  // The plain computation, cell by cell: the direction's sines and cosines in double rounded to
  // float, the scanner-frame point in float; the hall-frame point (docs/scan-format.md) from the
  // rotated direction tables A = cos(theta) R e_x + sin(theta) R e_y, B = cos(phi) R e_z (double,
  // rounded to float) as d (sin(phi) A + B) + t in float.
  const Eigen::Isometry3d file_pose = io::readScanHeader(dir / "a.pcd").pose;
  Eigen::Isometry3d other = file_pose;
  other.linear() = (Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()) * file_pose.linear()).eval();
  other.translation() += Eigen::Vector3d(-2.5, 0.75, 0.125);
  const float qnan = std::numeric_limits<float>::quiet_NaN();
  auto hallPoint = [](const Eigen::Isometry3d& T, float sp, float cp, float ct, float st, float d) {
    const Eigen::Matrix3d& R = T.linear();
    Eigen::Vector3f w;
    for (int k = 0; k < 3; ++k) {
      const float a = float(double(ct) * R(k, 0) + double(st) * R(k, 1)), b = float(double(cp) * R(k, 2));
      w[k] = d * (sp * a + b) + float(T.translation()[k]);
    }
    return w;
  };
  std::vector<Eigen::Vector3f> pts(n), hall, hall_other;
  double worst = 0.0;  // against R (d u) + t in double
  for (std::size_t r = 0, i = 0; r < rows; ++r)
    for (std::size_t c = 0; c < cols; ++c, ++i) {
      const double phi = (L.polar0_deg + double(r) * L.polar_step_deg) * (M_PI / 180.0);
      const double th = (L.azimuth0_deg + double(c) * L.azimuth_step_deg) * (M_PI / 180.0);
      const float sp = float(std::sin(phi)), cp = float(std::cos(phi)), ct = float(std::cos(th)), st = float(std::sin(th));
      const float d = range[i];
      if (std::isnan(d)) {
        pts[i] = Eigen::Vector3f(qnan, qnan, qnan);
        continue;
      }
      pts[i] = Eigen::Vector3f(d * (sp * ct), d * (sp * st), d * cp);
      hall.push_back(hallPoint(file_pose, sp, cp, ct, st, d));
      hall_other.push_back(hallPoint(other, sp, cp, ct, st, d));
      worst = std::max(worst, (hall.back().cast<double>() - file_pose * pts[i].cast<double>()).norm());
      // At the identity (the scanner frame, what ess-register reads): the grid's points themselves.
      ASSERT_EQ(hallPoint(Eigen::Isometry3d::Identity(), sp, cp, ct, st, d), pts[i]) << i;
    }
  EXPECT_LT(worst, 2e-5);  // float rounding at 50 m
  ASSERT_EQ(hall.size(), returns);
  ASSERT_GT(returns, n / 2);
  ASSERT_LT(returns, n);
  for (const char* name : {"a.pcd", "b.pcd", "c.pcd"}) {
    SCOPED_TRACE(name);
    const io::Scan s = io::readScan(dir / name);
    ASSERT_EQ(s.rows, rows);
    ASSERT_EQ(s.cols, cols);
    ASSERT_EQ(s.points.size(), n);
    ASSERT_EQ(s.range.size(), n);
    ASSERT_EQ(s.intensity.size(), n);
    EXPECT_EQ(s.returns(), returns);
    for (std::size_t i = 0; i < n; ++i) {
      if (std::isnan(range[i])) {
        ASSERT_FALSE(s.hasReturn(i)) << i;
        ASSERT_TRUE(std::isnan(s.points[i].x()) && std::isnan(s.points[i].y()) && std::isnan(s.points[i].z())) << i;
        ASSERT_TRUE(std::isnan(s.range[i])) << i;
        ASSERT_EQ(s.intensity[i], 0) << i;
      } else {
        ASSERT_EQ(s.points[i], pts[i]) << i;
        ASSERT_EQ(std::memcmp(&s.range[i], &range[i], 4), 0) << i;
        ASSERT_EQ(s.intensity[i], inten[i]) << i;
      }
    }
    EXPECT_EQ(io::worldPoints(s, file_pose), hall);
    const io::ScanPoints own = io::readScanPoints(dir / name);
    EXPECT_EQ(own.points_in_file, returns);
    EXPECT_TRUE(own.points == hall);
    const io::ScanPoints moved = io::readScanPoints(dir / name, {}, &other);
    EXPECT_TRUE(moved.points == hall_other);
    // With `keep`: every return offered once, in grid order, the accepted ones kept.
    std::vector<Eigen::Vector3f> offered, want;
    const io::ScanPoints kept = io::readScanPoints(dir / name, [&](const Eigen::Vector3f& p) {
      offered.push_back(p);
      return p.z() > 1.4f;
    });
    for (const auto& p : hall)
      if (p.z() > 1.4f) want.push_back(p);
    EXPECT_TRUE(offered == hall);
    EXPECT_TRUE(kept.points == want);
    EXPECT_EQ(kept.points_in_file, returns);
    const Eigen::Isometry3d id = Eigen::Isometry3d::Identity();
    std::vector<Eigen::Vector3f> scanner_frame;
    for (const auto& p : pts)
      if (p.allFinite()) scanner_frame.push_back(p);
    EXPECT_TRUE(io::readScanPoints(dir / name, {}, &id).points == scanner_frame);
  }
  std::printf("hall-frame points within %.3g m of R (d u) + t in double\n", worst);
  // A bad range in the second block of rows is named by its cell.
  for (const float bad : {-0.25f, std::numeric_limits<float>::infinity()}) {
    std::string data = aos5;
    std::memcpy(&data[5 * 40000], &bad, 4);
    test::writeText(dir / "bad.pcd", handMadeScan(rows, cols, L, pose, f5, "binary", data));
    expectParseErrorNaming(dir / "bad.pcd", [&] { io::readScan(dir / "bad.pcd"); }, "cell 40000 has range");
    expectParseErrorNaming(dir / "bad.pcd", [&] { io::readScanPoints(dir / "bad.pcd"); }, "cell 40000 has range");
  }
}
