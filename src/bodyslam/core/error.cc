#include "bodyslam/core/error.h"

namespace bodyslam {
namespace {
std::string Compose(const std::string& key, const std::string& problem, const std::string& where) {
  std::string message = "config key '" + key + "': " + problem;
  if (!where.empty()) message += " (" + where + ")";
  return message;
}
}  // namespace

ConfigError::ConfigError(std::string key, std::string problem, std::string where)
    : UsageError(Compose(key, problem, where)),
      key_(std::move(key)),
      problem_(std::move(problem)),
      where_(std::move(where)) {}

ConfigError ConfigError::WithPrefix(const std::string& prefix) const {
  return ConfigError(prefix.empty() ? key_ : prefix + "." + key_, problem_, where_);
}

ConfigError ConfigError::WithWhere(const std::string& where) const {
  return ConfigError(key_, problem_, where);
}

}  // namespace bodyslam
