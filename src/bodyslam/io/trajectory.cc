#include "bodyslam/io/trajectory.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/geometry/rotation.h"

namespace bodyslam::io {
namespace {

// A quaternion whose norm is this close to 1 is normalised silently: real TUM files print 4
// digits, so their norms are off by up to ~1e-4.
constexpr double kQuaternionNormTolerance = 1e-2;

struct Row {
  int line = 0;  // 1-based line number in the file
  std::vector<double> values;
};

// Splits on spaces, tabs and commas; parses with std::from_chars (locale-independent).
std::vector<Row> ReadRows(const std::filesystem::path& path, size_t columns,
                          const char* column_names) {
  const std::string text = ReadFileToString(path);
  std::vector<Row> rows;
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const size_t first = line.find_first_not_of(" \t,");
    if (first == std::string::npos || line[first] == '#') continue;
    Row row;
    row.line = line_no;
    size_t pos = first;
    while (pos < line.size()) {
      const size_t end = std::min(line.find_first_of(" \t,", pos), line.size());
      const std::string token = line.substr(pos, end - pos);
      const char* begin = token.c_str();
      if (*begin == '+') ++begin;
      double value = 0;
      const auto [ptr, ec] = std::from_chars(begin, token.c_str() + token.size(), value);
      if (ec != std::errc() || ptr != token.c_str() + token.size()) {
        throw Error(Str(path.string(), ":", line_no, ": column ", row.values.size() + 1,
                        ": not a number: '", token, "'"));
      }
      if (!std::isfinite(value)) {
        throw Error(Str(path.string(), ":", line_no, ": column ", row.values.size() + 1,
                        ": not a finite number: '", token, "'"));
      }
      row.values.push_back(value);
      pos = line.find_first_not_of(" \t,", end);
      if (pos == std::string::npos) break;
    }
    if (row.values.size() != columns) {
      throw Error(Str(path.string(), ":", line_no, ": expected ", columns, " numbers (",
                      column_names, "), got ", row.values.size()));
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

void AppendNumber(std::string& out, double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.17g", v);
  out += buf;
}

}  // namespace

Trajectory ReadTumTrajectory(const std::filesystem::path& path) {
  const auto rows = ReadRows(path, 8, "t tx ty tz qx qy qz qw");
  Trajectory traj;
  traj.reserve(rows.size());
  for (const Row& row : rows) {
    const auto& v = row.values;
    Eigen::Quaterniond q = geometry::QuaternionFromXyzw(v[4], v[5], v[6], v[7]);
    const double norm = q.norm();
    if (!(std::abs(norm - 1.0) < kQuaternionNormTolerance)) {
      throw Error(Str(path.string(), ":", row.line, ": non-unit quaternion, norm ", norm,
                      " (qx qy qz qw = ", v[4], " ", v[5], " ", v[6], " ", v[7], ")"));
    }
    q.normalize();
    StampedPose pose;
    pose.timestamp = v[0];
    pose.world_from_cam =
        geometry::MakePose(q.toRotationMatrix(), Eigen::Vector3d(v[1], v[2], v[3]));
    traj.push_back(pose);
  }
  return traj;
}

void WriteTumTrajectory(const std::filesystem::path& path, const Trajectory& traj) {
  std::string out;
  out.reserve(traj.size() * 200);
  for (const StampedPose& p : traj) {
    const Eigen::Quaterniond q =
        geometry::CanonicalQuaternion(Eigen::Quaterniond(p.world_from_cam.linear()).normalized());
    const Eigen::Vector3d t = p.world_from_cam.translation();
    const double values[8] = {p.timestamp, t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()};
    for (int i = 0; i < 8; ++i) {
      if (i) out += ' ';
      AppendNumber(out, values[i]);
    }
    out += '\n';
  }
  WriteFileAtomic(path, out);
}

Trajectory ReadKittiTrajectory(const std::filesystem::path& path) {
  const auto rows = ReadRows(path, 12, "r00 r01 r02 tx r10 r11 r12 ty r20 r21 r22 tz");
  Trajectory traj;
  traj.reserve(rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    const auto& v = rows[i].values;
    Eigen::Matrix3d R;
    R << v[0], v[1], v[2], v[4], v[5], v[6], v[8], v[9], v[10];
    StampedPose pose;
    pose.timestamp = static_cast<double>(i);
    pose.world_from_cam = geometry::MakePose(R, Eigen::Vector3d(v[3], v[7], v[11]));
    traj.push_back(pose);
  }
  return traj;
}

void WriteKittiTrajectory(const std::filesystem::path& path, const Trajectory& traj) {
  std::string out;
  out.reserve(traj.size() * 300);
  for (const StampedPose& p : traj) {
    const Eigen::Matrix<double, 3, 4> m = p.world_from_cam.matrix().topRows<3>();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) {
        if (r || c) out += ' ';
        AppendNumber(out, m(r, c));
      }
    }
    out += '\n';
  }
  WriteFileAtomic(path, out);
}

Trajectory ReadTrajectory(const std::filesystem::path& path, TrajectoryFormat format) {
  return format == TrajectoryFormat::kTum ? ReadTumTrajectory(path) : ReadKittiTrajectory(path);
}

void WriteTrajectory(const std::filesystem::path& path, const Trajectory& traj,
                     TrajectoryFormat format) {
  if (format == TrajectoryFormat::kTum) {
    WriteTumTrajectory(path, traj);
  } else {
    WriteKittiTrajectory(path, traj);
  }
}

TrajectoryFormat ParseTrajectoryFormat(const std::string& name) {
  if (name == "tum") return TrajectoryFormat::kTum;
  if (name == "kitti") return TrajectoryFormat::kKitti;
  throw UsageError(Str("unknown trajectory format '", name, "' (expected tum or kitti)"));
}

std::string TrajectoryFormatName(TrajectoryFormat format) {
  return format == TrajectoryFormat::kTum ? "tum" : "kitti";
}

}  // namespace bodyslam::io
