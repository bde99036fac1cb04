// EndoSLAM. Sources:
//  [E1] K. B. Ozyoruk et al., "EndoSLAM dataset and an unsupervised monocular visual odometry and
//       depth estimation approach for endoscopic videos", Medical Image Analysis 71 (2021), and
//       github.com/CapsuleEndoscope/EndoSLAM README: cameras and frame rates (HighCam 20 fps
//       1280x720, LowCam 20 fps 640x480, UnityCam 30 fps 320x320), the Cameras/ tree.
//  [E2] Peer loaders of the released files: pose workbooks Poses/*.xlsx read with pandas /
//       openpyxl, columns ImageFrame, Pose_Index, trans_x, trans_y, trans_z, quot_x, quot_y,
//       quot_z, quot_w (scipy Rotation.from_quat: x, y, z, w), frames Frames/frame_%06d.jpg
//       named by ImageFrame; UnityCam: Frames/image_%04d.png, `Pixelwise
//       Depths/aov_image_%04d.png`, Poses/*.csv with header tX,tY,tZ,rX,rY,rZ,rW,time.
//  [E3] Unity's coordinate system: left-handed, +x right, +y up, +z forward; a Camera looks
//       along its local +z (docs.unity3d.com, "Camera" and "Transform").
//  [E4] The UnityCam recorder, github.com/CapsuleEndoscope/VirtualCapsuleEndoscopy
//       VR-Caps-Unity/Assets/Scripts/RecordMotion.cs (commit e4c88795): header
//       `tX,tY,tZ,rX,rY,rZ,rW,time(s)`; in every FixedUpdate one line with the recording object's
//       world `transform.position`, `transform.rotation` (x, y, z, w) and `Time.time` minus the
//       start time; the StreamWriter is never flushed or closed, so the last line can be cut off.
//       The pose is the object's local-to-world transform (camera-to-world when the script sits
//       on the camera). The movement scripts of the same project (PlayerController.cs) change
//       only `transform.position`, so a constant rotation is what such a recording stores.
// Neither the unit of the translations nor whether a pose is camera-to-world is stated upstream:
// both are options (EndoslamOptions), and each written sequence records them in source.yaml.
#include "bodyslam/datasets/endoslam.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <regex>
#include <sstream>

#include "bodyslam/core/error.h"
#include "bodyslam/core/log.h"
#include "bodyslam/datasets/xlsx.h"
#include "bodyslam/geometry/rotation.h"
#include "bodyslam/io/image_io.h"

namespace bodyslam::datasets {

namespace fs = std::filesystem;

namespace {

// A UnityCam rotation that stays bit-identical for this many rows while the camera moves is
// reported (the Stomach trajectory keeps one rotation for over a thousand rows).
constexpr size_t kConstantRotationRows = 100;

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n\"");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n\"");
  return s.substr(b, e - b + 1);
}

std::string CellName(size_t row, size_t col) {
  std::string letters;
  for (size_t c = col + 1; c > 0; c = (c - 1) / 26)
    letters.insert(letters.begin(), char('A' + (c - 1) % 26));
  return Str(letters, row + 1);
}

// Camera intrinsics: `endoslam.pinhole`, else a calibration text file with fx/fy/cx/cy
// (`fx: 957.4` or `fx = 957.4` lines) or 9 numbers of a 3x3 K.
struct Pinhole {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::string source;
};

Pinhole ReadPinholeFile(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(Str(path.string(), ": cannot open"));
  std::map<std::string, double> kv;
  std::string line;
  const std::regex key_value("\\s*([A-Za-z_]+)\\s*[:=]\\s*([-+0-9.eE]+)\\s*[,;]?\\s*");
  while (std::getline(in, line)) {
    std::smatch m;
    if (std::regex_match(line, m, key_value)) kv[Lower(m[1].str())] = std::stod(m[2].str());
  }
  Pinhole p;
  p.source = path.string();
  if (kv.count("fx") && kv.count("fy") && kv.count("cx") && kv.count("cy")) {
    p.fx = kv["fx"];
    p.fy = kv["fy"];
    p.cx = kv["cx"];
    p.cy = kv["cy"];
    return p;
  }
  const Eigen::Matrix3d K = ReadCameraMatrixText(path);
  p.fx = K(0, 0);
  p.fy = K(1, 1);
  p.cx = K(0, 2);
  p.cy = K(1, 2);
  return p;
}

