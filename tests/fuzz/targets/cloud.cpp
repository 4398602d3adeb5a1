// Fuzz target: the labelled point-cloud readers (io::readCloud): the input as a PCD (ASCII,
// binary, binary_compressed) and as a PLY. Property: a cloud or ess::ParseError / ess::IoError;
// a returned cloud has one label per point.
#include "../fuzz_util.hpp"
#include "ess/io/cloud_io.hpp"

namespace {
void readAndCheck(const std::string& path) {
  using namespace ess;
  world::LabeledCloud c;
  if (!fuzz::readsOrRejects("readCloud", [&] { c = io::readCloud(path); })) return;
  if (c.labels.size() != c.points.size()) fuzz::bug("a cloud with as many labels as points was not returned");
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  readAndCheck(ess::fuzz::inputFile(data, size, "in.pcd"));
  readAndCheck(ess::fuzz::inputFile(data, size, "in.ply"));
  return 0;
}
