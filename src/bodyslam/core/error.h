// Error types and the message conventions of the whole project.
//
// Every message names what it is about: a frame by its file (`rgb/000009.png`), a config value by
// its key path (`loss.lambda2`), a text file by `path:line`. Commands map the types to exit codes:
// UsageError -> 2 (usage and config errors), Error -> 1 (everything else).
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace bodyslam {

// Joins any streamable arguments into one string: Str("frame ", 3, " of ", path).
template <typename... Args>
std::string Str(const Args&... args) {
  std::ostringstream out;
  (out << ... << args);
  return out.str();
}

// A failure that is not the user's invocation: bad input data, I/O, numerical failure. Exit 1.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// A wrong invocation: unknown flag, bad config key or value. Exit 2.
class UsageError : public Error {
 public:
  explicit UsageError(const std::string& message) : Error(message) {}
};

// A config value that is missing, of the wrong type or out of range. `key` is the full dotted
// path (`train.batch_size`); `where` is `file:line` or `--set key=value` when known.
class ConfigError : public UsageError {
 public:
  ConfigError(std::string key, std::string problem, std::string where = "");
  const std::string& key() const { return key_; }
  const std::string& problem() const { return problem_; }
  const std::string& where() const { return where_; }
  // A copy with `prefix.` prepended to the key (used when a section's Check() fails).
  ConfigError WithPrefix(const std::string& prefix) const;
  ConfigError WithWhere(const std::string& where) const;

 private:
  std::string key_, problem_, where_;
};

// Throws ConfigError(key, message) when `condition` is false. For use in Options::Check().
inline void CheckOption(bool condition, const char* key, const std::string& message) {
  if (!condition) throw ConfigError(key, message);
}

}  // namespace bodyslam

// COLMAP-style checks for Options::Check(), for a field whose key is its own name: the key and
// the message come from the expression, so neither is written twice.
//   CHECK_OPTION_GE(levels, 1);     // ConfigError "levels": "must be >= 1, got 0"
//   CHECK_OPTION_IN(gain, 0, 1);    // ConfigError "gain": "must be in [0, 1], got 2"
// A check with a reason to give ("(0 = no limit)") or across fields stays a CheckOption call.
#define BODYSLAM_CHECK_OPTION(condition, field, expected)                                      \
  do {                                                                                         \
    if (!(condition))                                                                          \
      throw ::bodyslam::ConfigError(#field,                                                    \
                                    ::bodyslam::Str("must be ", expected, ", got ", (field))); \
  } while (false)
#define CHECK_OPTION_GE(field, bound) BODYSLAM_CHECK_OPTION((field) >= (bound), field, ">= " #bound)
#define CHECK_OPTION_GT(field, bound) BODYSLAM_CHECK_OPTION((field) > (bound), field, "> " #bound)
#define CHECK_OPTION_LE(field, bound) BODYSLAM_CHECK_OPTION((field) <= (bound), field, "<= " #bound)
#define CHECK_OPTION_LT(field, bound) BODYSLAM_CHECK_OPTION((field) < (bound), field, "< " #bound)
#define CHECK_OPTION_IN(field, lo, hi) \
  BODYSLAM_CHECK_OPTION((field) >= (lo) && (field) <= (hi), field, "in [" #lo ", " #hi "]")