Pinhole FindPinhole(const fs::path& dir, const EndoslamOptions& options) {
  if (!options.pinhole.empty()) {
    return {options.pinhole[0], options.pinhole[1], options.pinhole[2], options.pinhole[3],
            "endoslam.pinhole"};
  }
  if (!options.calibration.empty()) return ReadPinholeFile(options.calibration);
  // Cameras/<Cam>/Calibration/ sits two levels above a trajectory folder [E1].
  std::vector<fs::path> tried;
  fs::path up = dir;
  for (int level = 0; level < 4 && !up.empty(); ++level, up = up.parent_path()) {
    for (const char* name : {"cam.txt", "cam.txt.txt", "intrinsics.txt", "K.txt"}) {
      tried.push_back(up / "Calibration" / name);
      if (fs::is_regular_file(tried.back())) return ReadPinholeFile(tried.back());
    }
    if (!up.has_parent_path() || up.parent_path() == up) break;
  }
  std::string list;
  for (const auto& t : tried) list += "\n  " + t.string();
  throw Error(Str(dir.string(),
                  ": no camera calibration text file found (EndoSLAM ships MATLAB "
                  ".mat calibrations, which are not read); set endoslam.pinhole=[fx,fy,cx,cy] or "
                  "endoslam.calibration=FILE. Tried:",
                  list));
}

struct PoseRow {
  long frame = -1;  // ImageFrame, or -1 (pair by order)
  Eigen::Vector3d t;
  Eigen::Quaterniond q;  // as stored
  double time = -1;      // seconds, or -1
  std::string where;     // file:cell or file:line
};

Eigen::Quaterniond CheckedQuaternion(double x, double y, double z, double w,
                                     const std::string& where) {
  const Eigen::Quaterniond q = geometry::QuaternionFromXyzw(x, y, z, w);
  const double n = q.norm();
  if (!std::isfinite(n) || n < 1e-6) throw Error(Str(where, ": quaternion has zero norm"));
  if (std::abs(n - 1.0) > 1e-2) log::Warn(where, ": quaternion norm ", n, "; normalised");
  return q.normalized();
}

