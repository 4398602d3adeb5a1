#include "ess/common/error.hpp"
#include "ess/io/mesh_io.hpp"
#include "ess/world/primitives.hpp"
#include "../test_util.hpp"

#include <gtest/gtest.h>

using namespace ess;

namespace {
void expectSameMesh(const world::Mesh& a, const world::Mesh& b, double tol) {
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  ASSERT_EQ(a.faces.size(), b.faces.size());
  for (std::size_t i = 0; i < a.vertices.size(); ++i) ASSERT_LT((a.vertices[i] - b.vertices[i]).norm(), tol);
  for (std::size_t i = 0; i < a.faces.size(); ++i) ASSERT_EQ(a.faces[i], b.faces[i]);
}

void expectParseError(const std::string& path, int line, const std::string& needle) {
  try {
    io::readMesh(path);
    FAIL() << "no error for " << path;
  } catch (const ParseError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}
}  // namespace

TEST(MeshIo, ObjAndPlyRoundTrip) {
  test::TempDir dir;
  world::Mesh m = world::prim::cylinderZ(0.4, 0, 1.2, 0.1, -0.2, 20);
  m.append(world::prim::boxMinMax({1, 1, 0}, {2, 1.5, 0.3}));
  io::writeObj(dir / "m.obj", m, "category: test");
  expectSameMesh(io::readMesh(dir / "m.obj"), m, 1e-6);
  std::vector<std::int32_t> labels(m.numTriangles(), 4);
  io::writePly(dir / "m.ply", m, &labels);
  expectSameMesh(io::readMesh(dir / "m.ply"), m, 1e-6);  // float precision
}

TEST(MeshIo, ReadsObjPolygonsAndSlashForms) {
  test::TempDir dir;
  test::writeText(dir / "q.obj",
                  "o quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nvt 0 0\n"
                  "f 1/1/1 2/1/1 3/1/1 4/1/1\nf -4//1 -2//1 -1//1\n");
  const auto m = io::readMesh(dir / "q.obj");
  EXPECT_EQ(m.numTriangles(), 3u);
  EXPECT_NEAR(m.area(), 1.5, 1e-12);
}

TEST(MeshIo, ReadsAsciiPly) {
  test::TempDir dir;
  test::writeText(dir / "t.ply",
                  "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\n"
                  "property double z\nproperty uchar red\nelement face 1\n"
                  "property list uchar int vertex_indices\nend_header\n0 0 0 1\n1 0 0 2\n0 1 0 3\n3 0 1 2\n");
  EXPECT_NEAR(io::readMesh(dir / "t.ply").area(), 0.5, 1e-12);
}

// Found by fuzzing (tests/fuzz/regressions/mesh): a binary PLY whose list length was a float NaN,
// cast to an integer (undefined behaviour); a fractional length was silently truncated.
TEST(MeshIo, APlyListLengthMustBeAnIntegerTypeAndAWholeNumber) {
  test::TempDir dir;
  const std::string head = "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\n"
                           "property double z\nelement face 1\n";
  test::writeText(dir / "float.ply", head + "property list float int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  expectParseError(dir / "float.ply", 8, "length type must be an integer type, not 'float'");
  test::writeText(dir / "half.ply", head + "property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n2.5 0 1 2\n");
  expectParseError(dir / "half.ply", 13, "bad list length");
  test::writeText(dir / "index.ply", head + "property list uchar float vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 1e20\n");
  expectParseError(dir / "index.ply", 0, "face 0: a vertex index that is not a 32-bit integer");
}

// Found by fuzzing (tests/fuzz/regressions/mesh): an element of 233 333 333 333 items without a
// property kept the binary reader looping (no byte to read, no end) for hours.
TEST(MeshIo, APlyElementWithItemsButNoPropertyIsAParseError) {
  test::TempDir dir;
  test::writeText(dir / "empty_element.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                                             "property float y\nproperty float z\nelement fAce 233333333333\nend_header\n");
  expectParseError(dir / "empty_element.ply", 7, "PLY element 'fAce' has 233333333333 items but no property");
  // Found by fuzzing: a scalar vertex_indices was read as the count of indices (a 7 GB vector).
  test::writeText(dir / "scalar.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                      "property float z\nelement face 1\nproperty int vertex_indices\nend_header\n"
                                      "0 0 0\n1 0 0\n0 1 0\n1819307891\n");
  expectParseError(dir / "scalar.ply", 8, "PLY face's vertex indices must be a list");
}

TEST(MeshIo, DropsDegenerateFacesWithCount) {
  test::TempDir dir;
  test::writeText(dir / "d.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 2 4\nf 1 1 2\n");
  std::size_t dropped = 0;
  const auto m = io::readMesh(dir / "d.obj", &dropped);
  EXPECT_EQ(m.numTriangles(), 1u);
  EXPECT_EQ(dropped, 2u);
}

TEST(MeshIo, RejectsBadMeshes) {
  test::TempDir dir;
  EXPECT_THROW(io::readMesh(dir / "missing.obj"), IoError);
  EXPECT_THROW(io::readMesh(dir / "x.stl"), IoError);
  test::writeText(dir / "empty.obj", "# nothing\n");
  expectParseError(dir / "empty.obj", 0, "no usable triangle");
  test::writeText(dir / "flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
  expectParseError(dir / "flat.obj", 0, "no usable triangle");
  test::writeText(dir / "nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n");
  expectParseError(dir / "nan.obj", 2, "not finite");
  test::writeText(dir / "word.obj", "v 0 0 0\nv 1 zero 0\n");
  expectParseError(dir / "word.obj", 2, "not a number");
  test::writeText(dir / "idx.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n");
  expectParseError(dir / "idx.obj", 4, "missing vertex");
  test::writeText(dir / "short.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                                     "property float y\nproperty float z\nend_header\nabc");
  EXPECT_THROW(io::readMesh(dir / "short.ply"), ParseError);
  test::writeText(dir / "bad.ply", "plx\n");
  expectParseError(dir / "bad.ply", 1, "not a PLY");
}
