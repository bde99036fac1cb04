#include "bodyslam/slam/map/tsdf_volume.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <opencv2/core/utility.hpp>

#include "bodyslam/core/error.h"
#include "bodyslam/slam/map/block_hash.h"
#include "bodyslam/slam/map/marching_cubes.h"

namespace bodyslam::slam {

void TsdfOptions::Visit(bodyslam::OptionVisitor& v) {
  v.Field("voxel_size", voxel_size,
          "Voxel edge length, metres; 1 mm suits colon-scale scenes (lumen radius 10-25 mm).");
  v.Field("truncation", truncation,
          "TSDF truncation distance, metres; 0 = 4 voxels (4 mm at 1 mm voxels).\n"
          "It must cover the voxel diagonal (sqrt(3) voxels), so every marching-cubes cell at the\n"
          "surface has untruncated values on both sides, plus the depth noise; much more thickens\n"
          "thin structures (haustral folds are a few mm thick) and costs memory.");
  v.Field("min_depth", min_depth,
          "Depth pixels nearer than this (metres) are ignored (0 and NaN are always invalid).");
  v.Field("max_depth", max_depth, "Depth pixels farther than this (metres) are ignored.");
  v.Field("block_size", block_size,
          "Voxels per block edge (power of two, 2..32): 8^3 voxels = 8 mm blocks at 1 mm.");
  v.Field("integrate_color", integrate_color,
          "Fuse colour (vertex colours of mesh.ply / cloud.ply).");
  v.Field("incidence_weighting", incidence_weighting,
          "Weight each observation by cos(incidence angle) (Curless & Levoy); false = weight 1.\n"
          "false is Open3D's behaviour. The angle is between the pixel's ray and the depth map's\n"
          "surface normal; the weight is floored at 0.1. Views at grazing incidence carry the\n"
          "least information and the most bias (the projective distance along a grazing ray is\n"
          "strongly non-linear across a curved wall, which moves marching cubes' linear zero\n"
          "crossing outwards).");
  v.Field("max_weight", max_weight,
          "Cap of the per-voxel weight; 0 = no cap (keeps de-integration exact).\n"
          "A cap makes the map adapt to change but de-integration inexact.");
}

void TsdfOptions::Check() const {
  CheckOption(voxel_size > 0 && std::isfinite(voxel_size), "voxel_size", "must be > 0");
  CheckOption(truncation >= 0 && std::isfinite(truncation), "truncation", "must be >= 0");
  CheckOption(truncation == 0 || truncation >= voxel_size, "truncation",
              Str("must be 0 (auto) or at least voxel_size (", voxel_size, ")"));
  CHECK_OPTION_GE(min_depth, 0);
  CHECK_OPTION_GT(max_depth, min_depth);
  CheckOption(block_size >= 2 && block_size <= 32 && (block_size & (block_size - 1)) == 0,
              "block_size", "must be a power of two in 2..32");
  CheckOption(max_weight >= 0, "max_weight", "must be >= 0 (0 = no cap)");
}

namespace {

// Voxel data of one block: tsdf[N], weight[N], then colour BGR [N][3] when fused.
struct Block {
  Eigen::Vector3i coord;
  int32_t stamp = -1;  // the last frame that put this block in its update list
  std::unique_ptr<float[]> data;
};

constexpr float kInitialTsdf = 1.0f;
// Floor of the incidence weight: a wall seen edge-on still counts a little (about 84 degrees).
constexpr float kMinIncidenceWeight = 0.1f;

}  // namespace

struct TsdfVolume::Impl {
  TsdfOptions options;
  float voxel = 0, trunc = 0;
  int B = 8, shift = 3, N = 512;
  bool color = true;
  std::vector<Block> blocks;
  BlockHash hash;
  int32_t stamp = 0;
  cv::Mat incidence_buffer;

  explicit Impl(const TsdfOptions& o) : options(o) {
    o.Check();
    voxel = float(o.voxel_size);
    trunc = float(o.ResolvedTruncation());
    B = o.block_size;
    shift = 0;
    while ((1 << shift) < B) ++shift;
    N = B * B * B;
    color = o.integrate_color;
  }

  int FloatsPerBlock() const { return N * (color ? 5 : 2); }

  int32_t FindBlock(const Eigen::Vector3i& c) const { return hash.Find(PackBlockKey(c)); }

  // Index of the block at c, created when absent; *created tells which.
  int32_t GetOrCreate(const Eigen::Vector3i& c, bool* created) {
    const auto [idx, inserted] = hash.Insert(PackBlockKey(c), int32_t(blocks.size()));
    *created = inserted;
    if (inserted) {
      Block b;
      b.coord = c;
      const int n = FloatsPerBlock();
      b.data.reset(new float[n]);
      std::fill(b.data.get(), b.data.get() + N, kInitialTsdf);
      std::fill(b.data.get() + N, b.data.get() + n, 0.0f);
      blocks.push_back(std::move(b));
    }
    return idx;
  }

  // Removes block idx (swapping the last block into its slot).
  void RemoveBlock(int32_t idx) {
    hash.Erase(PackBlockKey(blocks[idx].coord));
    const int32_t last = int32_t(blocks.size()) - 1;
    if (idx != last) {
      blocks[idx] = std::move(blocks[last]);
      hash.Assign(PackBlockKey(blocks[idx].coord), idx);
    }
    blocks.pop_back();
  }

  void CheckFrame(const cv::Mat& depth, const cv::Mat& bgr, const io::Intrinsics& K) const {
    if (depth.type() != CV_32FC1) throw Error("TSDF integrate: depth must be CV_32FC1 metres");
    if (depth.cols != K.width || depth.rows != K.height) {
      throw Error(Str("TSDF integrate: depth is ", depth.cols, "x", depth.rows,
                      " but the intrinsics are ", K.width, "x", K.height));
    }
    if (!bgr.empty() && (bgr.type() != CV_8UC3 || bgr.size() != depth.size())) {
      throw Error("TSDF integrate: colour must be empty or CV_8UC3 of the depth's size");
    }
    if (!(K.fx > 0 && K.fy > 0)) throw Error("TSDF integrate: intrinsics need fx, fy > 0");
  }