// The pose workbook [E2]: the header row is the first row naming trans_x; columns are found by
// name (quot_* as in the release, quat_* also accepted), so a leading unnamed index column or a
// different column order does not matter.
std::vector<PoseRow> ReadPoseWorkbook(const fs::path& path) {
  const XlsxSheet sheet = ReadXlsxFirstSheet(path);
  std::map<std::string, size_t> col;
  size_t header = sheet.rows.size();
  for (size_t r = 0; r < sheet.rows.size() && header == sheet.rows.size(); ++r) {
    for (size_t c = 0; c < sheet.rows[r].size(); ++c) {
      const XlsxCell& cell = sheet.rows[r][c];
      if (cell.type != XlsxCell::Type::kString) continue;
      std::string name = Lower(Trim(cell.text));
      if (name.rfind("quat_", 0) == 0) name = "quot_" + name.substr(5);
      col[name] = c;
      if (name == "trans_x") header = r;
    }
    if (header == sheet.rows.size()) col.clear();
  }
  if (header == sheet.rows.size()) {
    throw Error(Str(path.string(), ": no header row with trans_x (sheet '", sheet.name, "')"));
  }
  for (const char* need :
       {"trans_x", "trans_y", "trans_z", "quot_x", "quot_y", "quot_z", "quot_w"}) {
    if (!col.count(need)) {
      throw Error(Str(path.string(), ": header row ", header + 1, " has no column ", need));
    }
  }
  const bool has_frame = col.count("imageframe") > 0;
  std::vector<PoseRow> rows;
  for (size_t r = header + 1; r < sheet.rows.size(); ++r) {
    auto number = [&](const char* key, bool* present) {
      const size_t c = col.at(key);
      const XlsxCell& cell = sheet.At(r, c);
      if (cell.empty()) {
        *present = false;
        return 0.0;
      }
      if (cell.type != XlsxCell::Type::kNumber || !std::isfinite(cell.number)) {
        throw Error(Str(path.string(), ": cell ", CellName(r, c), " (", key, ") is not a number"));
      }
      return cell.number;
    };
    bool present = true;
    PoseRow row;
    row.where = Str(path.string(), ": row ", r + 1);
    const double tx = number("trans_x", &present);
    if (!present) {
      // A row without trans_x ends the table when the rest of it is empty too.
      bool any = false;
      for (const auto& cell : r < sheet.rows.size() ? sheet.rows[r] : std::vector<XlsxCell>{})
        any |= !cell.empty();
      if (!any) continue;
      throw Error(
          Str(path.string(), ": cell ", CellName(r, col.at("trans_x")), " (trans_x) is empty"));
    }
    bool ok = true;
    row.t = Eigen::Vector3d(tx, number("trans_y", &ok), number("trans_z", &ok));
    const double qx = number("quot_x", &ok), qy = number("quot_y", &ok);
    const double qz = number("quot_z", &ok), qw = number("quot_w", &ok);
    if (!ok) throw Error(Str(row.where, ": a pose cell is empty"));
    row.q = CheckedQuaternion(qx, qy, qz, qw, row.where);
    if (has_frame) {
      bool f = true;
      const double frame = number("imageframe", &f);
      if (!f || frame < 0 || frame != std::floor(frame)) {
        throw Error(Str(path.string(), ": cell ", CellName(r, col.at("imageframe")),
                        " (ImageFrame) is not a frame number"));
      }
      row.frame = static_cast<long>(frame);
    }
    rows.push_back(row);
  }
  if (rows.empty()) throw Error(Str(path.string(), ": no pose rows below the header"));
  return rows;
}

// UnityCam poses CSV [E2, E4]: header tX,tY,tZ,rX,rY,rZ,rW,time(s); columns found by name (a
// unit in parentheses, `time(s)`, is dropped from the name). Data row k (0-based, the header not
// counted) is the k-th FixedUpdate sample of the recorder [E4]. The recorder never flushes its
// last line [E4], so an incomplete last row is skipped with a warning; an incomplete row anywhere
// else is an error (skipping it would shift every later row).
struct UnityCsv {
  std::vector<PoseRow> rows;  // rows[k].frame = k
  std::string time_column;    // the header's name of the time column, or empty
  std::string skipped_last;   // the warning for a skipped incomplete last row, or empty
};

