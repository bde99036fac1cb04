// Helpers shared by every test executable.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <optional>
#include <string>

namespace bodyslam::testing {

// The read-only ../shared folder beside the repository, or nullopt when absent
// (a user's own clone). Overridable with the BODYSLAM_SHARED_DIR environment variable.
std::optional<std::filesystem::path> SharedDir();

// A fresh, empty folder under the build tree, unique per test; removed at process exit
// unless BODYSLAM_KEEP_TEST_OUTPUT is set.
std::filesystem::path TempDir(const std::string& hint = "");

// Path of the repository's source root.
std::filesystem::path SourceDir();

}  // namespace bodyslam::testing

// Expects `what` to occur in the string `text`; prints the whole text when it does not.
#define EXPECT_MENTIONS(text, what) \
  EXPECT_NE((text).find(what), std::string::npos) << "no '" << (what) << "' in:\n" << (text)

// Skips the current test with a message when ../shared is absent; otherwise binds `var`.
#define BODYSLAM_REQUIRE_SHARED(var)                                                \
  const auto var##_opt = ::bodyslam::testing::SharedDir();                          \
  if (!var##_opt) GTEST_SKIP() << "../shared is absent (a user's clone): skipping"; \
  const std::filesystem::path var = *var##_opt