  // Collects (and with `allocate`, creates) the blocks that the truncation band around the
  // frame's surface points passes through: a 3D DDA over the block grid along each valid pixel's
  // ray segment with ray distance in [-trunc, +trunc] of its depth. Row stripes run in parallel,
  // each collecting its distinct block keys; the merge into the volume's hash is serial.
  std::vector<int32_t> CollectBand(const cv::Mat& depth, const io::Intrinsics& K,
                                   const geometry::Pose3& world_from_cam, bool allocate,
                                   IntegrateStats* stats) {
    ++stamp;
    // Continuous block coordinates g = (x / voxel + 0.5) / B: block floor(g) holds voxel centres
    // round(x / voxel) in [bB, bB + B - 1]. A ray point at z-depth z is g = z * Rg (x_n, y_n, 1)
    // + tg.
    const double to_grid = 1.0 / (double(voxel) * B);
    const Eigen::Matrix3f Rg = (world_from_cam.linear() * to_grid).cast<float>();
    const Eigen::Vector3f tg =
        (world_from_cam.translation() * to_grid + Eigen::Vector3d::Constant(0.5 / B)).cast<float>();
    const float min_d = float(options.min_depth), max_d = float(options.max_depth);
    const float ifx = float(1.0 / K.fx), ify = float(1.0 / K.fy);
    const float cx = float(K.cx), cy = float(K.cy);
    // A fixed stripe count (not the thread count) keeps the block order, and so the mesh's
    // vertex order, the same for any number of threads.
    constexpr int kStripes = 16;
    const int stripes = std::min(depth.rows, kStripes);
    std::vector<std::vector<uint64_t>> stripe_keys(static_cast<size_t>(stripes));
    std::vector<int64_t> stripe_valid(static_cast<size_t>(stripes), 0);
    cv::parallel_for_(cv::Range(0, stripes), [&](const cv::Range& range) {
      for (int s = range.start; s < range.end; ++s) {
        std::vector<uint64_t>& keys = stripe_keys[size_t(s)];
        BlockHash seen;
        // Recently seen keys skip most set lookups (neighbouring pixels share blocks).
        constexpr int kCache = 8;
        uint64_t recent[kCache];
        std::fill(recent, recent + kCache, ~uint64_t{0});
        int recent_pos = 0;
        auto visit = [&](int bx, int by, int bz) {
          const uint64_t key = PackBlockKey(Eigen::Vector3i(bx, by, bz));
          for (int i = 0; i < kCache; ++i) {
            if (recent[i] == key) return;
          }
          recent[recent_pos] = key;
          recent_pos = (recent_pos + 1) % kCache;
          if (seen.Insert(key, 0).second) keys.push_back(key);
        };
        int64_t valid = 0;
        int prev_cell[3] = {std::numeric_limits<int>::min(), 0, 0}, prev_end[3] = {0, 0, 0};
        const int v0 = depth.rows * s / stripes, v1 = depth.rows * (s + 1) / stripes;
        for (int v = v0; v < v1; ++v) {
          const float* row = depth.ptr<float>(v);
          const float yn = (float(v) - cy) * ify;
          for (int u = 0; u < depth.cols; ++u) {
            const float d = row[u];
            if (!(d >= min_d && d <= max_d)) continue;
            ++valid;
            const float xn = (float(u) - cx) * ifx;
            const Eigen::Vector3f ray_g = Rg * Eigen::Vector3f(xn, yn, 1.0f);
            const float dz = trunc / std::sqrt(1.0f + xn * xn + yn * yn);
            const float z0 = std::max(d - dz, 1e-6f), z1 = d + dz;
            const Eigen::Vector3f g0 = z0 * ray_g + tg;
            const Eigen::Vector3f dir = (z1 - z0) * ray_g;
            int cell[3], end[3], step[3];
            float t_max[3], t_delta[3];
            int axis_steps = 0;
            for (int a = 0; a < 3; ++a) {
              cell[a] = int(std::floor(g0[a]));
              end[a] = int(std::floor(g0[a] + dir[a]));
              axis_steps += std::abs(end[a] - cell[a]);
            }
            // A segment whose end cells are equal or face-adjacent visits exactly those cells;
            // when they are the previous pixel's, there is nothing new.
            if (axis_steps <= 1 && std::equal(cell, cell + 3, prev_cell) &&
                std::equal(end, end + 3, prev_end)) {
              continue;
            }
            std::copy(cell, cell + 3, prev_cell);
            std::copy(end, end + 3, prev_end);
            if (axis_steps > 1) prev_cell[0] = std::numeric_limits<int>::min();  // never reused
            for (int a = 0; a < 3; ++a) {
              if (dir[a] > 0) {
                step[a] = 1;
                t_delta[a] = 1.0f / dir[a];
                t_max[a] = (float(cell[a] + 1) - g0[a]) * t_delta[a];
              } else if (dir[a] < 0) {
                step[a] = -1;
                t_delta[a] = -1.0f / dir[a];
                t_max[a] = (g0[a] - float(cell[a])) * t_delta[a];
              } else {
                step[a] = 0;
                t_delta[a] = t_max[a] = std::numeric_limits<float>::infinity();
              }
            }
            visit(cell[0], cell[1], cell[2]);
            for (int guard = 0; guard < 64; ++guard) {
              if (cell[0] == end[0] && cell[1] == end[1] && cell[2] == end[2]) break;
              const int a = t_max[0] < t_max[1] ? (t_max[0] < t_max[2] ? 0 : 2)
                                                : (t_max[1] < t_max[2] ? 1 : 2);
              if (t_max[a] > 1.0f) break;
              cell[a] += step[a];
              t_max[a] += t_delta[a];
              visit(cell[0], cell[1], cell[2]);
            }
          }
        }
        stripe_valid[size_t(s)] = valid;
      }
    });

    std::vector<int32_t> list;
    for (int s = 0; s < stripes; ++s) {
      stats->valid_pixels += stripe_valid[size_t(s)];
      for (uint64_t key : stripe_keys[size_t(s)]) {
        int32_t idx;
        if (allocate) {
          bool created;
          idx = GetOrCreate(UnpackBlockKey(key), &created);
          stats->blocks_allocated += created;
        } else {
          idx = hash.Find(key);
          if (idx == BlockHash::kNone) continue;
        }
        Block& b = blocks[size_t(idx)];
        if (b.stamp != stamp) {
          b.stamp = stamp;
          list.push_back(idx);
        }
      }
    }
    return list;
  }

