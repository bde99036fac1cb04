#include "bodyslam/io/ply.h"

#include <gtest/gtest.h>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "support/test_support.h"

namespace bodyslam::io {
namespace {

namespace fs = std::filesystem;

Mesh TestMesh(bool normals, bool colors) {
  Mesh m;
  // A unit tetrahedron with awkward float values.
  m.vertices = {{0.f, 0.f, 0.f}, {1.f, 0.f, 0.f}, {0.f, 1.f, 0.f}, {0.1f, 0.2f, 1.0e-7f}};
  m.vertices[3].x() = 0.123456789f;
  if (normals) m.normals = {{0, 0, -1}, {1, 0, 0}, {0, 1, 0}, {0.577f, 0.577f, 0.577f}};
  if (colors) m.colors = {{255, 0, 0}, {0, 255, 0}, {0, 0, 255}, {12, 34, 56}};
  m.triangles = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
  return m;
}

void ExpectSameMesh(const Mesh& a, const Mesh& b) {
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  ASSERT_EQ(a.normals.size(), b.normals.size());
  ASSERT_EQ(a.colors.size(), b.colors.size());
  ASSERT_EQ(a.triangles.size(), b.triangles.size());
  for (size_t i = 0; i < a.vertices.size(); ++i) EXPECT_EQ(a.vertices[i], b.vertices[i]);
  for (size_t i = 0; i < a.normals.size(); ++i) EXPECT_EQ(a.normals[i], b.normals[i]);
  for (size_t i = 0; i < a.colors.size(); ++i) EXPECT_EQ(a.colors[i], b.colors[i]);
  for (size_t i = 0; i < a.triangles.size(); ++i) EXPECT_EQ(a.triangles[i], b.triangles[i]);
}

TEST(Ply, BinaryRoundTrip) {
  const fs::path dir = testing::TempDir("ply_bin");
  const Mesh m = TestMesh(true, true);
  WritePly(dir / "m.ply", m, PlyFormat::kBinary);
  const std::string bytes = ReadFileToString(dir / "m.ply");
  EXPECT_NE(bytes.find("format binary_little_endian 1.0"), std::string::npos);
  EXPECT_NE(bytes.find("property list uchar int vertex_indices"), std::string::npos);
  // Header + 4 * (12 + 12 + 3) + 4 * (1 + 12) bytes.
  const size_t header = bytes.find("end_header\n") + 11;
  EXPECT_EQ(bytes.size() - header, 4u * 27 + 4u * 13);
  ExpectSameMesh(ReadPly(dir / "m.ply"), m);
}

TEST(Ply, AsciiRoundTrip) {
  const fs::path dir = testing::TempDir("ply_ascii");
  const Mesh m = TestMesh(true, true);
  WritePly(dir / "m.ply", m, PlyFormat::kAscii);
  EXPECT_NE(ReadFileToString(dir / "m.ply").find("format ascii 1.0"), std::string::npos);
  ExpectSameMesh(ReadPly(dir / "m.ply"), m);  // 9 significant digits: floats exact
}

TEST(Ply, PointCloudWithoutOptionalAttributes) {
  const fs::path dir = testing::TempDir("ply_cloud");
  Mesh cloud = TestMesh(false, true);
  cloud.triangles.clear();
  for (PlyFormat f : {PlyFormat::kBinary, PlyFormat::kAscii}) {
    WritePly(dir / "c.ply", cloud, f);
    EXPECT_EQ(ReadFileToString(dir / "c.ply").find("element face"), std::string::npos);
    ExpectSameMesh(ReadPly(dir / "c.ply"), cloud);
  }
}

TEST(Ply, RejectsInconsistentMeshAndBadFiles) {
  const fs::path dir = testing::TempDir("ply_bad");
  Mesh m = TestMesh(true, false);
  m.normals.pop_back();
  EXPECT_THROW(WritePly(dir / "a.ply", m), Error);
  m = TestMesh(false, false);
  m.triangles.push_back({0, 1, 4});
  EXPECT_THROW(WritePly(dir / "a.ply", m), Error);
  EXPECT_FALSE(fs::exists(dir / "a.ply"));
  WriteFileAtomic(dir / "t.ply", "hello\n");
  EXPECT_THROW(ReadPly(dir / "t.ply"), Error);
  // Truncated binary body.
  WritePly(dir / "ok.ply", TestMesh(true, true));
  const std::string bytes = ReadFileToString(dir / "ok.ply");
  WriteFileAtomic(dir / "cut.ply", bytes.substr(0, bytes.size() - 10));
  try {
    ReadPly(dir / "cut.ply");
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cut.ply"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace bodyslam::io
