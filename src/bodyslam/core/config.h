// Loading Options from YAML files and `--set key.path=value` overrides, and writing them back.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "bodyslam/core/options.h"

namespace bodyslam {

// A parsed config document plus the overrides applied to it, remembering where every value came
// from so errors can say `file:line` or `--set key=value`. yaml-cpp stays out of this header.
class ConfigSource {
 public:
  ConfigSource();  // empty document: every option keeps its default
  ~ConfigSource();
  ConfigSource(ConfigSource&&) noexcept;
  ConfigSource& operator=(ConfigSource&&) noexcept;

  // Parses `path`; a missing file or a YAML syntax error throws UsageError with path:line.
  static ConfigSource FromFile(const std::filesystem::path& path);
  // Parses YAML text (tests, embedded defaults). `name` is used in messages.
  static ConfigSource FromString(const std::string& yaml, const std::string& name = "<string>");

  // Applies `a.b.c=value`; value is parsed as YAML (`[x, y]` is a list, strings need no quotes).
  // Intermediate maps are created; a malformed assignment throws UsageError.
  void ApplyOverride(const std::string& assignment);
  void ApplyOverrides(const std::vector<std::string>& assignments);

  // The config file, empty for FromString/empty sources.
  const std::filesystem::path& file() const;

  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

// Reads options from `source` through `visit` (strict: unknown keys and type errors throw).
void ReadOptions(const ConfigSource& source, const std::function<void(OptionVisitor&)>& visit);

// Runs `check` (an Options::Check()) and adds to a ConfigError where the bad value came from.
void CheckOptionsFrom(const ConfigSource& source, const std::function<void()>& check);

// Defaults, then `source` (strict), then Check(). Throws ConfigError naming the key and its origin.
template <typename T>
T LoadOptions(const ConfigSource& source) {
  T options;
  ReadOptions(source, [&](OptionVisitor& v) { options.Visit(v); });
  CheckOptionsFrom(source, [&] { options.Check(); });
  return options;
}

// YAML text of `options`, every field with its doc as a comment (`with_docs`).
std::string OptionsToYaml(const std::function<void(OptionVisitor&)>& visit, bool with_docs);

template <typename T>
std::string ToYaml(T options, bool with_docs = true) {
  return OptionsToYaml([&](OptionVisitor& v) { options.Visit(v); }, with_docs);
}

// Writes the resolved config next to a command's outputs (`dir/config.yaml`), atomically.
template <typename T>
void WriteResolvedConfig(const std::filesystem::path& dir, T options);
void WriteResolvedConfigText(const std::filesystem::path& dir, const std::string& yaml);

template <typename T>
void WriteResolvedConfig(const std::filesystem::path& dir, T options) {
  WriteResolvedConfigText(dir, ToYaml(options, /*with_docs=*/true));
}

}  // namespace bodyslam
