// The config system on arbitrary text: the input is a YAML document, then (after a line holding
// only "---SET---") one `--set` assignment per line. The document is parsed, the overrides applied
// and the training config (every option kind: ints, doubles, strings, paths, lists, choices,
// sections, Check()) loaded and written back as YAML. Rejections must be bodyslam::Error
// (UsageError/ConfigError); the resolved YAML must parse again.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "bodyslam/core/config.h"
#include "bodyslam/core/error.h"
#include "bodyslam/training/train_options.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  bodyslam::fuzz::QuietLogs();
  const std::string input(reinterpret_cast<const char*>(data), size);
  const std::string marker = "\n---SET---\n";
  const size_t split = input.find(marker);
  const std::string yaml = input.substr(0, split);
  std::string sets = split == std::string::npos ? "" : input.substr(split + marker.size());
  try {
    bodyslam::ConfigSource source = bodyslam::ConfigSource::FromString(yaml, "fuzz.yaml");
    std::istringstream lines(sets);
    std::string line;
    while (std::getline(lines, line)) source.ApplyOverride(line);
    const auto config = bodyslam::LoadOptions<bodyslam::training::CycleVoTrainConfig>(source);
    // What the resolved config.yaml of a run would hold must read back to the same values.
    const std::string text = bodyslam::ToYaml(config);
    const auto again = bodyslam::LoadOptions<bodyslam::training::CycleVoTrainConfig>(
        bodyslam::ConfigSource::FromString(text, "resolved.yaml"));
    if (bodyslam::ToYaml(again) != text) __builtin_trap();
  } catch (const bodyslam::Error&) {
  }
  return 0;
}