  // Per-pixel observation weight cos(incidence) = |n . ray| / |ray| with the normal n of the
  // depth map (cross product of central differences of the back-projected points; one-sided at
  // invalid neighbours), floored at kMinIncidenceWeight; kMinIncidenceWeight where no normal can
  // be formed. Empty when incidence weighting is off.
  cv::Mat IncidenceWeights(const cv::Mat& depth, const io::Intrinsics& K) {
    if (!options.incidence_weighting) return {};
    incidence_buffer.create(depth.size(), CV_32F);  // reused across frames of one size
    cv::Mat out = incidence_buffer;
    out.setTo(0);
    const float min_d = float(options.min_depth), max_d = float(options.max_depth);
    const float ifx = float(1.0 / K.fx), ify = float(1.0 / K.fy);
    const float cx = float(K.cx), cy = float(K.cy);
    const int W = depth.cols, H = depth.rows;
    cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rows) {
      auto valid = [&](float d) { return d >= min_d && d <= max_d; };
      // Back-projected point of pixel (u, v) with depth d.
      auto point = [&](int u, int v, float d) {
        return Eigen::Vector3f((float(u) - cx) * ifx * d, (float(v) - cy) * ify * d, d);
      };
      for (int v = rows.start; v < rows.end; ++v) {
        const float* row = depth.ptr<float>(v);
        const float* up = v > 0 ? depth.ptr<float>(v - 1) : nullptr;
        const float* down = v + 1 < H ? depth.ptr<float>(v + 1) : nullptr;
        float* o = out.ptr<float>(v);
        for (int u = 0; u < W; ++u) {
          const float d = row[u];
          if (!valid(d)) continue;
          o[u] = kMinIncidenceWeight;
          const Eigen::Vector3f c = point(u, v, d);
          // Central differences, one-sided where a neighbour is invalid.
          const bool l = u > 0 && valid(row[u - 1]), r = u + 1 < W && valid(row[u + 1]);
          const bool t = up && valid(up[u]), b = down && valid(down[u]);
          if (!(l || r) || !(t || b)) continue;
          const Eigen::Vector3f gx =
              (r ? point(u + 1, v, row[u + 1]) : c) - (l ? point(u - 1, v, row[u - 1]) : c);
          const Eigen::Vector3f gy =
              (b ? point(u, v + 1, down[u]) : c) - (t ? point(u, v - 1, up[u]) : c);
          const Eigen::Vector3f n = gx.cross(gy);
          const float denom = n.norm() * c.norm();
          if (denom > 0) o[u] = std::max(kMinIncidenceWeight, std::abs(n.dot(c)) / denom);
        }
      }
    });
    return out;
  }

  // The per-voxel update of every listed block (in parallel); returns per-block "now empty".
  IntegrateStats Update(const cv::Mat& depth, const cv::Mat& bgr, const io::Intrinsics& K,
                        const geometry::Pose3& world_from_cam, float weight) {
    CheckFrame(depth, bgr, K);
    IntegrateStats stats;
    const bool remove = weight < 0;
    std::vector<int32_t> list = CollectBand(depth, K, world_from_cam, !remove, &stats);
    stats.blocks_updated = int64_t(list.size());
    stats.voxels_visited = stats.blocks_updated * N;

    const geometry::Pose3 cam_from_world = geometry::InversePose(world_from_cam);
    const Eigen::Matrix3f R = cam_from_world.linear().cast<float>();
    const Eigen::Vector3f t = cam_from_world.translation().cast<float>();
    const Eigen::Vector3f dx = R.col(0) * voxel, dy = R.col(1) * voxel, dz = R.col(2) * voxel;
    const float fx = float(K.fx), fy = float(K.fy), cx = float(K.cx), cy = float(K.cy);
    const float W = float(depth.cols) - 0.5f, H = float(depth.rows) - 0.5f;
    const float min_d = float(options.min_depth), max_d = float(options.max_depth);
    const float inv_trunc = 1.0f / trunc;
    const float max_w =
        options.max_weight > 0 ? float(options.max_weight) : std::numeric_limits<float>::infinity();
    const float reset_w = 1e-4f * kMinIncidenceWeight * std::abs(weight);
    const cv::Mat incidence = IncidenceWeights(depth, K);
    const float* wptr = incidence.empty() ? nullptr : incidence.ptr<float>();
    const bool use_color = color && !bgr.empty();
    const size_t dstep = depth.step1();
    const float* dptr = depth.ptr<float>();
    const uint8_t* cptr = use_color ? bgr.ptr<uint8_t>() : nullptr;
    const size_t cstep = use_color ? bgr.step1() : 0;
    const int Bn = B, Nn = N;

    std::vector<int64_t> updated(list.size(), 0);
    std::vector<uint8_t> empty(list.size(), 0);
    cv::parallel_for_(cv::Range(0, int(list.size())), [&](const cv::Range& range) {
      for (int li = range.start; li < range.end; ++li) {
        Block& b = blocks[list[li]];
        float* T = b.data.get();
        float* Wt = T + Nn;
        float* C = color ? T + 2 * Nn : nullptr;
        const Eigen::Vector3f base = (b.coord * Bn).cast<float>() * voxel;
        const Eigen::Vector3f p0 = R * base + t;
        int64_t n_updated = 0;
        int i = 0;
        for (int z = 0; z < Bn; ++z) {
          for (int y = 0; y < Bn; ++y) {
            Eigen::Vector3f p = p0 + float(z) * dz + float(y) * dy;
            for (int x = 0; x < Bn; ++x, ++i, p += dx) {
              if (p.z() <= 0) continue;
              const float iz = 1.0f / p.z();
              const float xn = p.x() * iz, yn = p.y() * iz;
              const float uf = fx * xn + cx, vf = fy * yn + cy;
              if (!(uf >= -0.5f && uf < W && vf >= -0.5f && vf < H)) continue;
              const int iu = int(uf + 0.5f), iv = int(vf + 0.5f);
              const float d = dptr[size_t(iv) * dstep + iu];
              if (!(d >= min_d && d <= max_d)) continue;
              const float sdf = (d - p.z()) * std::sqrt(1.0f + xn * xn + yn * yn);
              if (sdf < -trunc) continue;
              const float obs = std::min(1.0f, sdf * inv_trunc);
              const float w_old = Wt[i];
              if (remove && w_old <= 0) continue;
              const float w_obs =
                  wptr ? weight * wptr[size_t(iv) * size_t(depth.cols) + iu] : weight;
              const float w_new = w_old + w_obs;
              ++n_updated;
              if (w_new <= reset_w) {
                T[i] = kInitialTsdf;
                Wt[i] = 0;
                if (C) C[3 * i] = C[3 * i + 1] = C[3 * i + 2] = 0;
                continue;
              }
              const float inv_w = 1.0f / w_new;
              T[i] = (T[i] * w_old + obs * w_obs) * inv_w;
              if (use_color) {
                const uint8_t* px = cptr + size_t(iv) * cstep + 3 * size_t(iu);
                float* c = C + 3 * i;
                c[0] = (c[0] * w_old + px[0] * w_obs) * inv_w;
                c[1] = (c[1] * w_old + px[1] * w_obs) * inv_w;
                c[2] = (c[2] * w_old + px[2] * w_obs) * inv_w;
              }
              Wt[i] = std::min(w_new, max_w);
            }
          }
        }
        updated[li] = n_updated;
        // Blocks with no observed voxel are freed: emptied by Deintegrate, or allocated for
        // this frame's band while none of their voxel centres met the update's tests.
        if (remove || n_updated == 0) {
          bool all_zero = true;
          for (int k = 0; k < Nn && all_zero; ++k) all_zero = Wt[k] == 0;
          empty[li] = all_zero;
        }
      }
    });
    for (int64_t n : updated) stats.voxels_updated += n;
    std::vector<int32_t> dead;
    for (size_t li = 0; li < list.size(); ++li) {
      if (empty[li]) dead.push_back(list[li]);
    }
    // Descending, so that the block swapped into a freed slot is always one that stays.
    std::sort(dead.rbegin(), dead.rend());
    for (int32_t idx : dead) RemoveBlock(idx);
    if (remove) {
      stats.blocks_freed = int64_t(dead.size());
    } else {
      stats.blocks_allocated -= int64_t(dead.size());
    }
    return stats;
  }

  // ---- Surface extraction --------------------------------------------------------------------

  // The 27 blocks around one block, for voxel access at local coordinates in [-B, 2B).
  struct Neighborhood {
    const Impl* v;
    std::array<const Block*, 27> nb;
    Neighborhood(const Impl* volume, const Block& center) : v(volume) {
      for (int dz = -1; dz <= 1; ++dz) {
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dx = -1; dx <= 1; ++dx) {
            const int32_t idx = v->FindBlock(center.coord + Eigen::Vector3i(dx, dy, dz));
            nb[(dx + 1) + 3 * (dy + 1) + 9 * (dz + 1)] =
                idx == BlockHash::kNone ? nullptr : &v->blocks[idx];
          }
        }
      }
    }
    // Voxel offset in its block, and the block (nullptr when absent).
    const Block* Locate(int x, int y, int z, int* offset) const {
      const int bx = x >> v->shift, by = y >> v->shift, bz = z >> v->shift;  // -1, 0 or 1
      const int m = v->B - 1;
      *offset = ((z & m) * v->B + (y & m)) * v->B + (x & m);
      return nb[(bx + 1) + 3 * (by + 1) + 9 * (bz + 1)];
    }
    // tsdf of an observed voxel; false when unobserved.
    bool Tsdf(int x, int y, int z, float* value) const {
      int off;
      const Block* b = Locate(x, y, z, &off);
      if (!b || b->data[v->N + off] <= 0) return false;
      *value = b->data[off];
      return true;
    }
    // Central-difference gradient (one-sided where a neighbour is unobserved).
    Eigen::Vector3f Gradient(int x, int y, int z, float center) const {
      Eigen::Vector3f g;
      const int p[3] = {x, y, z};
      for (int a = 0; a < 3; ++a) {
        int lo[3] = {p[0], p[1], p[2]}, hi[3] = {p[0], p[1], p[2]};
        --lo[a];
        ++hi[a];
        float fl, fh;
        const bool has_l = Tsdf(lo[0], lo[1], lo[2], &fl), has_h = Tsdf(hi[0], hi[1], hi[2], &fh);
        if (has_l && has_h) {
          g[a] = 0.5f * (fh - fl);
        } else if (has_h) {
          g[a] = fh - center;
        } else if (has_l) {
          g[a] = center - fl;
        } else {
          g[a] = 0;
        }
      }
      return g;
    }
  };

  // Mesh extraction, in four parallel passes over the blocks with serial prefix sums between
  // them, writing straight into the output arrays, each sized exactly once:
  //   A. per block: its crossing edges (the three edges leaving each voxel in +x, +y, +z, edge
  //      key 3 i + a, both voxels observed, signs differ) and, for a mesh, its active cells
  //      (all eight corners observed, mixed signs) with their triangle count;
  //   B. the triangles, with vertex indices into the list of all crossing edges (blocks in
  //      storage order, edge keys ascending: the order of the point cloud);
  //   C. the vertices some triangle uses, marked in one bit per crossing edge, renumbered in
  //      order (unreferenced ones dropped) and the triangles' indices rewritten;
  //   D. position, normal and colour of each used vertex, written at its final index.
  // Only the values of used vertices are computed. Beyond the mesh itself the passes hold, per
  // block with a crossing, a bit per edge plus a 32-bit count per 64 edges (3 N / 8 + 3 N / 16
  // bytes: 288 bytes for 8^3 blocks), per block with active cells 4 bytes per active cell (freed
  // after pass B), and one bit per crossing edge; no per-block vertex or triangle copies.
  static constexpr int kMaxBlockVoxels = 32 * 32 * 32;  // TsdfOptions::Check's block_size <= 32
  // Crossing counts per block (<= 3 N) in uint32_t; active cells as offset << 8 | case.
  static_assert(3ull * kMaxBlockVoxels <= std::numeric_limits<uint32_t>::max(), "edge count");
  static_assert((uint64_t(kMaxBlockVoxels) << 8) <= std::numeric_limits<uint32_t>::max(),
                "active cell packing");

  struct BlockEdges {
    // Allocated only for blocks with a crossing edge: bit k of word k / 64 set when edge k
    // crosses; rank[w] = crossings in words 0..w-1, so edge k's vertex is the block's
    // rank[k / 64] + popcount(bits[k / 64] below bit k)-th.
    std::unique_ptr<uint64_t[]> bits;
    std::unique_ptr<uint32_t[]> rank;
    uint32_t crossings = 0;
    uint32_t triangles = 0;
    std::vector<uint32_t> cells;  // active cells, offset << 8 | marching-cubes case
    uint32_t Rank(int key) const {
      const int w = key >> 6;
      return rank[w] + uint32_t(__builtin_popcountll(bits[w] & ((uint64_t(1) << (key & 63)) - 1)));
    }
  };

  int EdgeWords() const { return (3 * N + 63) / 64; }

  // This block and its +x/+y/+z neighbours (index c = dx | dy << 1 | dz << 2), the blocks that
  // the cells and the +x/+y/+z edges of the block's voxels reach.
  void UpperNeighbours(int32_t bi, const Block* nb[8], int32_t nb_index[8]) const {
    const Block& b = blocks[bi];
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3i d(c & 1, (c >> 1) & 1, (c >> 2) & 1);
      nb_index[c] = c == 0 ? bi : FindBlock(b.coord + d);
      nb[c] = nb_index[c] == BlockHash::kNone ? nullptr : &blocks[nb_index[c]];
    }
  }

  // Pass A for one block; `scratch` holds EdgeWords() words, `cells` is reused.
  // tri_count[case] = triangles of a marching-cubes case.
  void ClassifyBlock(int32_t bi, bool triangles, const std::vector<uint8_t>& tri_count,
                     uint64_t* scratch, std::vector<uint32_t>* cells, BlockEdges* out) const {
    const Block* nb[8];
    int32_t nb_index[8];
    UpperNeighbours(bi, nb, nb_index);
    const int words = EdgeWords(), m = B - 1;
    std::fill(scratch, scratch + words, uint64_t(0));
    const float* T = blocks[bi].data.get();
    const float* Wt = T + N;
    uint32_t crossings = 0;
    int i = 0;
    for (int z = 0; z < B; ++z) {
      for (int y = 0; y < B; ++y) {
        for (int x = 0; x < B; ++x, ++i) {
          if (Wt[i] <= 0) continue;
          const bool neg0 = T[i] < 0;
          for (int a = 0; a < 3; ++a) {
            const int xn = x + (a == 0), yn = y + (a == 1), zn = z + (a == 2);
            const Block* blk = nb[(xn > m) | ((yn > m) << 1) | ((zn > m) << 2)];
            const int off = ((zn & m) * B + (yn & m)) * B + (xn & m);
            if (!blk || blk->data[N + off] <= 0 || (blk->data[off] < 0) == neg0) continue;
            const int key = 3 * i + a;
            scratch[key >> 6] |= uint64_t(1) << (key & 63);
            ++crossings;
          }
        }
      }
    }
    if (crossings > 0) {
      out->bits.reset(new uint64_t[size_t(words)]);
      out->rank.reset(new uint32_t[size_t(words)]);
      uint32_t r = 0;
      for (int w = 0; w < words; ++w) {
        out->bits[w] = scratch[w];
        out->rank[w] = r;
        r += uint32_t(__builtin_popcountll(scratch[w]));
      }
    }
    out->crossings = crossings;
    if (!triangles) return;
    cells->clear();
    uint32_t n_tris = 0;
    i = 0;
    for (int z = 0; z < B; ++z) {
      for (int y = 0; y < B; ++y) {
        for (int x = 0; x < B; ++x, ++i) {
          if (Wt[i] <= 0) continue;
          int cube = T[i] < 0 ? 1 : 0;
          bool ok = true;
          for (int c = 1; c < 8; ++c) {
            const int cx = x + (c & 1), cy = y + ((c >> 1) & 1), cz = z + ((c >> 2) & 1);
            const Block* blk = nb[(cx > m) | ((cy > m) << 1) | ((cz > m) << 2)];
            const int off = ((cz & m) * B + (cy & m)) * B + (cx & m);
            if (!blk || blk->data[N + off] <= 0) {
              ok = false;
              break;
            }
            if (blk->data[off] < 0) cube |= 1 << c;
          }
          if (!ok || cube == 0 || cube == 255) continue;
          cells->push_back(uint32_t(i) << 8 | uint32_t(cube));
          n_tris += tri_count[size_t(cube)];
        }
      }
    }
    out->cells.assign(cells->begin(), cells->end());  // exact size
    out->triangles = n_tris;
  }

  // What the mesh passes share: per block its crossing edges and active cells, and its first
  // vertex (crossing edge) and triangle in the whole volume's numbering; then which crossing edges
  // the mesh keeps as vertices.
  struct MeshPass {
    std::vector<uint8_t> tri_count;  // triangles of each marching-cubes case
    std::vector<BlockEdges> edges;
    std::vector<int64_t> vertex_offset, tri_offset;  // per block, and the totals at the end
    std::vector<uint64_t> used;      // bit g: crossing edge g is a vertex of the mesh
    std::vector<int32_t> used_rank;  // used edges in the words before each word
    int32_t n_used = 0;
    int64_t crossings() const { return vertex_offset.back(); }
    int64_t triangles() const { return tri_offset.back(); }
    // Crossing edge g's index among the used ones (its vertex's index in the mesh).
    int32_t NewIndex(int64_t g) const {
      const size_t w = size_t(g >> 6);
      return used_rank[w] + __builtin_popcountll(used[w] & ((uint64_t(1) << (g & 63)) - 1));
    }
  };

  // Marching cubes with one vertex per crossing edge, shared by the cells and blocks that meet at
  // it; `triangles` false gives the vertices alone (a cloud).
  io::Mesh Mesh(bool triangles) const {
    io::Mesh mesh;
    if (blocks.empty()) return mesh;
    MeshPass pass = ClassifyBlocks(triangles);
    if (triangles) EmitTriangles(&pass, &mesh);
    KeepUsedVertices(triangles, &pass, &mesh);
    PlaceVertices(&pass, &mesh);
    return mesh;
  }

  // Each block's crossing edges and active cells (in parallel), then the offsets that number
  // the crossing edges and triangles of all blocks in order.
  MeshPass ClassifyBlocks(bool triangles) const {
    const int n_blocks = int(blocks.size());
    const MarchingCubesTables& mc = GetMarchingCubesTables();
    MeshPass pass;
    pass.tri_count.assign(256, 0);
    for (int c = 0; c < 256; ++c) {
      while (mc.triangles[size_t(c)][size_t(3 * pass.tri_count[size_t(c)])] >= 0)
        ++pass.tri_count[size_t(c)];
    }
    pass.edges.resize(static_cast<size_t>(n_blocks));
    cv::parallel_for_(cv::Range(0, n_blocks), [&](const cv::Range& range) {
      std::vector<uint64_t> scratch(static_cast<size_t>(EdgeWords()));
      std::vector<uint32_t> cells;
      for (int bi = range.start; bi < range.end; ++bi) {
        ClassifyBlock(bi, triangles, pass.tri_count, scratch.data(), &cells,
                      &pass.edges[size_t(bi)]);
      }
    });
    pass.vertex_offset.assign(size_t(n_blocks) + 1, 0);
    pass.tri_offset = pass.vertex_offset;
    for (size_t bi = 0; bi < size_t(n_blocks); ++bi) {
      pass.vertex_offset[bi + 1] = pass.vertex_offset[bi] + pass.edges[bi].crossings;
      pass.tri_offset[bi + 1] = pass.tri_offset[bi] + pass.edges[bi].triangles;
    }
    if (pass.crossings() > int64_t(std::numeric_limits<int32_t>::max())) {
      throw Error(Str("TSDF mesh: ", pass.crossings(),
                      " crossing edges, more than 32-bit vertex indices hold"));
    }
    return pass;
  }

  // Every active cell's triangles, each corner the global number of its crossing edge (the edge's
  // owner block's first vertex + its rank there). Frees the cells.
  void EmitTriangles(MeshPass* pass, io::Mesh* mesh) const {
    const MarchingCubesTables& mc = GetMarchingCubesTables();
    std::vector<BlockEdges>& edges = pass->edges;
    mesh->triangles.resize(size_t(pass->triangles()));
    cv::parallel_for_(cv::Range(0, int(blocks.size())), [&](const cv::Range& range) {
      const int m = B - 1;
      for (int bi = range.start; bi < range.end; ++bi) {
        BlockEdges& be = edges[size_t(bi)];
        if (be.cells.empty()) continue;
        const Block* nb[8];
        int32_t nb_index[8];
        UpperNeighbours(bi, nb, nb_index);
        Eigen::Vector3i* tri = mesh->triangles.data() + pass->tri_offset[size_t(bi)];
        for (const uint32_t cell : be.cells) {
          const int i = int(cell >> 8), cube = int(cell & 255);
          const int x = i & m, y = (i >> shift) & m, z = i >> (2 * shift);
          const auto& row = mc.triangles[size_t(cube)];
          for (int k = 0; row[size_t(k)] >= 0; k += 3, ++tri) {
            for (int j = 0; j < 3; ++j) {
              const int e = row[size_t(k + j)];
              const int c0 = EdgeCorner(e, 0);
              const int cx = x + (c0 & 1), cy = y + ((c0 >> 1) & 1), cz = z + ((c0 >> 2) & 1);
              const int which = (cx > m) | ((cy > m) << 1) | ((cz > m) << 2);
              const int off = ((cz & m) * B + (cy & m)) * B + (cx & m);
              const int32_t owner = nb_index[which];
              (*tri)[j] = int(pass->vertex_offset[size_t(owner)] +
                              edges[size_t(owner)].Rank(3 * off + e / 4));
            }
          }
        }
        be.cells = {};  // release
      }
    });
  }

  // The crossing edges the mesh keeps: those a triangle uses (every one, for a cloud), renumbered
  // densely in order; the triangles' corners follow the new numbers.
  void KeepUsedVertices(bool triangles, MeshPass* pass, io::Mesh* mesh) const {
    const int64_t total = pass->crossings();
    std::vector<uint64_t>& used = pass->used;
    used.assign(size_t((total + 63) / 64), triangles ? 0 : ~uint64_t(0));
    if (triangles) {
      for (const Eigen::Vector3i& tri : mesh->triangles) {
        for (int j = 0; j < 3; ++j) used[size_t(tri[j]) >> 6] |= uint64_t(1) << (tri[j] & 63);
      }
    } else if (total % 64 != 0) {
      used.back() = (uint64_t(1) << (total % 64)) - 1;
    }
    pass->used_rank.resize(used.size());
    pass->n_used = 0;
    for (size_t w = 0; w < used.size(); ++w) {
      pass->used_rank[w] = pass->n_used;
      pass->n_used += __builtin_popcountll(used[w]);
    }
    if (!triangles) return;
    const int64_t n_tris = pass->triangles();
    cv::parallel_for_(cv::Range(0, int((n_tris + 4095) / 4096)), [&](const cv::Range& range) {
      const int64_t end = std::min(n_tris, int64_t(range.end) * 4096);
      for (int64_t t = int64_t(range.start) * 4096; t < end; ++t) {
        Eigen::Vector3i& tri = mesh->triangles[size_t(t)];
        for (int j = 0; j < 3; ++j) tri[j] = pass->NewIndex(tri[j]);
      }
    });
  }

  // Each kept vertex where the TSDF crosses zero along its edge (linear), with the interpolated
  // gradient as its normal and the interpolated colour. Frees the edge bits.
  void PlaceVertices(MeshPass* pass, io::Mesh* mesh) const {
    const int32_t n_used = pass->n_used;
    const std::vector<uint64_t>& used = pass->used;
    mesh->vertices.resize(size_t(n_used));
    mesh->normals.resize(size_t(n_used));
    if (color) mesh->colors.resize(size_t(n_used));
    cv::parallel_for_(cv::Range(0, int(blocks.size())), [&](const cv::Range& range) {
      for (int bi = range.start; bi < range.end; ++bi) {
        BlockEdges& be = pass->edges[size_t(bi)];
        if (be.crossings == 0) continue;
        const Block& b = blocks[size_t(bi)];
        const Neighborhood nbh(this, b);
        const float* T = b.data.get();
        const Eigen::Vector3i base = b.coord * B;
        const int64_t first = pass->vertex_offset[size_t(bi)];
        int32_t out = pass->NewIndex(first);
        int64_t g = first;
        for (int w = 0; w < EdgeWords(); ++w) {
          for (uint64_t word = be.bits[size_t(w)]; word != 0; word &= word - 1, ++g) {
            if (!((used[size_t(g >> 6)] >> (g & 63)) & 1)) continue;
            const int key = 64 * w + __builtin_ctzll(word);
            const int i = key / 3, a = key - 3 * i;
            const int x = i & (B - 1), y = (i >> shift) & (B - 1), z = i >> (2 * shift);
            const int xn = x + (a == 0), yn = y + (a == 1), zn = z + (a == 2);
            int off;
            const Block* nb = nbh.Locate(xn, yn, zn, &off);
            const float f0 = T[i], f1 = nb->data[off];
            const float s = f0 / (f0 - f1);  // in [0, 1]
            Eigen::Vector3f pos = (base + Eigen::Vector3i(x, y, z)).cast<float>();
            pos[a] += s;
            const Eigen::Vector3f g0 = nbh.Gradient(x, y, z, f0);
            const Eigen::Vector3f g1 = nbh.Gradient(xn, yn, zn, f1);
            Eigen::Vector3f n = (1 - s) * g0 + s * g1;
            const float len = n.norm();
            n = len > 0 ? Eigen::Vector3f(n / len) : Eigen::Vector3f::Zero();
            mesh->vertices[size_t(out)] = pos * voxel;
            mesh->normals[size_t(out)] = n;
            if (color) {
              const float* c0 = T + 2 * N + 3 * i;
              const float* c1 = nb->data.get() + 2 * N + 3 * off;
              Eigen::Matrix<uint8_t, 3, 1> rgb;
              for (int k = 0; k < 3; ++k) {  // stored BGR -> RGB
                const float c = (1 - s) * c0[2 - k] + s * c1[2 - k];
                rgb[k] = uint8_t(std::clamp(std::lround(c), 0L, 255L));
              }
              mesh->colors[size_t(out)] = rgb;
            }
            ++out;
          }
        }
        be.bits.reset();  // release
        be.rank.reset();
      }
    });
  }
};

