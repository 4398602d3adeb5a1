// Fuzz target: the terrestrial scan readers (docs/scan-format.md): io::readScan,
// io::readScanHeader and io::readScanPoints on the input as a .pcd (formats 3 and 2), the legacy
// reader, io::readScanTruth on it as a .truth file and io::readScanPoses as a poses CSV.
// Properties: each returns or throws its documented errors; a scan that reads has rows x cols
// cells, a rotation as its pose, at least one return, the same header through readScanHeader,
// the same returns through readScanPoints, and writes and reads back (format 3) to the same cells.
#include "../fuzz_util.hpp"
#include "ess/io/legacy_scan_io.hpp"
#include "ess/io/scan_io.hpp"

#include <cmath>
#include <cstring>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ess;
  const std::string path = fuzz::inputFile(data, size, "in.pcd");
  io::Scan scan;
  const bool read = fuzz::readsOrRejects("readScan", [&] { scan = io::readScan(path); });
  io::ScanHeader header;
  const bool header_read = fuzz::readsOrRejects("readScanHeader", [&] { header = io::readScanHeader(path); });
  io::ScanPoints points;
  const bool points_read = fuzz::readsOrRejects("readScanPoints", [&] { points = io::readScanPoints(path); });
  if (read) {
    if (scan.points.size() != scan.rows * scan.cols || scan.intensity.size() != scan.points.size())
      fuzz::bug("readScan returned a grid whose sizes disagree");
    if (!io::poseProblem(scan.pose).empty()) fuzz::bug("readScan returned a pose that is not a rotation: " + io::poseProblem(scan.pose));
    if (scan.returns() == 0) fuzz::bug("readScan returned a scan with no return");
    if (!header_read || header.rows != scan.rows || header.cols != scan.cols)
      fuzz::bug("readScanHeader does not agree with readScan");
    if (!points_read || points.points.size() != scan.returns())
      fuzz::bug("readScanPoints does not agree with readScan");
    if (scan.layout.valid()) {
      const std::string again = fuzz::scratchDir() + "/in.ply.pcd";
      if (!fuzz::readsOrRejects("writeScan", [&] { io::writeScan(again, scan); }))
        fuzz::bug("writeScan failed on a scan readScan returned");
      io::Scan back = io::readScan(again);
      std::remove(again.c_str());
      if (back.rows != scan.rows || back.cols != scan.cols || back.range.size() != scan.range.size() ||
          (!scan.range.empty() && std::memcmp(back.range.data(), scan.range.data(), scan.range.size() * sizeof(float)) != 0))
        fuzz::bug("writeScan + readScan changed the ranges");
    }
  }
  fuzz::readsOrRejects("legacy::readScan", [&] { (void)io::legacy::readScan(path); });
  fuzz::readsOrRejects("readScanTruth", [&] {
    const io::ScanTruth t = io::readScanTruth(fuzz::inputFile(data, size, "in.truth"));
    if (t.labels.size() != t.rows * t.cols) fuzz::bug("readScanTruth returned labels of another size than the grid");
  });
  fuzz::readsOrRejects("readScanPoses", [&] { (void)io::readScanPoses(fuzz::inputFile(data, size, "in.csv")); });
  return 0;
}
