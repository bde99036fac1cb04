#include "bodyslam/datasets/datasets.h"

#include <yaml-cpp/yaml.h>

#include <cctype>
#include <cstdint>
#include <iomanip>
#include <sstream>

#include "bodyslam/core/config.h"
#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/core/log.h"

namespace bodyslam::datasets {

namespace fs = std::filesystem;

std::string DatasetKindName(DatasetKind kind) {
  switch (kind) {
    case DatasetKind::kScared:
      return "scared";
    case DatasetKind::kHamlyn:
      return "hamlyn";
    case DatasetKind::kEndoslam:
      return "endoslam";
    case DatasetKind::kC3vd:
      return "c3vd";
  }
  return "?";
}

std::optional<DatasetKind> ParseDatasetKind(const std::string& name) {
  std::string n = name;
  for (char& c : n) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (n == "scared") return DatasetKind::kScared;
  if (n == "hamlyn") return DatasetKind::kHamlyn;
  if (n == "endoslam") return DatasetKind::kEndoslam;
  if (n == "c3vd") return DatasetKind::kC3vd;
  return std::nullopt;
}

void ConvertOptions::Visit(OptionVisitor& v) {
  v.Field("max_frames", max_frames, "Convert at most this many frames (-1 = all).");
  v.Field("stride", stride, "Convert every stride-th source frame.");
  v.Section("scared", scared, "SCARED keyframe folders (dataset_N/keyframe_M).");
  v.Section("hamlyn", hamlyn, "Rectified Hamlyn folders (rectifiedNN).");
  v.Section("endoslam", endoslam, "EndoSLAM trajectory folders (Frames/ + Poses/).");
  v.Section("c3vd", c3vd, "C3VD sequence folders (NNNN_color.png, NNNN_depth.tiff, pose.txt).");
}

void ConvertOptions::Check() const {
  CheckOption(max_frames == -1 || max_frames > 0, "max_frames", "must be -1 (all) or > 0");
  CHECK_OPTION_GE(stride, 1);
  CheckSection("scared", scared);
  CheckSection("hamlyn", hamlyn);
  CheckSection("endoslam", endoslam);
  CheckSection("c3vd", c3vd);
}

std::optional<DatasetKind> DetectDatasetKind(const fs::path& dir) {
  if (!fs::is_directory(dir)) return std::nullopt;
  if (LooksLikeC3vd(dir)) return DatasetKind::kC3vd;
  if (LooksLikeScared(dir)) return DatasetKind::kScared;
  if (LooksLikeEndoslam(dir)) return DatasetKind::kEndoslam;
  if (LooksLikeHamlyn(dir)) return DatasetKind::kHamlyn;
  return std::nullopt;
}

namespace {

bool Inside(const fs::path& child, const fs::path& parent) {
  const fs::path c = fs::weakly_canonical(child), p = fs::weakly_canonical(parent);
  auto ci = c.begin();
  for (auto pi = p.begin(); pi != p.end(); ++pi, ++ci) {
    if (pi->empty()) continue;  // trailing separator
    if (ci == c.end() || *ci != *pi) return false;
  }
  return true;
}

}  // namespace

ConvertSummary ConvertDataset(DatasetKind kind, const fs::path& in, const fs::path& out,
                              const ConvertOptions& options) {
  options.Check();
  if (!fs::is_directory(in)) throw Error(Str(in.string(), ": input folder not found"));
  if (Inside(out, in)) {
    throw UsageError(
        Str("convert: the output ", out.string(), " must not be inside the input ", in.string()));
  }
  const FrameSelection selection{options.max_frames, options.stride};
  ConvertSummary summary;
  switch (kind) {
    case DatasetKind::kScared:
      summary = ConvertScared(in, out, options.scared, selection);
      break;
    case DatasetKind::kHamlyn:
      summary = ConvertHamlyn(in, out, options.hamlyn, selection);
      break;
    case DatasetKind::kEndoslam:
      summary = ConvertEndoslam(in, out, options.endoslam, selection);
      break;
    case DatasetKind::kC3vd:
      summary = ConvertC3vd(in, out, options.c3vd, selection);
      break;
  }
  if (summary.frames == 0) {
    throw Error(Str(in.string(), ": no frame was converted (check max_frames, stride and the ",
                    DatasetKindName(kind), " layout)"));
  }
  summary.input = fs::weakly_canonical(in);
  WriteSourceRecord(summary, ToYaml(options, /*with_docs=*/false));
  return summary;
}

namespace {

// FNV-1a 64-bit of the text: a stable folder name for one input path.
std::string Hash(const std::string& text) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ull;
  }
  std::ostringstream s;
  s << std::hex << std::setw(16) << std::setfill('0') << h;
  return s.str().substr(0, 12);
}