TsdfVolume::TsdfVolume(const TsdfOptions& options) : impl_(std::make_unique<Impl>(options)) {}
TsdfVolume::~TsdfVolume() = default;
TsdfVolume::TsdfVolume(TsdfVolume&&) noexcept = default;
TsdfVolume& TsdfVolume::operator=(TsdfVolume&&) noexcept = default;

IntegrateStats TsdfVolume::Integrate(const cv::Mat& depth_m, const cv::Mat& bgr,
                                     const io::Intrinsics& K, const geometry::Pose3& world_from_cam,
                                     float weight) {
  if (!(weight > 0)) throw Error(Str("TSDF integrate: weight must be > 0, got ", weight));
  return impl_->Update(depth_m, bgr, K, world_from_cam, weight);
}

IntegrateStats TsdfVolume::Deintegrate(const cv::Mat& depth_m, const cv::Mat& bgr,
                                       const io::Intrinsics& K,
                                       const geometry::Pose3& world_from_cam, float weight) {
  if (!(weight > 0)) throw Error(Str("TSDF deintegrate: weight must be > 0, got ", weight));
  return impl_->Update(depth_m, bgr, K, world_from_cam, -weight);
}

void TsdfVolume::Reintegrate(const cv::Mat& depth_m, const cv::Mat& bgr, const io::Intrinsics& K,
                             const geometry::Pose3& old_world_from_cam,
                             const geometry::Pose3& new_world_from_cam, float weight) {
  Deintegrate(depth_m, bgr, K, old_world_from_cam, weight);
  Integrate(depth_m, bgr, K, new_world_from_cam, weight);
}

