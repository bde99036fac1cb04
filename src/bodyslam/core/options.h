// Options structs and the one mechanism that reads, checks, documents and writes them.
//
// Every configurable part of the project has an Options struct in COLMAP style: fields with inline
// defaults, one `Visit` listing each field once with its key and a one-line doc, and a `Check()`
// that throws ConfigError naming the offending key. From that single listing the config system
// derives YAML loading (strict: unknown keys and type errors name the key path and file:line),
// `--set` overrides, path resolution, the resolved `config.yaml` and the documented example files.
//
//   struct LossOptions {
//     double lambda1 = 10.0;  // weight of the image-cycle loss
//     void Visit(bodyslam::OptionVisitor& v) {
//       v.Field("lambda1", lambda1, "Weight of the image-cycle L1 loss (paper eq. 1).");
//     }
//     void Check() const { CHECK_OPTION_GE(lambda1, 0); }
//   };
//
// Nested structs are visited with `v.Section("loss", loss)`; the parent's Check() should call
// `CheckSection("loss", loss)` so errors carry the full key path.
//
// A mode is an enum with one table of its names, read once and then switched on:
//
//   enum class Fusion { kUkf, kMeasurement };
//   inline constexpr EnumName<Fusion> kFusionNames[] = {{"ukf", Fusion::kUkf},
//                                                       {"measurement", Fusion::kMeasurement}};
//   v.Enum("fusion", fusion, kFusionNames, "Translation of each step.");
//
// The table gives the YAML names, the allowed list in the documented files and the error message;
// NameOf(fusion, kFusionNames) gives the name back for logs.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "bodyslam/core/error.h"

namespace bodyslam {

// One value of an enumerated option: the name the config uses and the value the code switches on.
template <typename E>
struct EnumName {
  const char* name;
  E value;
};

// The config name of `value` in `names` (every value of the enum is in its table).
template <typename E, std::size_t N>
const char* NameOf(E value, const EnumName<E> (&names)[N]) {
  for (const EnumName<E>& n : names)
    if (n.value == value) return n.name;
  return "?";
}

// The value that `name` names in `names`; a ConfigError naming `key` and the allowed names when
// none does (for names from elsewhere than a config file: command-line flags, tests).
template <typename E, std::size_t N>
E ValueOf(const std::string& name, const EnumName<E> (&names)[N], const char* key) {
  std::string allowed;
  for (const EnumName<E>& n : names) {
    if (name == n.name) return n.value;
    allowed += std::string(allowed.empty() ? "" : "|") + n.name;
  }
  throw ConfigError(key, Str("must be one of ", allowed, ", got '", name, "'"));
}

class OptionVisitor {
 public:
  virtual ~OptionVisitor() = default;

  virtual void Field(const char* key, bool& value, const char* doc) = 0;
  virtual void Field(const char* key, int& value, const char* doc) = 0;
  virtual void Field(const char* key, int64_t& value, const char* doc) = 0;
  virtual void Field(const char* key, float& value, const char* doc) = 0;
  virtual void Field(const char* key, double& value, const char* doc) = 0;
  virtual void Field(const char* key, std::string& value, const char* doc) = 0;
  // Paths: relative ones resolve against the config file's folder when they come from a file,
  // against the current directory when they come from the command line (`--set`).
  virtual void Field(const char* key, std::filesystem::path& value, const char* doc) = 0;
  virtual void Field(const char* key, std::vector<int>& value, const char* doc) = 0;
  virtual void Field(const char* key, std::vector<double>& value, const char* doc) = 0;
  virtual void Field(const char* key, std::vector<std::string>& value, const char* doc) = 0;
  virtual void Field(const char* key, std::vector<std::filesystem::path>& value,
                     const char* doc) = 0;
  // A string restricted to `allowed` (an enumeration such as `cpu|cuda`).
  virtual void Choice(const char* key, std::string& value, const std::vector<const char*>& allowed,
                      const char* doc) = 0;

  // An enum read and written by the names of its table (see the top of this file).
  template <typename E, std::size_t N>
  void Enum(const char* key, E& value, const EnumName<E> (&names)[N], const char* doc) {
    std::vector<const char*> allowed;
    for (const EnumName<E>& n : names) allowed.push_back(n.name);
    std::string name = NameOf(value, names);
    Choice(key, name, allowed, doc);
    for (const EnumName<E>& n : names)
      if (name == n.name) value = n.value;
  }

  // A key that is no longer read: a config that still sets it gets a ConfigError saying what
  // replaced it (`what_now`), instead of "unknown key". Nothing else sees it.
  virtual void Retired(const char* key, const char* what_now) {}

  // A nested struct with its own Visit(OptionVisitor&).
  template <typename T>
  void Section(const char* key, T& section, const char* doc = "") {
    BeginSection(key, doc);
    section.Visit(*this);
    EndSection();
  }

 protected:
  virtual void BeginSection(const char* key, const char* doc) = 0;
  virtual void EndSection() = 0;
};

// Calls section.Check() and prefixes any ConfigError's key with `key.`.
template <typename T>
void CheckSection(const char* key, const T& section) {
  try {
    section.Check();
  } catch (const ConfigError& e) {
    throw e.WithPrefix(key);
  }
}

}  // namespace bodyslam
