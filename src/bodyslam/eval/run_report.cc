#include "bodyslam/eval/run_report.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <sstream>
#include <unordered_map>
#include <vector>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/eval/svg_plot.h"
#include "bodyslam/eval/trajectory_metrics.h"
#include "bodyslam/eval/viewer_assets.h"
#include "bodyslam/io/image_io.h"
#include "bodyslam/io/ply.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/io/trajectory.h"
#include "bodyslam/slam/map/mesh_distance.h"

namespace bodyslam::eval {
namespace {
namespace fs = std::filesystem;
using json = nlohmann::ordered_json;  // timing.json's stages in their order

std::string Base64(const uint8_t* data, size_t size) {
  static const char* kTable = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  for (size_t i = 0; i < size; i += 3) {
    const uint32_t b0 = data[i], b1 = i + 1 < size ? data[i + 1] : 0,
                   b2 = i + 2 < size ? data[i + 2] : 0;
    const uint32_t triple = (b0 << 16) | (b1 << 8) | b2;
    out += kTable[(triple >> 18) & 63];
    out += kTable[(triple >> 12) & 63];
    out += i + 1 < size ? kTable[(triple >> 6) & 63] : '=';
    out += i + 2 < size ? kTable[triple & 63] : '=';
  }
  return out;
}

template <typename T>
std::string Base64Of(const std::vector<T>& v) {
  return Base64(reinterpret_cast<const uint8_t*>(v.data()), v.size() * sizeof(T));
}

// An <img> holding `image` (8-bit BGR or gray) as an inline JPEG or PNG.
std::string InlineImage(const cv::Mat& image, const std::string& alt, const char* ext = ".jpg") {
  std::vector<uint8_t> bytes;
  cv::imencode(ext, image, bytes);
  return Str("<img alt=\"", XmlEscape(alt), "\" src=\"data:image/",
             std::strcmp(ext, ".png") == 0 ? "png" : "jpeg", ";base64,", Base64Of(bytes), "\">");
}

std::string Fixed(double v, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

std::string Section(const char* id, const char* title) {
  return Str("<section id=\"", id, "\"><h2>", title, "</h2>\n");
}

// Depth (CV_32FC1 metres, 0 = invalid) colour-mapped (turbo) over its 2nd..98th percentile;
// invalid pixels black. `lo`/`hi` receive the range.
cv::Mat ColorizeDepth(const cv::Mat& depth, double* lo, double* hi) {
  std::vector<float> v;
  for (int r = 0; r < depth.rows; ++r)
    for (int c = 0; c < depth.cols; ++c)
      if (depth.at<float>(r, c) > 0) v.push_back(depth.at<float>(r, c));
  *lo = *hi = 0;
  cv::Mat out(depth.size(), CV_8UC3, cv::Scalar(0, 0, 0));
  if (v.empty()) return out;
  std::sort(v.begin(), v.end());
  *lo = v[v.size() * 2 / 100];
  *hi = v[std::min(v.size() - 1, v.size() * 98 / 100)];
  const double span = std::max(1e-12, *hi - *lo);
  cv::Mat gray(depth.size(), CV_8UC1, cv::Scalar(0));
  for (int r = 0; r < depth.rows; ++r)
    for (int c = 0; c < depth.cols; ++c) {
      const float d = depth.at<float>(r, c);
      if (d > 0) gray.at<uint8_t>(r, c) = cv::saturate_cast<uint8_t>(255.0 * (d - *lo) / span);
    }
  cv::applyColorMap(gray, out, cv::COLORMAP_TURBO);
  for (int r = 0; r < depth.rows; ++r)
    for (int c = 0; c < depth.cols; ++c)
      if (!(depth.at<float>(r, c) > 0)) out.at<cv::Vec3b>(r, c) = cv::Vec3b(0, 0, 0);
  return out;
}

cv::Mat Thumbnail(const cv::Mat& image, int width) {
  if (image.cols <= width) return image;
  cv::Mat small;
  cv::resize(image, small, cv::Size(width, std::max(1, image.rows * width / image.cols)), 0, 0,
             cv::INTER_AREA);
  return small;
}

// Vertex clustering on a grid: vertices in one cell merge (mean position and colour), triangles
// that collapse are dropped. The cell grows until at most `max_triangles` remain.
io::Mesh SimplifyMesh(const io::Mesh& mesh, size_t max_triangles) {
  if (mesh.triangles.size() <= max_triangles || mesh.triangles.empty()) return mesh;
  double edge = 0;
  const size_t probe = std::min<size_t>(mesh.triangles.size(), 2000);
  for (size_t i = 0; i < probe; ++i) {
    const Eigen::Vector3i& t = mesh.triangles[i * (mesh.triangles.size() / probe)];
    edge += (mesh.vertices[t[0]] - mesh.vertices[t[1]]).norm();
  }
  edge /= static_cast<double>(probe);
  double cell = edge * std::sqrt(static_cast<double>(mesh.triangles.size()) /
                                 static_cast<double>(max_triangles));
  for (int attempt = 0; attempt < 8; ++attempt, cell *= 1.4) {
    std::unordered_map<int64_t, int> cell_index;
    std::vector<Eigen::Vector3d> sum;
    std::vector<Eigen::Vector3d> color_sum;
    std::vector<int> count, remap(mesh.vertices.size());
    for (size_t i = 0; i < mesh.vertices.size(); ++i) {
      const Eigen::Vector3f& p = mesh.vertices[i];
      const int64_t x = static_cast<int64_t>(std::floor(p.x() / cell)) & 0x1fffff;
      const int64_t y = static_cast<int64_t>(std::floor(p.y() / cell)) & 0x1fffff;
      const int64_t z = static_cast<int64_t>(std::floor(p.z() / cell)) & 0x1fffff;
      const int64_t key = (x << 42) | (y << 21) | z;
      auto [it, inserted] = cell_index.emplace(key, static_cast<int>(sum.size()));
      if (inserted) {
        sum.emplace_back(Eigen::Vector3d::Zero());
        color_sum.emplace_back(Eigen::Vector3d::Zero());
        count.push_back(0);
      }
      const int j = it->second;
      remap[i] = j;
      sum[j] += p.cast<double>();
      if (!mesh.colors.empty()) color_sum[j] += mesh.colors[i].cast<double>();
      ++count[j];
    }
    io::Mesh out;
    for (size_t j = 0; j < sum.size(); ++j) {
      out.vertices.push_back((sum[j] / count[j]).cast<float>());
      if (!mesh.colors.empty())
        out.colors.push_back((color_sum[j] / count[j]).array().round().cast<uint8_t>());
    }
    for (const Eigen::Vector3i& t : mesh.triangles) {
      const Eigen::Vector3i u(remap[t[0]], remap[t[1]], remap[t[2]]);
      if (u[0] != u[1] && u[1] != u[2] && u[0] != u[2]) out.triangles.push_back(u);
    }
    if (out.triangles.size() <= max_triangles) return out;
  }
  io::Mesh out = mesh;  // not reached for meshes of a sane size: keep every n-th triangle
  out.triangles.clear();
  const size_t step = (mesh.triangles.size() + max_triangles - 1) / max_triangles;
  for (size_t i = 0; i < mesh.triangles.size(); i += step)
    out.triangles.push_back(mesh.triangles[i]);
  return out;
}

// The viewer's data: positions (float32 xyz), colours (uint8 rgb), indices (uint32), the camera
// path (float32 xyz), base64, in a <script type="application/json">.
std::string ViewerData(const io::Mesh& mesh, const io::Trajectory& path, size_t max_points) {
  std::vector<float> positions, cams;
  std::vector<uint8_t> colors;
  std::vector<uint32_t> indices;
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    for (int a = 0; a < 3; ++a) positions.push_back(mesh.vertices[i][a]);
    for (int a = 0; a < 3; ++a)
      colors.push_back(mesh.colors.empty() ? uint8_t{200} : mesh.colors[i][a]);
  }
  for (const Eigen::Vector3i& t : mesh.triangles)
    for (int a = 0; a < 3; ++a) indices.push_back(static_cast<uint32_t>(t[a]));
  const size_t step =
      std::max<size_t>(1, (path.size() + max_points - 1) / std::max<size_t>(1, max_points));
  for (size_t i = 0; i < path.size(); i += step)
    for (int a = 0; a < 3; ++a)
      cams.push_back(static_cast<float>(path[i].world_from_cam.translation()[a]));
  json j;
  j["positions"] = Base64Of(positions);
  j["colors"] = Base64Of(colors);
  j["indices"] = Base64Of(indices);
  j["path"] = Base64Of(cams);
  return j.dump();
}

// The viewer's script: three.js scene with the mesh (vertex colours) and the path (a red line),
// orbit controls, and the drawn-pixel count written to the canvas after the first frame.
constexpr const char* kViewerScript = R"JS(
(function () {
  var canvas = document.getElementById('viewer-canvas');
  var status = document.getElementById('viewer-status');
  function decode(b64, Type) {
    var bin = atob(b64), bytes = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; ++i) bytes[i] = bin.charCodeAt(i);
    return new Type(bytes.buffer);
  }
  var renderer;
  try {
    renderer = new THREE.WebGLRenderer({canvas: canvas, antialias: true, preserveDrawingBuffer: true});
  } catch (e) {
    status.textContent = 'WebGL is not available in this browser: ' + e;
    canvas.setAttribute('data-drawn-pixels', '0');
    return;
  }
  var data = JSON.parse(document.getElementById('viewer-data').textContent);
  var scene = new THREE.Scene();
  scene.background = new THREE.Color(0xf4f4f4);
  var box = new THREE.Box3();
  var positions = decode(data.positions, Float32Array);
  var indices = decode(data.indices, Uint32Array);
  if (positions.length > 0 && indices.length > 0) {
    var geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(positions, 3));
    geometry.setAttribute('color', new THREE.BufferAttribute(decode(data.colors, Uint8Array), 3, true));
    geometry.setIndex(new THREE.BufferAttribute(indices, 1));
    geometry.computeVertexNormals();
    var material = new THREE.MeshLambertMaterial({vertexColors: true, side: THREE.DoubleSide});
    var mesh = new THREE.Mesh(geometry, material);
    scene.add(mesh);
    geometry.computeBoundingBox();
    box.union(geometry.boundingBox);
  }
  var path = decode(data.path, Float32Array);
  if (path.length >= 6) {
    var line = new THREE.BufferGeometry();
    line.setAttribute('position', new THREE.BufferAttribute(path, 3));
    var pathLine = new THREE.Line(line, new THREE.LineBasicMaterial({color: 0xd62728, depthTest: false}));
    pathLine.renderOrder = 1;  // drawn over the mesh: the path runs inside the lumen
    scene.add(pathLine);
    line.computeBoundingBox();
    box.union(line.boundingBox);
    var start = new THREE.Mesh(new THREE.SphereGeometry(1, 12, 8),
                               new THREE.MeshBasicMaterial({color: 0x2ca02c}));
    start.position.set(path[0], path[1], path[2]);
    scene.add(start);
    start.userData.isMarker = true;
  }
  scene.add(new THREE.AmbientLight(0xffffff, 0.8));
  var light = new THREE.DirectionalLight(0xffffff, 0.6);
  scene.add(light);
  var size = box.isEmpty() ? 1 : box.getSize(new THREE.Vector3()).length();
  var center = box.isEmpty() ? new THREE.Vector3() : box.getCenter(new THREE.Vector3());
  scene.children.forEach(function (c) {
    if (c.userData.isMarker) c.scale.setScalar(size * 0.01);
  });
  var camera = new THREE.PerspectiveCamera(50, canvas.clientWidth / canvas.clientHeight,
                                           size * 0.001, size * 100);
  // Camera frames look along +z with y down: view the path from the side, slightly above.
  camera.up.set(0, -1, 0);
  camera.position.set(center.x + size * 1.0, center.y - size * 0.35, center.z - size * 0.25);
  var controls = new THREE.OrbitControls(camera, canvas);
  controls.target.copy(center);
  controls.update();
  function render() {
    light.position.copy(camera.position);
    renderer.setSize(canvas.clientWidth, canvas.clientHeight, false);
    camera.aspect = canvas.clientWidth / canvas.clientHeight;
    camera.updateProjectionMatrix();
    renderer.render(scene, camera);
  }
  controls.addEventListener('change', render);
  window.addEventListener('resize', render);
  render();
  // What scripts/check_report.sh reads: pixels that differ from the background.
  var gl = renderer.getContext();
  var w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
  var pixels = new Uint8Array(w * h * 4);
  gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, pixels);
  var drawn = 0;
  for (var i = 0; i < pixels.length; i += 4) {
    if (Math.abs(pixels[i] - 244) + Math.abs(pixels[i + 1] - 244) + Math.abs(pixels[i + 2] - 244) > 24) ++drawn;
  }
  canvas.setAttribute('data-drawn-pixels', String(drawn));
  status.textContent = (indices.length / 3) + ' triangles, ' + (path.length / 3) +
                       ' camera positions; drag to orbit, wheel to zoom, right-drag to pan';
})();
)JS";

