#include "bodyslam/slam/map/marching_cubes.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <vector>

#include "bodyslam/core/error.h"

namespace bodyslam::slam {
namespace {

Eigen::Vector3d CornerPos(int c) { return Eigen::Vector3d(c & 1, (c >> 1) & 1, (c >> 2) & 1); }

// The cube edge joining corners c0 and c1 (which differ in exactly one bit).
int EdgeBetween(int c0, int c1) {
  const int diff = c0 ^ c1;
  const int a = diff == 1 ? 0 : diff == 2 ? 1 : 2;
  const int lower = std::min(c0, c1);
  const int b = (a + 1) % 3, c = (a + 2) % 3;
  return a * 4 + (((lower >> b) & 1) | (((lower >> c) & 1) << 1));
}

MarchingCubesTables BuildTables() {
  MarchingCubesTables t{};
  for (int cube = 0; cube < 256; ++cube) {
    auto inside = [cube](int c) { return ((cube >> c) & 1) != 0; };
    uint16_t mask = 0;
    for (int e = 0; e < 12; ++e) {
      if (inside(EdgeCorner(e, 0)) != inside(EdgeCorner(e, 1))) mask |= uint16_t(1u << e);
    }
    t.edge_mask[cube] = mask;

    // Face segments: each crossing edge ends up with exactly two neighbours.
    std::array<std::vector<int>, 12> adj;
    auto connect = [&adj](int e0, int e1) {
      adj[e0].push_back(e1);
      adj[e1].push_back(e0);
    };
    for (int a = 0; a < 3; ++a) {
      const int b = (a + 1) % 3, c = (a + 2) % 3;
      for (int s = 0; s < 2; ++s) {
        const int q0 = s << a;
        const int q[4] = {q0, q0 | (1 << b), q0 | (1 << b) | (1 << c), q0 | (1 << c)};
        int side[4];
        bool crossing[4];
        int count = 0;
        for (int i = 0; i < 4; ++i) {
          side[i] = EdgeBetween(q[i], q[(i + 1) % 4]);
          crossing[i] = inside(q[i]) != inside(q[(i + 1) % 4]);
          count += crossing[i];
        }
        if (count == 2) {
          int ends[2], n = 0;
          for (int i = 0; i < 4; ++i) {
            if (crossing[i]) ends[n++] = side[i];
          }
          connect(ends[0], ends[1]);
        } else if (count == 4) {
          // Ambiguous face: cut off each inside corner on its own (its two adjacent sides).
          for (int i = 0; i < 4; ++i) {
            if (inside(q[i])) connect(side[(i + 3) % 4], side[i]);
          }
        }
      }
    }

    // Walk the closed polygons, orient them, fan-triangulate.
    std::vector<int> tris;
    bool visited[12] = {};
    for (int start = 0; start < 12; ++start) {
      if (!(mask >> start & 1) || visited[start]) continue;
      if (adj[start].size() != 2)
        throw Error(Str("marching cubes table: case ", cube, " edge ", start));
      std::vector<int> poly;
      int prev = -1, cur = start;
      do {
        poly.push_back(cur);
        visited[cur] = true;
        const int next = adj[cur][0] != prev ? adj[cur][0] : adj[cur][1];
        prev = cur;
        cur = next;
      } while (cur != start);
      // Newell normal of the polygon through the edge midpoints vs. the inside -> outside
      // direction.
      Eigen::Vector3d normal = Eigen::Vector3d::Zero(), outward = Eigen::Vector3d::Zero();
      for (size_t i = 0; i < poly.size(); ++i) {
        const int e = poly[i], f = poly[(i + 1) % poly.size()];
        const Eigen::Vector3d me =
            0.5 * (CornerPos(EdgeCorner(e, 0)) + CornerPos(EdgeCorner(e, 1)));
        const Eigen::Vector3d mf =
            0.5 * (CornerPos(EdgeCorner(f, 0)) + CornerPos(EdgeCorner(f, 1)));
        normal += me.cross(mf);
        const int c0 = EdgeCorner(e, 0), c1 = EdgeCorner(e, 1);
        outward += inside(c0) ? CornerPos(c1) - CornerPos(c0) : CornerPos(c0) - CornerPos(c1);
      }
      if (normal.dot(outward) < 0) std::reverse(poly.begin(), poly.end());
      for (size_t i = 1; i + 1 < poly.size(); ++i) {
        tris.insert(tris.end(), {poly[0], poly[i], poly[i + 1]});
      }
    }
    if (tris.size() > 3 * MarchingCubesTables::kMaxTriangles) {
      throw Error(Str("marching cubes table: case ", cube, " has ", tris.size() / 3, " triangles"));
    }
    auto& row = t.triangles[cube];
    row.fill(-1);
    std::copy(tris.begin(), tris.end(), row.begin());
  }
  return t;
}

}  // namespace

const MarchingCubesTables& GetMarchingCubesTables() {
  static const MarchingCubesTables tables = BuildTables();
  return tables;
}

}  // namespace bodyslam::slam
