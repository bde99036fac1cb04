// The public endoscopic datasets read as they are on disk and converted to the sequence format
// (docs/architecture.md "The sequence format"): detection, dispatch and the `kind:DIR`
// sequence specs that `infer` and `eval` accept. Each dataset's conventions live in its own
// file (scared.cc, hamlyn.cc, endoslam.cc, c3vd.cc); docs/datasets.md summarises them.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "bodyslam/core/options.h"
#include "bodyslam/datasets/c3vd.h"
#include "bodyslam/datasets/convert_util.h"
#include "bodyslam/datasets/endoslam.h"
#include "bodyslam/datasets/hamlyn.h"
#include "bodyslam/datasets/scared.h"

namespace bodyslam::datasets {

enum class DatasetKind { kScared, kHamlyn, kEndoslam, kC3vd };

// "scared" | "hamlyn" | "endoslam" | "c3vd".
std::string DatasetKindName(DatasetKind kind);
// Case-insensitive; nullopt for anything else.
std::optional<DatasetKind> ParseDatasetKind(const std::string& name);

// The config of a conversion (`bodyslam convert --config/--set`): frame selection and one
// section per dataset.
struct ConvertOptions {
  int max_frames = -1;
  int stride = 1;
  ScaredOptions scared;
  HamlynOptions hamlyn;
  EndoslamOptions endoslam;
  C3vdOptions c3vd;
  void Visit(OptionVisitor& v);
  void Check() const;
};

// The dataset whose layout `dir` has, or nullopt. Checked in the order c3vd, scared, endoslam,
// hamlyn (their marker files do not overlap).
std::optional<DatasetKind> DetectDatasetKind(const std::filesystem::path& dir);

// Converts the dataset folder `in` (of layout `kind`) into the sequence folder `out` (created;
// frames an earlier conversion left there are replaced) and writes `out/source.yaml` (dataset,
// input, conventions applied, what is uncertain, the options). `out` must not be `in` or inside
// it. Throws ConfigError for bad options, Error naming the file (and frame) for bad data.
ConvertSummary ConvertDataset(DatasetKind kind, const std::filesystem::path& in,
                              const std::filesystem::path& out, const ConvertOptions& options);

// The sequence path for a `--sequence` argument:
//  - "scared:DIR", "hamlyn:DIR", "endoslam:DIR", "c3vd:DIR": DIR converted into a folder under
//    `scratch_dir` (named after the kind, DIR and a hash of its absolute path), which is returned;
//    a complete earlier conversion of the same DIR with the same options is reused.
//  - a folder that is neither a sequence (no rgb/ and no intrinsics.yaml) but whose layout
//    DetectDatasetKind recognises: converted the same way.
//  - anything else (a sequence folder, a video file, a missing path): returned unchanged.
std::filesystem::path ResolveSequenceSpec(const std::string& spec,
                                          const std::filesystem::path& scratch_dir,
                                          const ConvertOptions& options = {});

}  // namespace bodyslam::datasets