void TsdfVolume::IntegrateSdf(const std::function<double(const Eigen::Vector3d&)>& sdf,
                              const Eigen::AlignedBox3d& box, float weight,
                              const Eigen::Vector3f& rgb) {
  if (!(weight > 0)) throw Error(Str("TSDF IntegrateSdf: weight must be > 0, got ", weight));
  Impl& m = *impl_;
  const Eigen::Vector3i lo = (box.min() / m.voxel).array().ceil().cast<int>();
  const Eigen::Vector3i hi = (box.max() / m.voxel).array().floor().cast<int>();
  if ((hi.array() < lo.array()).any()) return;
  auto block_of = [&m](int i) { return i >> m.shift; };
  const float max_w = m.options.max_weight > 0 ? float(m.options.max_weight)
                                               : std::numeric_limits<float>::infinity();
  std::vector<float> values(size_t(m.N));
  for (int bz = block_of(lo.z()); bz <= block_of(hi.z()); ++bz) {
    for (int by = block_of(lo.y()); by <= block_of(hi.y()); ++by) {
      for (int bx = block_of(lo.x()); bx <= block_of(hi.x()); ++bx) {
        const Eigen::Vector3i bc(bx, by, bz);
        bool near = false;
        int i = 0;
        for (int z = 0; z < m.B; ++z) {
          for (int y = 0; y < m.B; ++y) {
            for (int x = 0; x < m.B; ++x, ++i) {
              const Eigen::Vector3i v = bc * m.B + Eigen::Vector3i(x, y, z);
              if ((v.array() < lo.array()).any() || (v.array() > hi.array()).any()) {
                values[size_t(i)] = std::numeric_limits<float>::quiet_NaN();
                continue;
              }
              const float s = float(sdf(v.cast<double>() * double(m.voxel)));
              values[size_t(i)] = s;
              near = near || std::abs(s) < m.trunc;
            }
          }
        }
        if (!near) continue;
        bool created;
        Block& b = m.blocks[m.GetOrCreate(bc, &created)];
        float* T = b.data.get();
        float* Wt = T + m.N;
        for (int k = 0; k < m.N; ++k) {
          const float s = values[size_t(k)];
          if (!(s >= -m.trunc)) continue;  // NaN (outside the box) or too far behind
          const float obs = std::min(1.0f, s / m.trunc);
          const float w_new = Wt[k] + weight;
          T[k] = (T[k] * Wt[k] + obs * weight) / w_new;
          if (m.color) {
            float* c = T + 2 * m.N + 3 * k;
            for (int j = 0; j < 3; ++j) c[j] = (c[j] * Wt[k] + rgb[2 - j] * weight) / w_new;
          }
          Wt[k] = std::min(w_new, max_w);
        }
      }
    }
  }
}