// Distances of mesh.ply's vertices to the sequence's ground-truth surface (SEQ/mesh.ply, in the
// ground truth's world frame), with the map placed two ways: by the ground-truth pose of the
// first frame (the map as the loop built it: its scale and drift included), and by the
// trajectory's Sim3 alignment (the map's shape once the trajectory's scale and drift are taken
// out). Empty when the sequence has no mesh.ply or ground truth.
std::string MeshAccuracySection(const io::Mesh& est, const io::Sequence& sequence,
                                const std::optional<geometry::Sim3>& est_to_gt) {
  const fs::path truth = sequence.path() / "mesh.ply";
  if (sequence.is_video() || !fs::exists(truth) || !sequence.has_groundtruth() || !est_to_gt)
    return {};
  const io::Mesh gt = io::ReadPly(truth);
  if (gt.triangles.empty() || est.vertices.empty()) return {};
  constexpr double kMax = 0.02;  // distances are capped here (20 mm)
  const slam::MeshDistance distance(gt, kMax);
  const size_t step = std::max<size_t>(1, est.vertices.size() / 200000);
  std::ostringstream h;
  h << "<h3>Accuracy against the ground-truth surface</h3><table><tr><th class=\"l\">map "
       "placed by</th><th>median (mm)</th><th>90th percentile (mm)</th><th>within 1 mm</th>"
       "<th>vertices</th><th>true surface within 1 mm of the map</th></tr>";
  const geometry::Pose3 gt_from_est = sequence.groundtruth().front().world_from_cam;
  for (int mode = 0; mode < 2; ++mode) {
    std::vector<Eigen::Vector3f> points;
    for (size_t i = 0; i < est.vertices.size(); i += step) {
      const Eigen::Vector3d p = est.vertices[i].cast<double>();
      points.push_back((mode == 0 ? gt_from_est * p : est_to_gt->Apply(p)).cast<float>());
    }
    std::vector<double> d = distance.Distances(points);
    // Completeness: the true surface's vertices that have a map triangle within 1 mm (gaps in
    // the map, and parts never mapped, count against it).
    io::Mesh placed = est;
    for (Eigen::Vector3f& v : placed.vertices) {
      const Eigen::Vector3d p = v.cast<double>();
      v = (mode == 0 ? gt_from_est * p : est_to_gt->Apply(p)).cast<float>();
    }
    const slam::MeshDistance to_map(placed, kMax);
    std::vector<Eigen::Vector3f> truth_points;
    const size_t truth_step = std::max<size_t>(1, gt.vertices.size() / 200000);
    for (size_t i = 0; i < gt.vertices.size(); i += truth_step)
      truth_points.push_back(gt.vertices[i]);
    const std::vector<double> back = to_map.Distances(truth_points);
    const double covered = static_cast<double>(std::count_if(back.begin(), back.end(),
                                                             [](double x) { return x <= 1e-3; })) /
                           static_cast<double>(std::max<size_t>(1, back.size()));
    std::sort(d.begin(), d.end());
    const double within =
        static_cast<double>(std::upper_bound(d.begin(), d.end(), 1e-3) - d.begin()) /
        static_cast<double>(d.size());
    h << "<tr><td class=\"l\">"
      << (mode == 0 ? "the first frame's true pose" : "the trajectory's Sim3 alignment")
      << "</td><td>" << Fixed(d[d.size() / 2] * 1e3, 3) << "</td><td>"
      << Fixed(d[d.size() * 9 / 10] * 1e3, 3) << "</td><td>" << Fixed(100 * within, 1)
      << " %</td><td>" << d.size() << "</td><td>" << Fixed(100 * covered, 1) << " %</td></tr>";
  }
  h << "</table><p class=\"note\">Distance of each mesh.ply vertex to the nearest triangle of "
    << XmlEscape(truth.string()) << " (capped at " << kMax * 1e3
    << " mm); the last column: the fraction of that surface's vertices with a map triangle "
       "within 1 mm (completeness: gaps and unmapped parts count against it; the true surface "
       "may extend beyond map.max_depth).</p>";
  return h.str();
}

}  // namespace

