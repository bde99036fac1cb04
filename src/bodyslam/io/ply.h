// Triangle meshes and point clouds as PLY (binary little-endian or ASCII).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <vector>

namespace bodyslam::io {

struct Mesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3f> normals;              // empty or one per vertex
  std::vector<Eigen::Matrix<uint8_t, 3, 1>> colors;  // RGB; empty or one per vertex
  std::vector<Eigen::Vector3i> triangles;            // vertex indices; empty for a point cloud
};

enum class PlyFormat { kBinary, kAscii };

// Writes vertex `float x y z`, optional `float nx ny nz`, optional `uchar red green blue`, and
// `face list uchar int vertex_indices` (face element omitted when there are no triangles).
// Atomic. Error when normals/colors sizes do not match vertices or an index is out of range.
void WritePly(const std::filesystem::path& path, const Mesh& mesh,
              PlyFormat format = PlyFormat::kBinary);

// Reads what WritePly writes (either format; vertex properties in any order, extra vertex
// properties of the common scalar types skipped). Error naming the file on anything else.
Mesh ReadPly(const std::filesystem::path& path);

}  // namespace bodyslam::io