io::Mesh TsdfVolume::ExtractMesh() const { return impl_->Mesh(true); }
io::Mesh TsdfVolume::ExtractPointCloud() const { return impl_->Mesh(false); }

void TsdfVolume::ForEachVoxel(const std::function<void(const Eigen::Vector3i&, float, float,
                                                       const Eigen::Vector3f&)>& fn) const {
  const Impl& m = *impl_;
  for (const Block& b : m.blocks) {
    const float* T = b.data.get();
    int i = 0;
    for (int z = 0; z < m.B; ++z) {
      for (int y = 0; y < m.B; ++y) {
        for (int x = 0; x < m.B; ++x, ++i) {
          const float w = T[m.N + i];
          if (w == 0) continue;
          const Eigen::Vector3f c =
              m.color ? Eigen::Vector3f(T[2 * m.N + 3 * i], T[2 * m.N + 3 * i + 1],
                                        T[2 * m.N + 3 * i + 2])
                      : Eigen::Vector3f::Zero();
          fn(b.coord * m.B + Eigen::Vector3i(x, y, z), T[i], w, c);
        }
      }
    }
  }
}

bool TsdfVolume::Query(const Eigen::Vector3d& point, float* tsdf, float* weight) const {
  const Impl& m = *impl_;
  const Eigen::Vector3i v = (point / m.voxel).array().round().cast<int>();
  const Eigen::Vector3i bc(v.x() >> m.shift, v.y() >> m.shift, v.z() >> m.shift);
  const int32_t idx = m.FindBlock(bc);
  if (idx == BlockHash::kNone) return false;
  const int msk = m.B - 1;
  const int off = ((v.z() & msk) * m.B + (v.y() & msk)) * m.B + (v.x() & msk);
  const float* T = m.blocks[idx].data.get();
  if (T[m.N + off] <= 0) return false;
  if (tsdf) *tsdf = T[off];
  if (weight) *weight = T[m.N + off];
  return true;
}

void TsdfVolume::Clear() {
  impl_->blocks.clear();
  impl_->hash.Clear();
}

size_t TsdfVolume::num_blocks() const { return impl_->blocks.size(); }

size_t TsdfVolume::memory_bytes() const {
  return impl_->blocks.size() * (sizeof(Block) + sizeof(float) * size_t(impl_->FloatsPerBlock())) +
         impl_->hash.memory_bytes();
}

const TsdfOptions& TsdfVolume::options() const { return impl_->options; }
double TsdfVolume::truncation() const { return impl_->trunc; }

}  // namespace bodyslam::slam
