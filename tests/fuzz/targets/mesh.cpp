// Fuzz target: the template mesh readers (io::readMesh): the input as an OBJ and as a PLY
// (ASCII or binary). Property: a mesh or ess::ParseError / ess::IoError; a returned mesh is not
// empty, has finite vertices and every face index in range.
#include "../fuzz_util.hpp"
#include "ess/io/mesh_io.hpp"

namespace {
void readAndCheck(const std::string& path) {
  using namespace ess;
  world::Mesh m;
  if (!fuzz::readsOrRejects("readMesh", [&] { m = io::readMesh(path); })) return;
  if (m.faces.empty() || m.vertices.empty()) fuzz::bug("an empty mesh was returned from " + path);
  for (const auto& v : m.vertices) if (!v.allFinite()) fuzz::bug("a non-finite vertex was returned");
  for (const auto& f : m.faces)
    for (int k = 0; k < 3; ++k)
      if (f[k] < 0 || static_cast<std::size_t>(f[k]) >= m.vertices.size()) fuzz::bug("a face index out of range was returned");
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  readAndCheck(ess::fuzz::inputFile(data, size, "in.obj"));
  readAndCheck(ess::fuzz::inputFile(data, size, "in.ply"));
  return 0;
}