UnityCsv ReadUnityCsv(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(Str(path.string(), ": cannot open"));
  std::vector<std::pair<int, std::string>> lines;  // line number, text (non-empty lines)
  std::string line;
  for (int line_no = 1; std::getline(in, line); ++line_no) {
    if (!Trim(line).empty()) lines.push_back({line_no, line});
  }
  auto split = [](const std::string& s) {
    std::vector<std::string> f;
    std::stringstream ss(s);
    std::string x;
    while (std::getline(ss, x, ',')) f.push_back(Trim(x));
    return f;
  };
  if (lines.empty()) throw Error(Str(path.string(), ": empty file (expected a header line)"));
  UnityCsv csv;
  std::map<std::string, size_t> col;
  const auto header = split(lines[0].second);
  for (size_t i = 0; i < header.size(); ++i) {
    std::string name = Lower(header[i]);
    if (const auto paren = name.find('('); paren != std::string::npos)
      name = Trim(name.substr(0, paren));
    col[name] = i;
    if (name == "time") csv.time_column = header[i];
  }
  const int header_line = lines[0].first;
  for (const char* need : {"tx", "ty", "tz", "rx", "ry", "rz", "rw"}) {
    if (!col.count(need)) {
      throw Error(Str(path.string(), ":", header_line, ": header has no column ", need,
                      " (expected tX,tY,tZ,rX,rY,rZ,rW,time(s))"));
    }
  }
  const bool has_time = !csv.time_column.empty();
  size_t needed = 0;
  for (const auto& [name, i] : col) needed = std::max(needed, i + 1);
  for (size_t li = 1; li < lines.size(); ++li) {
    const auto [line_no, text] = lines[li];
    const std::string where = Str(path.string(), ":", line_no);
    const auto f = split(text);
    // Which required value is missing or not a number (empty = the row is complete).
    std::string problem;
    auto value = [&](const char* key) {
      const size_t i = col.at(key);
      if (i >= f.size()) {
        if (problem.empty()) problem = Str("no value for ", key);
        return 0.0;
      }
      char* end = nullptr;
      const double v = std::strtod(f[i].c_str(), &end);
      if (f[i].empty() || *end != '\0' || !std::isfinite(v)) {
        if (problem.empty()) problem = Str(key, " = '", f[i], "' is not a number");
        return 0.0;
      }
      return v;
    };
    PoseRow row;
    row.where = where;
    row.frame = static_cast<long>(csv.rows.size());
    row.t = Eigen::Vector3d(value("tx"), value("ty"), value("tz"));
    const double qx = value("rx"), qy = value("ry"), qz = value("rz"), qw = value("rw");
    if (has_time) row.time = value("time");
    if (!problem.empty()) {
      if (li + 1 == lines.size()) {
        csv.skipped_last =
            Str(where, ": incomplete last row (", f.size(), " of ", needed, " fields; ", problem,
                "), as the recorder leaves its last line unflushed; skipped, ", csv.rows.size(),
                " complete rows read");
        break;
      }
      throw Error(Str(where, ": ", problem, " (only the last row may be incomplete)"));
    }
    row.q = CheckedQuaternion(qx, qy, qz, qw, where);
    csv.rows.push_back(row);
  }
  if (csv.rows.empty()) throw Error(Str(path.string(), ": no complete pose rows"));
  return csv;
}

// The longest run of rows whose stored quaternion does not change at all while the position
// does: [first, last] row indices, or nullopt when no run is `min_rows` long.
std::optional<std::pair<size_t, size_t>> LongestConstantRotation(const std::vector<PoseRow>& rows,
                                                                 size_t min_rows) {
  std::optional<std::pair<size_t, size_t>> best;
  size_t begin = 0;
  for (size_t i = 1; i <= rows.size(); ++i) {
    const bool same = i < rows.size() && rows[i].q.coeffs() == rows[begin].q.coeffs();
    if (same) continue;
    const size_t n = i - begin;
    const bool moved = n > 1 && (rows[i - 1].t - rows[begin].t).norm() > 0;
    if (n >= min_rows && moved && (!best || n > best->second - best->first + 1))
      best = std::make_pair(begin, i - 1);
    begin = i;
  }
  return best;
}

fs::path SinglePoseFile(const fs::path& poses_dir, const std::string& ext) {
  std::vector<fs::path> found;
  for (const auto& e : fs::directory_iterator(poses_dir)) {
    if (e.is_regular_file() && Lower(e.path().extension().string()) == ext &&
        e.path().filename().string().rfind("~$", 0) != 0) {  // skip Excel lock files
      found.push_back(e.path());
    }
  }
  std::sort(found.begin(), found.end());
  if (found.size() > 1) {
    std::string list;
    for (const auto& f : found) list += " " + f.filename().string();
    throw Error(Str(poses_dir.string(), ": several ", ext, " pose files:", list));
  }
  return found.empty() ? fs::path() : found[0];
}

}  // namespace

