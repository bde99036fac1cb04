// Marching cubes (Lorensen & Cline 1987) case tables, derived at start-up from one rule instead of
// typed in, so every entry is consistent by construction.
//
// Cube numbering used throughout the map module:
//   corner c in 0..7 sits at offset (c & 1, (c >> 1) & 1, (c >> 2) & 1) in voxels;
//   edge e in 0..11 runs along axis a = e / 4 from corner EdgeCorner(e, 0) to EdgeCorner(e, 1) =
//   EdgeCorner(e, 0) + unit(a), i.e. edges 0-3 along x, 4-7 along y, 8-11 along z.
// Case index: bit c set when corner c is inside (value < iso level; for a TSDF: behind the
// surface).
//
// The rule: on every cube face the crossing edges are joined into segments; a face with four
// crossings (the ambiguous case: diagonal corners of equal sign) always cuts off each inside
// corner separately. Because the rule depends only on the face's four signs, the two cubes sharing
// a face draw the same segments there, so meshes are crack-free (watertight where the surface is
// closed), unlike the original 15-case table. The segments of a cube close into polygons, each
// fan-triangulated and oriented so that the triangles' counter-clockwise normal points from inside
// to outside (for a TSDF: towards free space, i.e. the camera).
#pragma once

#include <array>
#include <cstdint>

namespace bodyslam::slam {

struct MarchingCubesTables {
  // Up to kMaxTriangles triangles per case, as cube-edge triples, terminated by -1.
  static constexpr int kMaxTriangles = 5;
  std::array<std::array<int8_t, 3 * kMaxTriangles + 1>, 256> triangles;
  // Bit e set when edge e has a sign change in that case.
  std::array<uint16_t, 256> edge_mask;
};

// The tables (built once, thread-safe).
const MarchingCubesTables& GetMarchingCubesTables();

// Corner `end` (0 = lower, 1 = upper) of cube edge e.
inline int EdgeCorner(int e, int end) {
  const int a = e / 4, j = e % 4;
  const int b = (a + 1) % 3, c = (a + 2) % 3;
  const int lower = ((j & 1) << b) | (((j >> 1) & 1) << c);
  return end ? lower | (1 << a) : lower;
}

}  // namespace bodyslam::slam
