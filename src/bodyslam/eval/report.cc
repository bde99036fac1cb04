#include "bodyslam/eval/report.h"

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/eval/error_stats.h"
#include "bodyslam/eval/svg_plot.h"
#include "bodyslam/eval/trajectory_metrics.h"
#include "bodyslam/io/trajectory.h"

namespace bodyslam::eval {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::vector<std::string> kTrajectoryMetrics = {"ate", "rte", "rre_deg", "ape_rot_deg"};
const std::vector<std::string> kDepthMetrics = {"abs_rel", "sq_rel", "rmse", "rmse_log",
                                                "a1",      "a2",     "a3"};

std::string MetricLabel(const std::string& key) {
  static const std::map<std::string, std::string> kLabels = {{"ate", "ATE (m)"},
                                                             {"rte", "RTE (m)"},
                                                             {"rre_deg", "RRE (deg)"},
                                                             {"ape_rot_deg", "APE rotation (deg)"},
                                                             {"abs_rel", "AbsRel"},
                                                             {"sq_rel", "SqRel"},
                                                             {"rmse", "depth RMSE (m)"},
                                                             {"rmse_log", "RMSE log"},
                                                             {"a1", "\xce\xb4 < 1.25"},
                                                             {"a2", "\xce\xb4 < 1.25\xc2\xb2"},
                                                             {"a3", "\xce\xb4 < 1.25\xc2\xb3"}};
  const auto it = kLabels.find(key);
  return it == kLabels.end() ? key : it->second;
}

std::string Fmt(double v, int digits = 6) {
  if (!std::isfinite(v)) return "&ndash;";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*g", digits, v);
  return buf;
}

std::string FmtP(double p, double alpha) {
  if (!std::isfinite(p)) return "&ndash;";
  char buf[64];
  if (p < 1e-4) {
    std::snprintf(buf, sizeof(buf), "%.2e", p);
  } else {
    std::snprintf(buf, sizeof(buf), "%.4f", p);
  }
  return p < alpha ? Str("<b>", buf, "</b>") : std::string(buf);
}

json NanToNull(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

void AddTrajectoryJson(const json& j, const std::string& name, SampleUnit samples,
                       MethodSamples* into) {
  const bool per_frame = samples == SampleUnit::kFrames && j.contains("errors");
  for (const auto& key : kTrajectoryMetrics) {
    if (per_frame && j["errors"].contains(key)) {
      for (const auto& v : j["errors"][key]) into->metrics[key].push_back(v.get<double>());
    } else if (j.contains(key) && j[key].is_object() && j[key].contains("rmse")) {
      into->metrics[key].push_back(j[key]["rmse"].get<double>());
    }
  }
  if (j.contains("trajectory")) {
    TrackSamples t;
    t.name = name;
    const json& tr = j["trajectory"];
    for (const auto& v : tr.at("timestamps")) t.timestamps.push_back(v.get<double>());
    for (const auto& p : tr.at("gt_xyz")) t.gt_xyz.emplace_back(p[0], p[1], p[2]);
    for (const auto& p : tr.at("est_xyz")) t.est_xyz.emplace_back(p[0], p[1], p[2]);
    if (j.contains("errors") && j["errors"].contains("ate") &&
        j.value("protocol", std::string("evo")) == "evo") {
      for (const auto& v : j["errors"]["ate"]) t.ate.push_back(v.get<double>());
    }
    into->tracks.push_back(std::move(t));
  }
}

void AddDepthJson(const json& j, SampleUnit samples, MethodSamples* into) {
  const bool per_image = samples == SampleUnit::kFrames && j.contains("per_image");
  for (const auto& key : kDepthMetrics) {
    if (per_image) {
      for (const auto& im : j["per_image"]) {
        if (im.contains(key) && im[key].is_number()) {
          into->metrics[key].push_back(im[key].get<double>());
        }
      }
    } else if (j.contains(key) && j[key].is_number()) {
      into->metrics[key].push_back(j[key].get<double>());
    }
  }
}

void AddJsonFile(const fs::path& path, const CompareInputOptions& options, MethodSamples* into) {
  json j;
  try {
    j = json::parse(ReadFileToString(path));
  } catch (const json::exception& e) {
    throw Error(Str(path.string(), ": not valid JSON (", e.what(), ")"));
  }
  const std::string name = path.parent_path().filename().string() + "/" + path.filename().string();
  try {
    if (j.contains("ate") && j["ate"].is_object()) {
      AddTrajectoryJson(j, name, options.samples, into);
    } else if (j.contains("abs_rel")) {
      AddDepthJson(j, options.samples, into);
    } else {
      throw Error("neither an `eval traj --json` nor an `eval depth --json` document");
    }
  } catch (const json::exception& e) {
    throw Error(Str(path.string(), ": unexpected layout (", e.what(), ")"));
  } catch (const Error& e) {
    throw Error(Str(path.string(), ": ", e.what()));
  }
}

std::string Plot3Views(const TrackSamples& t, const std::string& method, int color) {
  std::vector<double> gx, gy, gz, ex, ey, ez;
  for (const auto& p : t.gt_xyz) {
    gx.push_back(p.x());
    gy.push_back(-p.y());
    gz.push_back(p.z());
  }
  for (const auto& p : t.est_xyz) {
    ex.push_back(p.x());
    ey.push_back(-p.y());
    ez.push_back(p.z());
  }
  const std::string title = method + ": " + t.name;
  LineSeries g_top{"ground truth", gx, gz, true, 7}, e_top{method, ex, ez, false, color};
  LineSeries g_side{"ground truth", gz, gy, true, 7}, e_side{method, ez, ey, false, color};
  return LinePlotSvg(title + " (top)", "x (m)", "z (m)", {g_top, e_top}, true) +
         LinePlotSvg(title + " (side)", "z (m)", "\xe2\x88\x92y (m)", {g_side, e_side}, true);
}

}  // namespace

void AddCompareInput(const fs::path& input, const CompareInputOptions& options,
                     MethodSamples* into) {
  into->sources.push_back(input.string());
  if (fs::is_regular_file(input)) {
    AddJsonFile(input, options, into);
    return;
  }
  if (!fs::is_directory(input)) throw Error(Str(input.string(), ": no such file or folder"));
  if (fs::exists(input / "eval.json")) {
    AddJsonFile(input / "eval.json", options, into);
    return;
  }
  const fs::path est = input / "trajectory.txt";
  if (!fs::exists(est)) {
    throw Error(Str(input.string(), ": a run folder needs trajectory.txt (or eval.json)"));
  }
  fs::path gt;
  for (const char* name : {"groundtruth.txt", "gt.txt"}) {
    if (fs::exists(input / name)) gt = input / name;
  }
  if (gt.empty()) gt = options.gt;
  if (gt.empty()) {
    throw Error(Str(input.string(),
                    ": no ground truth (groundtruth.txt or gt.txt in the folder, "
                    "or --gt FILE)"));
  }
  TrajectoryEvalOptions o;
  o.align = options.align;
  o.max_diff = options.max_diff;
  const TrajectoryEvalResult r =
      EvaluateTrajectory(io::ReadTumTrajectory(gt), io::ReadTumTrajectory(est), o);
  const std::string name = input.filename().string();
  if (options.samples == SampleUnit::kFrames) {
    auto append = [&](const char* key, const std::vector<double>& v) {
      auto& dst = into->metrics[key];
      dst.insert(dst.end(), v.begin(), v.end());
    };
    append("ate", r.ate);
    append("rte", r.rte);
    append("rre_deg", r.rre_deg);
    append("ape_rot_deg", r.ape_rot_deg);
  } else {
    into->metrics["ate"].push_back(r.ate_stats.rmse);
    into->metrics["rte"].push_back(r.rte_stats.rmse);
    into->metrics["rre_deg"].push_back(r.rre_stats.rmse);
    into->metrics["ape_rot_deg"].push_back(r.ape_rot_stats.rmse);
  }
  TrackSamples t;
  t.name = name;
  for (size_t k = 0; k < r.ref.size(); ++k) {
    t.timestamps.push_back(r.ref[k].timestamp);
    t.gt_xyz.push_back(r.ref[k].world_from_cam.translation());
    t.est_xyz.push_back(r.est_aligned[k].world_from_cam.translation());
  }
  t.ate = r.ate;
  into->tracks.push_back(std::move(t));
}

ComparisonSummary Summarize(const std::vector<MethodSamples>& methods) {
  ComparisonSummary s;
  std::set<std::string> seen;
  std::vector<std::string> order = kTrajectoryMetrics;
  order.insert(order.end(), kDepthMetrics.begin(), kDepthMetrics.end());
  for (const auto& m : methods) {
    for (const auto& [key, values] : m.metrics) {
      if (std::find(order.begin(), order.end(), key) == order.end()) order.push_back(key);
    }
  }
  for (const auto& key : order) {
    bool any = false;
    for (const auto& m : methods) {
      const auto it = m.metrics.find(key);
      if (it == m.metrics.end() || it->second.empty()) continue;
      any = true;
      MetricSummary row;
      row.metric = key;
      row.method = m.label;
      row.n = it->second.size();
      row.median = Quantile(it->second, 0.5);
      row.q1 = Quantile(it->second, 0.25);
      row.q3 = Quantile(it->second, 0.75);
      row.mean = Mean(it->second);
      row.sd = std::sqrt(SampleVariance(it->second));
      s.rows.push_back(row);
    }
    if (!any) continue;
    s.metrics.push_back(key);
    for (size_t a = 0; a < methods.size(); ++a) {
      for (size_t b = a + 1; b < methods.size(); ++b) {
        const auto ia = methods[a].metrics.find(key), ib = methods[b].metrics.find(key);
        if (ia == methods[a].metrics.end() || ib == methods[b].metrics.end()) continue;
        s.tests[key].push_back(
            ComparePair(methods[a].label, ia->second, methods[b].label, ib->second));
      }
    }
  }
  return s;
}

ComparisonSummary WriteComparisonReport(const fs::path& out_dir,
                                        const std::vector<MethodSamples>& methods,
                                        const ReportOptions& options) {
  if (methods.empty()) throw Error("comparison report: no methods to compare");
  std::set<std::string> labels;
  for (const auto& m : methods) {
    if (!labels.insert(m.label).second) {
      throw Error(Str("comparison report: the label '", m.label, "' is used twice"));
    }
  }
  const ComparisonSummary summary = Summarize(methods);
  EnsureDirectory(out_dir);

  // summary.json
  json j;
  j["methods"] = json::array();
  // Each method's samples, the values its statistics were computed from (for an ablation with
  // --samples runs: one per entry of `sources`, in order), for a reader's own analysis.
  for (const auto& m : methods) {
    json samples = json::object();
    for (const auto& [metric, values] : m.metrics) samples[metric] = values;
    j["methods"].push_back({{"label", m.label}, {"sources", m.sources}, {"samples", samples}});
  }
  j["summary"] = json::array();
  for (const auto& r : summary.rows) {
    j["summary"].push_back({{"metric", r.metric},
                            {"method", r.method},
                            {"n", r.n},
                            {"median", r.median},
                            {"q1", r.q1},
                            {"q3", r.q3},
                            {"iqr", r.q3 - r.q1},
                            {"mean", r.mean},
                            {"sd", NanToNull(r.sd)}});
  }
  j["tests"] = json::object();
  for (const auto& [metric, tests] : summary.tests) {
    for (const auto& t : tests) {
      j["tests"][metric].push_back(
          {{"a", t.a},
           {"b", t.b},
           {"student",
            {{"t", NanToNull(t.student.t)},
             {"df", NanToNull(t.student.df)},
             {"p", NanToNull(t.student.p)}}},
           {"welch",
            {{"t", NanToNull(t.welch.t)},
             {"df", NanToNull(t.welch.df)},
             {"p", NanToNull(t.welch.p)}}},
           {"shapiro_a", {{"w", NanToNull(t.normal_a.w)}, {"p", NanToNull(t.normal_a.p)}}},
           {"shapiro_b", {{"w", NanToNull(t.normal_b.w)}, {"p", NanToNull(t.normal_b.p)}}},
           {"levene_mean", {{"w", NanToNull(t.levene_mean.w)}, {"p", NanToNull(t.levene_mean.p)}}},
           {"levene_median",
            {{"w", NanToNull(t.levene_median.w)}, {"p", NanToNull(t.levene_median.p)}}}});
    }
  }
  WriteFileAtomic(out_dir / "summary.json", j.dump(2) + "\n");

  // summary.md
  std::ostringstream md;
  md << "| metric | method | n | median | IQR (q1 - q3) | mean \xc2\xb1 SD "
        "|\n|---|---|---|---|---|---|\n";
  for (const auto& r : summary.rows) {
    md << "| " << r.metric << " | " << r.method << " | " << r.n << " | " << Fmt(r.median) << " | "
       << Fmt(r.q3 - r.q1) << " (" << Fmt(r.q1) << " - " << Fmt(r.q3) << ") | " << Fmt(r.mean)
       << " \xc2\xb1 " << Fmt(r.sd) << " |\n";
  }
  WriteFileAtomic(out_dir / "summary.md", md.str());

  // report.html
  std::ostringstream h;
  h << HtmlPageStart(options.title);
  h << "<h1>" << XmlEscape(options.title) << "</h1>\n<p class=\"note\">Methods: ";
  for (size_t i = 0; i < methods.size(); ++i) {
    h << (i ? ", " : "") << "<span style=\"color:" << SeriesColor(static_cast<int>(i))
      << "\">&#9632;</span> " << XmlEscape(methods[i].label) << " (" << methods[i].sources.size()
      << " input" << (methods[i].sources.size() == 1 ? "" : "s") << ")";
  }
  h << ". Trajectory metrics follow evo (APE translation = ATE; RPE for the chosen delta); "
    << "depth metrics monodepth2's compute_errors. Box plots: median, quartiles (linear "
    << "interpolation), whiskers at 1.5 IQR, circles = outliers, diamond = mean.</p>\n";

  auto box_section = [&](const std::vector<std::string>& keys, const char* heading) {
    std::ostringstream plots;
    int count = 0;
    for (const auto& key : keys) {
      if (std::find(summary.metrics.begin(), summary.metrics.end(), key) == summary.metrics.end()) {
        continue;
      }
      std::vector<BoxSeries> series;
      for (const auto& m : methods) {
        const auto it = m.metrics.find(key);
        series.push_back({m.label, it == m.metrics.end() ? std::vector<double>{} : it->second});
      }
      plots << BoxPlotSvg(MetricLabel(key), MetricLabel(key), series);
      ++count;
    }
    if (count > 0)
      h << "<h2>" << heading << "</h2>\n<div class=\"plots\">" << plots.str() << "</div>\n";
  };
  box_section(kTrajectoryMetrics, "Trajectory errors");
  box_section(kDepthMetrics, "Depth errors");
  std::vector<std::string> others;
  for (const auto& key : summary.metrics) {
    if (std::find(kTrajectoryMetrics.begin(), kTrajectoryMetrics.end(), key) ==
            kTrajectoryMetrics.end() &&
        std::find(kDepthMetrics.begin(), kDepthMetrics.end(), key) == kDepthMetrics.end()) {
      others.push_back(key);
    }
  }
  box_section(others, "Other metrics");

  // Trajectories and ATE over time.
  constexpr size_t kMaxTracksPerMethod = 4;
  std::ostringstream traj, over_time;
  std::vector<LineSeries> ate_lines;
  for (size_t i = 0; i < methods.size(); ++i) {
    const auto& tracks = methods[i].tracks;
    for (size_t k = 0; k < std::min(tracks.size(), kMaxTracksPerMethod); ++k) {
      traj << Plot3Views(tracks[k], methods[i].label, static_cast<int>(i));
      if (!tracks[k].ate.empty() && tracks[k].ate.size() == tracks[k].timestamps.size()) {
        LineSeries l;
        l.label = methods[i].label + ": " + tracks[k].name;
        l.color_index = static_cast<int>(i);
        l.dashed = k > 0;
        const double t0 = tracks[k].timestamps.front();
        for (double t : tracks[k].timestamps) l.x.push_back(t - t0);
        l.y = tracks[k].ate;
        ate_lines.push_back(std::move(l));
      }
    }
  }
  if (!traj.str().empty()) {
    h << "<h2>Trajectories (aligned estimate vs ground truth)</h2>\n<div class=\"plots\">"
      << traj.str() << "</div>\n";
  }
  if (!ate_lines.empty()) {
    h << "<h2>ATE over time</h2>\n<div class=\"plots\">"
      << LinePlotSvg("APE translation over time", "time since first pose (s)", "ATE (m)", ate_lines,
                     false, 900, 340)
      << "</div>\n";
  }
  // Summary table.
  h << "<h2>Summary</h2>\n<table><tr><th class=\"l\">metric</th><th class=\"l\">method</th>"
    << "<th>n</th><th>median</th><th>IQR</th><th>q1 &ndash; q3</th><th>mean &plusmn; "
       "SD</th></tr>\n";
  for (const auto& r : summary.rows) {
    h << "<tr><td class=\"l\">" << XmlEscape(MetricLabel(r.metric)) << "</td><td class=\"l\">"
      << XmlEscape(r.method) << "</td><td>" << r.n << "</td><td>" << Fmt(r.median) << "</td><td>"
      << Fmt(r.q3 - r.q1) << "</td><td>" << Fmt(r.q1) << " &ndash; " << Fmt(r.q3) << "</td><td>"
      << Fmt(r.mean) << " &plusmn; " << Fmt(r.sd) << "</td></tr>\n";
  }
  h << "</table>\n";

  // Pairwise tests.
  if (!summary.tests.empty()) {
    h << "<h2>Pairwise tests</h2>\n<p class=\"note\">Two-sided p-values; bold: p &lt; "
      << options.alpha << ". Student: pooled variance; Welch: Welch&ndash;Satterthwaite df; "
      << "Shapiro&ndash;Wilk: Royston's AS R94; Levene: mean-centred; Brown&ndash;Forsythe: "
      << "median-centred.</p>\n<table><tr><th class=\"l\">metric</th><th class=\"l\">A</th>"
      << "<th class=\"l\">B</th><th>Student t</th><th>p</th><th>Welch t</th><th>df</th>"
      << "<th>p</th><th>SW W (A)</th><th>p</th><th>SW W (B)</th><th>p</th><th>Levene W</th>"
      << "<th>p</th><th>B&ndash;F W</th><th>p</th></tr>\n";
    for (const auto& key : summary.metrics) {
      const auto it = summary.tests.find(key);
      if (it == summary.tests.end()) continue;
      for (const auto& t : it->second) {
        h << "<tr><td class=\"l\">" << XmlEscape(MetricLabel(key)) << "</td><td class=\"l\">"
          << XmlEscape(t.a) << "</td><td class=\"l\">" << XmlEscape(t.b) << "</td><td>"
          << Fmt(t.student.t, 4) << "</td><td>" << FmtP(t.student.p, options.alpha) << "</td><td>"
          << Fmt(t.welch.t, 4) << "</td><td>" << Fmt(t.welch.df, 4) << "</td><td>"
          << FmtP(t.welch.p, options.alpha) << "</td><td>" << Fmt(t.normal_a.w, 4) << "</td><td>"
          << FmtP(t.normal_a.p, options.alpha) << "</td><td>" << Fmt(t.normal_b.w, 4) << "</td><td>"
          << FmtP(t.normal_b.p, options.alpha) << "</td><td>" << Fmt(t.levene_mean.w, 4)
          << "</td><td>" << FmtP(t.levene_mean.p, options.alpha) << "</td><td>"
          << Fmt(t.levene_median.w, 4) << "</td><td>" << FmtP(t.levene_median.p, options.alpha)
          << "</td></tr>\n";
      }
    }
    h << "</table>\n";
  }

  h << "</body></html>\n";
  WriteFileAtomic(out_dir / "report.html", h.str());
  return summary;
}

}  // namespace bodyslam::eval