void WriteRunReport(const fs::path& out_dir, const io::Sequence& sequence,
                    const RunReportOptions& options) {
  const io::Trajectory est = io::ReadTumTrajectory(out_dir / "trajectory.txt");
  json timing;
  try {
    timing = json::parse(ReadFileToString(out_dir / "timing.json"));
  } catch (const json::exception& e) {
    throw Error(Str((out_dir / "timing.json").string(), ": ", e.what()));
  }

  std::ostringstream h;
  h << HtmlPageStart(options.title,
                     ".samples{display:flex;flex-wrap:wrap;gap:12px}.samples figure{margin:0}"
                     ".samples img{display:inline-block;max-width:200px;vertical-align:top;"
                     "margin-right:2px}figcaption{font-size:12px;color:#555}"
                     "#viewer-canvas{width:100%;height:560px;border:1px solid #ccc;display:block}");
  h << "<h1>" << XmlEscape(options.title) << "</h1>\n";

  // [summary]
  const json run = timing.value("run", json::object());
  h << Section("summary", "Run");
  h << "<table><tr><th class=\"l\">sequence</th><td class=\"l\">"
    << XmlEscape(sequence.path().string()) << " (" << sequence.intrinsics().width << "x"
    << sequence.intrinsics().height << ", fx " << sequence.intrinsics().fx << ")</td></tr>"
    << "<tr><th class=\"l\">frames</th><td class=\"l\">" << timing.value("frames", 0) << " in "
    << Fixed(timing.value("total_s", 0.0), 1) << " s (" << Fixed(timing.value("fps", 0.0), 2)
    << " fps)</td></tr>";
  if (timing.contains("depth_frames"))
    h << "<tr><th class=\"l\">depth computed</th><td class=\"l\">for "
      << timing.value("depth_frames", 0) << " of " << timing.value("frames", 0)
      << " frames (scale.every: the first frame of each measured pair, keyframes)</td></tr>";
  for (const char* key : {"pose", "depth", "translation", "source_commit"}) {
    if (run.contains(key))
      h << "<tr><th class=\"l\">" << key << "</th><td class=\"l\">"
        << XmlEscape(run[key].get<std::string>()) << "</td></tr>";
  }
  if (timing.contains("scene_lengths") &&
      timing["scene_lengths"].value("mode", std::string()) == "first_depth") {
    const json& s = timing["scene_lengths"];
    h << "<tr><th class=\"l\">scene lengths</th><td class=\"l\">from the first depth map: median "
      << Fixed(s.value("first_depth_median_m", 0.0), 4) << " m, 99th percentile "
      << Fixed(s.value("first_depth_p99_m", 0.0), 4) << " m; voxel "
      << Fixed(s.value("voxel_size_m", 0.0), 5) << " m, max depth "
      << Fixed(s.value("max_depth_m", 0.0), 3) << " m</td></tr>";
  }
  if (timing.contains("memory"))
    h << "<tr><th class=\"l\">keyframes, loop edges</th><td class=\"l\">"
      << timing["memory"].value("keyframes", 0) << ", " << timing["memory"].value("loop_edges", 0)
      << "</td></tr>";
  h << "</table>\n<p class=\"note\">Files beside this page: trajectory.txt (TUM, "
       "world_from_cam; world = the first camera), depth/, mesh.ply, cloud.ply, preview.png, "
       "timing.json, config.yaml (the options used), log.txt.</p></section>\n";

  // [accuracy] and [trajectory]
  std::vector<LineSeries> top, side;
  h << Section("accuracy", "Accuracy against the ground truth");
  bool aligned = false;
  std::optional<geometry::Sim3> est_to_gt;  // the trajectory's Sim3 alignment, for the mesh
  if (sequence.has_groundtruth() && est.size() >= 3) {
    h << "<table><tr><th class=\"l\">alignment</th><th>ATE RMSE (mm)</th><th>ATE (% of "
         "path)</th><th>RTE RMSE (mm)</th><th>RRE RMSE (deg)</th><th>scale</th><th>poses</th></tr>";
    double path_m = 0;
    const io::Trajectory& gt = sequence.groundtruth();
    for (size_t i = 1; i < gt.size(); ++i)
      path_m +=
          (gt[i].world_from_cam.translation() - gt[i - 1].world_from_cam.translation()).norm();
    for (const Alignment alignment : {Alignment::kSim3, Alignment::kSe3}) {
      const char* align = NameOf(alignment, kAlignmentNames);
      TrajectoryEvalOptions o;
      o.align = alignment;
      try {
        const TrajectoryEvalResult r = EvaluateTrajectory(gt, est, o);
        h << "<tr><td class=\"l\">" << align << "</td><td>" << Fixed(r.ate_stats.rmse * 1e3, 2)
          << "</td><td>" << Fixed(100.0 * r.ate_stats.rmse / std::max(1e-12, path_m), 2)
          << "</td><td>" << Fixed(r.rte_stats.rmse * 1e3, 3) << "</td><td>"
          << Fixed(r.rre_stats.rmse, 3) << "</td><td>" << Fixed(r.scale, 4) << "</td><td>"
          << r.pairs << "</td></tr>";
        if (!aligned) {
          aligned = true;
          est_to_gt = r.alignment;
          LineSeries g{"ground truth", {}, {}, true, 0},
              e{"estimate (Sim3-aligned)", {}, {}, false, 1};
          LineSeries gs = g, es = e;
          for (size_t i = 0; i < r.ref.size(); ++i) {
            const Eigen::Vector3d a = r.ref[i].world_from_cam.translation() * 1e3;
            const Eigen::Vector3d b = r.est_aligned[i].world_from_cam.translation() * 1e3;
            g.x.push_back(a.x()), g.y.push_back(a.z()), e.x.push_back(b.x()), e.y.push_back(b.z());
            gs.x.push_back(a.z()), gs.y.push_back(a.y()), es.x.push_back(b.z()),
                es.y.push_back(b.y());
          }
          top = {g, e};
          side = {gs, es};
        }
      } catch (const Error& e) {
        h << "<tr><td class=\"l\">" << align << "</td><td colspan=\"6\" class=\"l\">"
          << XmlEscape(e.what()) << "</td></tr>";
      }
    }
    h << "</table>\n<p class=\"note\">evo's definitions (bodyslam eval traj): APE translation "
         "(ATE), RPE over consecutive frames (RTE, RRE); path length "
      << Fixed(path_m, 3) << " m of ground truth.</p>";
  } else {
    h << "<p>The sequence has no ground truth (groundtruth.txt), so no errors are computed. For "
         "a sequence with one: bodyslam eval traj --gt GT --est "
      << XmlEscape((out_dir / "trajectory.txt").string()) << " --align sim3.</p>";
  }
  h << "</section>\n";
  if (!aligned) {
    LineSeries e{"estimate", {}, {}, false, 1}, es = e;
    for (const io::StampedPose& p : est) {
      const Eigen::Vector3d b = p.world_from_cam.translation() * 1e3;
      e.x.push_back(b.x()), e.y.push_back(b.z()), es.x.push_back(b.z()), es.y.push_back(b.y());
    }
    top = {e};
    side = {es};
  }
  h << Section("trajectory", "Camera path") << "<div class=\"plots\">"
    << LinePlotSvg("Top view (x-z)", "x (mm)", "z (mm)", top, true, 520, 420)
    << LinePlotSvg("Side view (z-y)", "z (mm)", "y (mm)", side, true, 520, 420)
    << "</div></section>\n";

  // [depth]
  h << Section("depth", "Depth samples");
  std::vector<fs::path> depth_files;
  if (fs::is_directory(out_dir / "depth"))
    for (const auto& entry : fs::directory_iterator(out_dir / "depth"))
      if (entry.path().extension() == ".png") depth_files.push_back(entry.path());
  std::sort(depth_files.begin(), depth_files.end());
  if (depth_files.empty() || !fs::exists(out_dir / "intrinsics.yaml")) {
    h << "<p>No depth maps were written (output.write_depth: false, or pose-only mode).</p>";
  } else {
    const double unit = io::ReadIntrinsics(out_dir / "intrinsics.yaml").depth_unit_m;
    const size_t n =
        std::min<size_t>(depth_files.size(), static_cast<size_t>(options.depth_samples));
    h << "<p class=\"note\">" << depth_files.size()
      << " depth maps in depth/ (16-bit PNG, metres = value x " << unit
      << "); colour: turbo over each map's 2nd to 98th percentile, black = no depth.</p>"
      << "<div class=\"samples\">";
    for (size_t s = 0; s < n; ++s) {
      const fs::path& file = depth_files[n == 1 ? 0 : s * (depth_files.size() - 1) / (n - 1)];
      const size_t frame = static_cast<size_t>(std::stoul(file.stem().string()));
      const cv::Mat depth = io::ReadDepthPng(file, unit);
      double lo = 0, hi = 0;
      const cv::Mat colored = ColorizeDepth(depth, &lo, &hi);
      h << "<figure>";
      if (frame < sequence.size()) {
        try {
          h << InlineImage(Thumbnail(sequence.Rgb(frame), 200), sequence.FrameName(frame));
        } catch (const std::exception&) {
          h << "<p class=\"note\">(frame not readable)</p>";
        }
      }
      h << InlineImage(Thumbnail(colored, 200), file.filename().string(), ".png")
        << "<figcaption>frame " << frame << ": " << Fixed(lo, 4) << " - " << Fixed(hi, 4)
        << " m</figcaption></figure>";
    }
    h << "</div>";
  }
  h << "</section>\n";

  // mesh.ply, read once for [mesh] and [viewer].
  io::Mesh mesh;
  if (fs::exists(out_dir / "mesh.ply")) mesh = io::ReadPly(out_dir / "mesh.ply");

  // [mesh]
  h << Section("mesh", "Mesh");
  if (fs::exists(out_dir / "preview.png")) {
    const cv::Mat preview = cv::imread((out_dir / "preview.png").string(), cv::IMREAD_COLOR);
    h << (preview.empty() ? std::string("<p>preview.png could not be read.</p>")
                          : InlineImage(preview, "preview.png", ".png"));
  } else {
    h << "<p>No preview.png (map.enabled: false or map.preview_width: 0).</p>";
  }
  if (!mesh.vertices.empty()) h << MeshAccuracySection(mesh, sequence, est_to_gt);
  h << "</section>\n";

  // [viewer]
  std::string mesh_note;
  if (fs::exists(out_dir / "mesh.ply")) {
    const size_t full = mesh.triangles.size();
    mesh = SimplifyMesh(mesh, options.max_viewer_triangles);
    if (mesh.triangles.size() != full)
      mesh_note = Str("mesh.ply has ", full, " triangles; the viewer shows a simplified mesh of ",
                      mesh.triangles.size(), " (vertex clustering).");
  } else {
    mesh_note = "No mesh.ply (map.enabled: false): the viewer shows the camera path only.";
  }
  h << Section("viewer", "3D view: mesh and camera path")
    << "<p class=\"note\">Red: the camera path, drawn over the mesh (green dot: the first frame). "
    << mesh_note << " <span id=\"viewer-status\">loading...</span></p>"
    << "<canvas id=\"viewer-canvas\" data-drawn-pixels=\"\"></canvas>\n"
    << "<script type=\"application/json\" id=\"viewer-data\">"
    << ViewerData(mesh, est, options.max_path_points) << "</script>\n"
    << "<script>" << ThreeJsSource() << "</script>\n<script>" << OrbitControlsSource()
    << "</script>\n<script>" << kViewerScript << "</script>\n</section>\n";

  // [timing]
  h << Section("timing", "Time per stage")
    << "<table><tr><th class=\"l\">stage</th><th>ms per frame</th><th>total "
       "(s)</th><th>share</th></tr>";
  const double total_s = std::max(1e-12, timing.value("total_s", 0.0));
  if (timing.contains("stages")) {
    for (const auto& [stage, t] : timing["stages"].items()) {
      const double s = t.value("total_s", 0.0);
      h << "<tr><td class=\"l\">" << XmlEscape(stage) << "</td><td>"
        << Fixed(t.value("ms_per_frame", 0.0), 2) << "</td><td>" << Fixed(s, 2)
        << "</td><td class=\"l\"><span style=\"display:inline-block;background:#4c72b0;height:10px;"
        << "width:" << std::lround(200.0 * s / total_s) << "px\"></span> "
        << Fixed(100.0 * s / total_s, 1) << " %</td></tr>";
    }
  }
  h << "</table><p class=\"note\">Wall time " << Fixed(total_s, 2)
    << " s; timing.json has the same figures.</p></section>\n";
  h << "<p class=\"note\">Written by bodyslam infer; three.js r147 (MIT licence, "
       "eval/viewer/LICENSE) is embedded for the 3D view.</p>\n</body></html>\n";
  WriteFileAtomic(out_dir / "report.html", h.str());
}

}  // namespace bodyslam::eval
