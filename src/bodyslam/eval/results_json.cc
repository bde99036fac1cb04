#include "bodyslam/eval/results_json.h"

#include <nlohmann/json.hpp>

namespace bodyslam::eval {
namespace {

using nlohmann::json;

json StatsJson(const ErrorStats& s) {
  return json{{"rmse", s.rmse}, {"mean", s.mean}, {"median", s.median},
              {"std", s.std},   {"min", s.min},   {"max", s.max},
              {"n", s.n}};
}

json DepthJson(const DepthErrors& e) {
  return json{
      {"abs_rel", e.abs_rel}, {"sq_rel", e.sq_rel}, {"rmse", e.rmse}, {"rmse_log", e.rmse_log},
      {"a1", e.a1},           {"a2", e.a2},         {"a3", e.a3}};
}

}  // namespace

std::string TrajectoryResultJson(const TrajectoryEvalResult& r,
                                 const TrajectoryJsonOptions& options) {
  json j;
  j["scale"] = r.scale;
  j["pairs"] = r.pairs;
  j["ate"] = StatsJson(r.ate_stats);
  j["rte"] = StatsJson(r.rte_stats);
  j["rre_deg"] = StatsJson(r.rre_stats);
  j["ape_rot_deg"] = StatsJson(r.ape_rot_stats);
  j["protocol"] = NameOf(r.protocol, kProtocolNames);
  j["align"] = NameOf(r.align, kAlignmentNames);
  j["delta"] = options.delta;
  j["delta_unit"] = NameOf(options.delta_unit, kDeltaUnitNames);
  json rot = json::array();
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) rot.push_back(r.alignment.rotation(a, b));
  }
  j["alignment"] = {
      {"scale", r.alignment.scale},
      {"rotation", rot},
      {"translation",
       {r.alignment.translation.x(), r.alignment.translation.y(), r.alignment.translation.z()}}};
  if (options.per_sample) {
    json t = json::array(), gt = json::array(), est = json::array();
    for (size_t k = 0; k < r.ref.size(); ++k) {
      t.push_back(r.ref[k].timestamp);
      const auto g = r.ref[k].world_from_cam.translation();
      const auto e = r.est_aligned[k].world_from_cam.translation();
      gt.push_back({g.x(), g.y(), g.z()});
      est.push_back({e.x(), e.y(), e.z()});
    }
    json pairs = json::array();
    for (const auto& [a, b] : r.rpe_pairs) pairs.push_back({a, b});
    j["errors"] = {{"timestamps", t},    {"ate", r.ate}, {"ape_rot_deg", r.ape_rot_deg},
                   {"rpe_pairs", pairs}, {"rte", r.rte}, {"rre_deg", r.rre_deg}};
    if (r.protocol == Protocol::kSnippet5) j["errors"]["snippet_scales"] = r.snippet_scales;
    j["trajectory"] = {{"timestamps", t}, {"gt_xyz", gt}, {"est_xyz", est}};
  }
  return j.dump(2) + "\n";
}

std::string DepthResultJson(const DepthEvalResult& r) {
  json j = DepthJson(r.mean);
  j["n_images"] = r.per_image.size();
  j["skipped"] = r.skipped;
  j["median_scale_ratio"] = r.mean.scale_ratio;
  json per = json::array();
  for (const auto& im : r.per_image) {
    json e = DepthJson(im.errors);
    e["name"] = im.name;
    e["valid_pixels"] = im.errors.valid_pixels;
    e["scale_ratio"] = im.errors.scale_ratio;
    per.push_back(e);
  }
  j["per_image"] = per;
  return j.dump(2) + "\n";
}

}  // namespace bodyslam::eval