std::string SafeName(const fs::path& dir) {
  fs::path p = dir;
  while (!p.empty() && p.filename().empty()) p = p.parent_path();
  std::string name = p.filename().string();
  for (char& c : name) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') c = '_';
  }
  return name.empty() ? "input" : name;
}

fs::path ConvertInto(DatasetKind kind, const fs::path& dir, const fs::path& scratch,
                     const ConvertOptions& options) {
  const fs::path abs = fs::weakly_canonical(dir);
  const std::string options_yaml = ToYaml(options, /*with_docs=*/false);
  const fs::path out = scratch / (DatasetKindName(kind) + "_" + SafeName(abs) + "_" +
                                  Hash(abs.string() + "\n" + options_yaml));
  // Reuse a finished conversion (intrinsics.yaml is written last) of the same input.
  if (fs::is_regular_file(out / "intrinsics.yaml") && fs::is_regular_file(out / "source.yaml")) {
    try {
      const YAML::Node source = YAML::LoadFile((out / "source.yaml").string());
      if (source["input"] && source["input"].as<std::string>() == abs.string() &&
          source["dataset"] && source["dataset"].as<std::string>() == DatasetKindName(kind)) {
        log::Info("sequence ", DatasetKindName(kind), ":", dir.string(),
                  ": reusing the conversion in ", out.string());
        return out;
      }
    } catch (const YAML::Exception&) {
      // An unreadable record: convert again.
    }
  }
  EnsureDirectory(scratch);
  log::Info("sequence ", DatasetKindName(kind), ":", dir.string(), ": converting into ",
            out.string());
  const ConvertSummary s = ConvertDataset(kind, dir, out, options);
  log::Info("converted ", s.frames, " frames (depth: ", s.has_depth ? "yes" : "no",
            ", poses: ", s.has_poses ? "yes" : "no", ")");
  return out;
}

}  // namespace

fs::path ResolveSequenceSpec(const std::string& spec, const fs::path& scratch_dir,
                             const ConvertOptions& options) {
  const auto colon = spec.find(':');
  if (colon != std::string::npos && colon > 0) {
    if (const auto kind = ParseDatasetKind(spec.substr(0, colon))) {
      const fs::path dir = spec.substr(colon + 1);
      if (dir.empty())
        throw UsageError(
            Str("--sequence ", spec, ": no folder after '", spec.substr(0, colon + 1), "'"));
      if (!fs::is_directory(dir))
        throw Error(Str(dir.string(), ": ", spec.substr(0, colon), " folder not found"));
      return ConvertInto(*kind, dir, scratch_dir, options);
    }
  }
  const fs::path path(spec);
  if (fs::is_directory(path) && !fs::is_directory(path / "rgb") &&
      !fs::is_regular_file(path / "intrinsics.yaml")) {
    if (const auto kind = DetectDatasetKind(path)) {
      log::Info(path.string(), ": not a sequence folder; its layout is ", DatasetKindName(*kind));
      return ConvertInto(*kind, path, scratch_dir, options);
    }
  }
  return path;
}

}  // namespace bodyslam::datasets