geometry::Pose3 UnityToOpenCv(const Eigen::Vector3d& t, const Eigen::Quaterniond& q) {
  const Eigen::Matrix3d S = Eigen::Vector3d(1, 1, -1).asDiagonal();  // Unity world -> right-handed
  const Eigen::Matrix3d F = Eigen::Vector3d(1, -1, 1).asDiagonal();  // OpenCV cam -> Unity cam
  return geometry::MakePose(S * q.normalized().toRotationMatrix() * F, S * t);
}

void EndoslamOptions::Visit(OptionVisitor& v) {
  v.Field("position_unit_m", position_unit_m,
          "Metres per unit of the pose translations (trans_x.. / tX..).\n"
          "Not stated upstream; 1 = metres, the likeliest reading.");
  v.Enum("pose_direction", pose_direction, kPoseDirectionNames,
         "What a pose row is (not stated upstream): the camera's pose in the world "
         "(cam_to_world) or its inverse.");
  v.Field("fps", fps,
          "Frame rate of the real cameras for timestamps (HighCam/LowCam: 20).\n"
          "UnityCam uses its CSV time.");
  v.Field("pinhole", pinhole, "[fx, fy, cx, cy] in pixels; overrides the calibration file.");
  v.Field("calibration", calibration,
          "Calibration text file (fx/fy/cx/cy lines or a 3x3 K); empty = Calibration/cam.txt "
          "(or cam.txt.txt, intrinsics.txt) up to three levels above the trajectory.");
  v.Enum("unity_pairing", unity_pairing, kUnityPairingNames,
         "UnityCam: which CSV row is a frame's pose: number = data row NNNN for "
         "image_NNNN (one row per rendered frame: the release's rows are 1/30 s apart), time = the "
         "row nearest time(row 0) + NNNN / unity_fps.");
  v.Field("unity_fps", unity_fps,
          "UnityCam frame rate (30, EndoSLAM's UnityCam rate); timestamps without a time column.");
  v.Field("unity_depth_scale", unity_depth_scale,
          "UnityCam depth = grey / grey_max * this (the unit is unknown: relative depth).");
  v.Field("depth_unit_m", depth_unit_m, "Metres per unit of the written depth PNGs.");
}

void EndoslamOptions::Check() const {
  CHECK_OPTION_GT(position_unit_m, 0);
  CHECK_OPTION_GT(fps, 0);
  CheckOption(pinhole.empty() || (pinhole.size() == 4 && pinhole[0] > 0 && pinhole[1] > 0),
              "pinhole", "must be empty or [fx, fy, cx, cy] with fx, fy > 0");
  CHECK_OPTION_GT(unity_fps, 0);
  CHECK_OPTION_GT(unity_depth_scale, 0);
  CHECK_OPTION_GT(depth_unit_m, 0);
}

bool LooksLikeEndoslam(const fs::path& dir) {
  return fs::is_directory(dir / "Frames") && fs::is_directory(dir / "Poses");
}

