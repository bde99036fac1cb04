// The ZoeDepth reference fixtures (../shared/fixtures/zoe, or the folder in BODYSLAM_ZOE_FIXTURES),
// shared by the zoe model tests (tests/models/zoe) and the zoe depth backend tests (tests/depth).
// A fixture set is a subfolder with config.json (the model config and its checkpoint file),
// index.json (the recorded tensors' shapes) and raw float32 tensors (inputs/*.bin, ...).
// Header-only; torch test executables only.
#pragma once

#include <torch/torch.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <vector>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "support/test_support.h"

namespace bodyslam::testing {

inline nlohmann::json ReadJson(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(Str(path.string(), ": cannot open"));
  nlohmann::json j;
  in >> j;
  return j;
}

// A raw little-endian float32 C-contiguous tensor with the shape of its meta ({"shape": [...]}).
inline torch::Tensor ReadBin(const std::filesystem::path& path, const nlohmann::json& meta) {
  const auto shape = meta.at("shape").get<std::vector<int64_t>>();
  const std::string bytes = ReadFileToString(path);
  auto t = torch::empty(shape, torch::kFloat);
  if (static_cast<size_t>(t.numel()) * sizeof(float) != bytes.size())
    throw Error(Str(path.string(), ": ", bytes.size(), " bytes for shape ", t.sizes()));
  std::memcpy(t.data_ptr<float>(), bytes.data(), bytes.size());
  return t;
}

// BODYSLAM_ZOE_FIXTURES when set, else `shared`/fixtures/zoe.
inline std::filesystem::path ZoeFixtureRoot(const std::filesystem::path& shared) {
  if (const char* env = std::getenv("BODYSLAM_ZOE_FIXTURES"); env && *env)
    return std::filesystem::path(env);
  return shared / "fixtures/zoe";
}

// BODYSLAM_ZOE_FIXTURES when set, else ../shared/fixtures/zoe; nullopt when neither exists.
inline std::optional<std::filesystem::path> ZoeFixtureRoot() {
  if (const char* env = std::getenv("BODYSLAM_ZOE_FIXTURES"); env && *env)
    return std::filesystem::path(env);
  const auto shared = SharedDir();
  if (!shared) return std::nullopt;
  return ZoeFixtureRoot(*shared);
}

// The fixture sets under `root` (subfolders with a config.json), sorted; empty when `root` is
// not a folder.
inline std::vector<std::filesystem::path> ZoeFixtureSets(const std::filesystem::path& root) {
  std::vector<std::filesystem::path> sets;
  if (!std::filesystem::is_directory(root)) return sets;
  for (const auto& entry : std::filesystem::directory_iterator(root)) {
    if (entry.is_directory() && std::filesystem::exists(entry.path() / "config.json"))
      sets.push_back(entry.path());
  }
  std::sort(sets.begin(), sets.end());
  return sets;
}

// The set's official-format checkpoint (config.json's checkpoint.file, relative to the set).
inline std::filesystem::path ZoeFixtureCheckpoint(const std::filesystem::path& set) {
  return set / ReadJson(set / "config.json").at("checkpoint").at("file").get<std::string>();
}

}  // namespace bodyslam::testing