ConvertSummary ConvertEndoslam(const fs::path& dir, const fs::path& out,
                               const EndoslamOptions& options, const FrameSelection& selection) {
  if (!LooksLikeEndoslam(dir)) {
    throw Error(
        Str(dir.string(), ": not an EndoSLAM trajectory folder (needs Frames/ and Poses/)"));
  }
  ConvertSummary summary;
  summary.kind = "endoslam";
  summary.input = dir;
  summary.output = out;

  const fs::path xlsx = SinglePoseFile(dir / "Poses", ".xlsx");
  const fs::path csv = SinglePoseFile(dir / "Poses", ".csv");
  if (xlsx.empty() && csv.empty())
    throw Error(Str((dir / "Poses").string(), ": no .xlsx or .csv pose file"));
  const bool unity = xlsx.empty();
  UnityCsv unity_csv;
  if (unity) unity_csv = ReadUnityCsv(csv);
  const std::vector<PoseRow> rows = unity ? unity_csv.rows : ReadPoseWorkbook(xlsx);
  const fs::path pose_file = unity ? csv : xlsx;
  if (!unity_csv.skipped_last.empty()) summary.Warn(unity_csv.skipped_last);

  const auto frames = ListIndexedFiles(
      dir / "Frames", std::regex("\\D*(\\d+)\\.(jpg|jpeg|png)", std::regex::icase));
  if (frames.empty()) throw Error(Str((dir / "Frames").string(), ": no numbered frames"));
  std::map<long, fs::path> frame_by_index;
  for (const auto& f : frames) frame_by_index[f.index] = f.path;

  std::map<long, fs::path> depth_by_index;
  const fs::path depth_dir = dir / "Pixelwise Depths";
  if (unity && fs::is_directory(depth_dir)) {
    for (const auto& f :
         ListIndexedFiles(depth_dir, std::regex("\\D*(\\d+)\\.png", std::regex::icase))) {
      depth_by_index[f.index] = f.path;
    }
  }

  // Pair rows with frames. Workbooks: by ImageFrame [E2]. UnityCam: by the number in the frame's
  // file name (image_NNNN <-> data row NNNN) or by time (endoslam.unity_pairing); never by rank.
  struct Item {
    fs::path frame;
    const PoseRow* row;
    long index;
  };
  std::vector<Item> items;
  std::string pairing;
  const bool by_frame = !unity && !rows.empty() && rows[0].frame >= 0;
  if (by_frame) {
    // A row whose ImageFrame has no image is skipped (a peer reports a HighCam trajectory with
    // 1094 rows for 1092 frames); pairing is by ImageFrame, so nothing else shifts.
    std::vector<const PoseRow*> without_image;
    for (const auto& row : rows) {
      const auto it = frame_by_index.find(row.frame);
      if (it == frame_by_index.end()) {
        without_image.push_back(&row);
        continue;
      }
      items.push_back({it->second, &row, row.frame});
    }
    if (items.empty()) {
      throw Error(Str(pose_file.string(), ": no row's ImageFrame has an image in Frames/ (first: ",
                      rows.front().where, ", ImageFrame ", rows.front().frame, ")"));
    }
    if (!without_image.empty()) {
      summary.Warn(Str(pose_file.string(), ": ", without_image.size(),
                       " row(s) name a frame with no image in Frames/ and are skipped (first: ",
                       without_image.front()->where, ", ImageFrame ", without_image.front()->frame,
                       ")"));
    }
    pairing = "frames: the row's ImageFrame names Frames/<prefix><ImageFrame>.jpg";
  } else if (!unity) {
    if (rows.size() != frames.size()) {
      throw Error(Str(pose_file.string(), ": no ImageFrame column and ", rows.size(),
                      " pose rows for ", frames.size(),
                      " frames in Frames/: cannot tell which row is which frame"));
    }
    for (size_t i = 0; i < rows.size(); ++i)
      items.push_back({frames[i].path, &rows[i], frames[i].index});
    pairing = "frames: no ImageFrame column; as many rows as frames, row k <-> k-th frame";
  } else {
    const double frame_dt = 1.0 / options.unity_fps;
    const bool has_time = !unity_csv.time_column.empty();
    if (options.unity_pairing == UnityPairing::kTime && !has_time) {
      throw Error(
          Str(pose_file.string(), ": endoslam.unity_pairing=time but the CSV has no time column"));
    }
    if (options.unity_pairing == UnityPairing::kTime) {
      for (size_t k = 1; k < rows.size(); ++k) {
        if (rows[k].time < rows[k - 1].time) {
          throw Error(Str(rows[k].where, ": ", unity_csv.time_column, " ", rows[k].time,
                          " is earlier than the row before (", rows[k - 1].time,
                          "); pairing by time needs increasing times"));
        }
      }
    }
    if (options.unity_pairing == UnityPairing::kNumber && has_time && rows.size() > 2) {
      // Row number = frame number only when the recorder wrote one row per frame.
      std::vector<double> dt;
      for (size_t k = 1; k < rows.size(); ++k) dt.push_back(rows[k].time - rows[k - 1].time);
      std::nth_element(dt.begin(), dt.begin() + dt.size() / 2, dt.end());
      const double median_dt = dt[dt.size() / 2];
      if (std::abs(median_dt - frame_dt) > 0.1 * frame_dt) {
        throw Error(Str(pose_file.string(), ": rows are ", median_dt, " s apart (",
                        unity_csv.time_column, ") but frames ", frame_dt,
                        " s (endoslam.unity_fps = ", options.unity_fps,
                        "): row number is not frame number; set endoslam.unity_pairing=time"));
      }
    }
    std::vector<IndexedFile> unpaired;
    for (const auto& f : frames) {
      const PoseRow* row = nullptr;
      if (options.unity_pairing == UnityPairing::kNumber) {
        if (f.index >= 0 && static_cast<size_t>(f.index) < rows.size()) row = &rows[f.index];
      } else {
        // Frame n was rendered at time(row 0) + n / unity_fps; the nearest row within half a
        // frame is its pose.
        const double t = rows.front().time + static_cast<double>(f.index) * frame_dt;
        const auto it = std::lower_bound(rows.begin(), rows.end(), t,
                                         [](const PoseRow& r, double v) { return r.time < v; });
        const PoseRow* best = it != rows.end() ? &*it : nullptr;
        if (it != rows.begin() && (!best || t - std::prev(it)->time < best->time - t))
          best = &*std::prev(it);
        if (best && std::abs(best->time - t) <= 0.5 * frame_dt) row = best;
      }
      if (row) {
        items.push_back({f.path, row, f.index});
      } else {
        unpaired.push_back(f);
      }
    }
    if (!unpaired.empty()) {
      // Frames past the last row (the recorder stopped first, or its last line was cut off)
      // are dropped with a warning; a frame without a row before one with a row is an error.
      if (!items.empty() && unpaired.front().index < items.back().index) {
        throw Error(Str(unpaired.front().path.string(), ": no pose row for frame ",
                        unpaired.front().index, " (pairing by ",
                        options.unity_pairing == UnityPairing::kNumber ? "row number" : "time",
                        ") although later frames have one"));
      }
      summary.Warn(Str(pose_file.string(), ": ", rows.size(), " complete pose rows; ",
                       unpaired.size(), " frame(s) from Frames/",
                       unpaired.front().path.filename().string(),
                       " on have no row and are not converted"));
    }
    if (items.empty()) throw Error(Str(pose_file.string(), ": no frame has a pose row"));
    pairing = options.unity_pairing == UnityPairing::kNumber
                  ? "frames: Frames/image_NNNN.png <-> data row NNNN of the CSV (row 0 = the first "
                    "line after the header), by the number in the file name"
                  : Str("frames: Frames/image_NNNN.png <-> the row whose ", unity_csv.time_column,
                        " is nearest time(row 0) + NNNN / ", options.unity_fps,
                        " s (within half a frame)");
    if (const auto run = LongestConstantRotation(rows, kConstantRotationRows)) {
      summary.Warn(Str(pose_file.string(), ": rows ", run->first, "..", run->second, " (",
                       run->second - run->first + 1,
                       " rows) keep exactly the same rotation while the position moves; the "
                       "recorded object only translated there (its rotation, not necessarily the "
                       "camera's, is stored; docs/datasets.md)"));
    }
  }

  const Pinhole pin = FindPinhole(dir, options);
  const cv::Mat first =
      io::ReadColorImage(items.front().frame, fs::relative(items.front().frame, dir).string());
  io::Intrinsics intr;
  intr.width = first.cols;
  intr.height = first.rows;
  intr.fx = pin.fx;
  intr.fy = pin.fy;
  intr.cx = pin.cx;
  intr.cy = pin.cy;
  intr.fps = unity ? options.unity_fps : options.fps;
  intr.depth_unit_m = options.depth_unit_m;
  const bool with_depth = unity && !depth_by_index.empty();

  io::SequenceWriter writer(out, intr);
  for (size_t i = 0; i < items.size() && !selection.Done(writer.size()); ++i) {
    if (!selection.Take(i, writer.size())) continue;
    const Item& item = items[i];
    const std::string name = fs::relative(item.frame, dir).string();
    const cv::Mat bgr = i == 0 ? first : io::ReadColorImage(item.frame, name);
    geometry::Pose3 pose;
    const Eigen::Vector3d t = item.row->t * options.position_unit_m;
    if (unity) {
      pose = UnityToOpenCv(t, item.row->q);
    } else {
      pose = geometry::MakePose(item.row->q.toRotationMatrix(), t);
    }
    if (options.pose_direction == PoseDirection::kWorldToCam) pose = geometry::InversePose(pose);
    cv::Mat depth;
    if (with_depth) {
      const auto it = depth_by_index.find(item.index);
      if (it == depth_by_index.end()) {
        throw Error(Str((depth_dir / Str("aov_", item.frame.filename().string())).string(),
                        ": no depth for ", name));
      }
      const std::string dname = fs::relative(it->second, dir).string();
      cv::Mat stored = cv::imread(it->second.string(), cv::IMREAD_UNCHANGED);
      if (stored.empty()) throw Error(Str(dname, ": cannot read the depth image"));
      if (stored.channels() > 1) cv::extractChannel(stored, stored, 0);  // grey stored as colour
      if (stored.size() != bgr.size()) throw Error(Str(dname, ": depth size differs from ", name));
      const double grey_max = stored.depth() == CV_16U  ? 65535.0
                              : stored.depth() == CV_8U ? 255.0
                                                        : 1.0;
      depth = ScaleDepth(stored, options.unity_depth_scale / grey_max, 0, grey_max);
    }
    const double timestamp =
        item.row->time >= 0 ? item.row->time : static_cast<double>(item.index) / intr.fps;
    writer.Add(bgr, depth, timestamp, pose);
    summary.has_depth = !depth.empty();
    summary.has_poses = true;
  }
  writer.Finish();
  summary.frames = writer.size();
  summary.intrinsics = intr;
  summary.conventions = {
      Str("poses: ", pose_file.filename().string(),
          unity ? " columns tX,tY,tZ (translation) and rX,rY,rZ,rW (quaternion x, y, z, w)"
                : " columns trans_x..z (translation) and quot_x, quot_y, quot_z, quot_w "
                  "(quaternion x, y, z, w), found by header name",
          "; translation x ", options.position_unit_m, " m per unit; rows read as ",
          NameOf(options.pose_direction, kPoseDirectionNames)),
      pairing,
      Str("intrinsics: fx, fy, cx, cy from ", pin.source, "; no distortion applied"),
      !unity ? Str("timestamps: ImageFrame / ", intr.fps, " fps")
      : unity_csv.time_column.empty()
          ? Str("timestamps: frame number / ", intr.fps, " fps (the CSV has no time column)")
          : Str("timestamps: the CSV's `", unity_csv.time_column, "` column (seconds)"),
  };
  if (unity) {
    summary.conventions.push_back(
        "UnityCam: left-handed Unity world (x right, y up, z forward) -> right-handed by flipping "
        "z; camera axes (Unity y up) -> OpenCV (y down): world_from_cam = [S R(q) F | S t], "
        "S = diag(1,1,-1), F = diag(1,-1,1)");
    if (with_depth) {
      summary.conventions.push_back(Str("depth: `Pixelwise Depths/` grey / grey_max x ",
                                        options.unity_depth_scale, " (relative), 0 = invalid"));
    }
  }
  summary.uncertain = {
      "the translation unit (metres assumed, endoslam.position_unit_m) and the pose direction "
      "(camera-to-world assumed, endoslam.pose_direction) are not stated by EndoSLAM",
      unity ? "UnityCam depth PNGs have no documented unit: the depth is relative (use median "
              "scaling when evaluating)"
            : "the camera axes of the recorded (robot/hand-eye) poses are not documented; they "
              "are used as stored",
  };
  return summary;
}

}  // namespace bodyslam::datasets
